//! NumPy `.npy` arrays of floats: the exchange format of bases, codes and distance matrices.
//!
//! Arrays are written as C-order little-endian `f8`; reading accepts `f8` or `f4` in C or
//! Fortran order and returns the values in C order. Every error names the file.

use std::path::Path;

use crate::error::Error;

fn bad(path: &Path, message: String) -> Error {
    Error::Npy {
        path: path.to_path_buf(),
        message,
    }
}

/// Writes `values` (C order, `Π shape` of them) as an `f8` array of `shape`.
///
/// # Errors
/// [`Error::Npy`] when the count does not match the shape; [`Error::Io`] when writing fails.
pub fn write_f8(path: &Path, shape: &[usize], values: &[f64]) -> Result<(), Error> {
    use npyz::WriterBuilder;
    let count: usize = shape.iter().product();
    if count != values.len() {
        return Err(bad(
            path,
            format!("{} values for shape {shape:?}", values.len()),
        ));
    }
    let dims: Vec<u64> = shape.iter().map(|&d| d as u64).collect();
    let file = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    let mut writer = npyz::WriteOptions::new()
        .default_dtype()
        .shape(&dims)
        .writer(std::io::BufWriter::new(file))
        .begin_nd()
        .map_err(|e| Error::io(path, e))?;
    writer
        .extend(values.iter().copied())
        .map_err(|e| Error::io(path, e))?;
    writer.finish().map_err(|e| Error::io(path, e))
}

/// Reads an array of floats: its shape and its values in C order, all finite.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read; [`Error::Npy`] when it is not a `.npy` file, has
/// another dtype than `f8`/`f4`, is truncated or holds a non-finite value.
pub fn read_f8(path: &Path) -> Result<(Vec<usize>, Vec<f64>), Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let file = npyz::NpyFile::new(&bytes[..])
        .map_err(|e| bad(path, format!("not a readable .npy file: {e}")))?;
    let shape: Vec<usize> = file.shape().iter().map(|&d| d as usize).collect();
    let fortran = file.order() == npyz::Order::Fortran;
    let data: Vec<f64> = match file.try_data::<f64>() {
        Ok(reader) => reader.collect::<Result<_, _>>(),
        Err(file) => match file.try_data::<f32>() {
            Ok(reader) => reader.map(|r| r.map(f64::from)).collect::<Result<_, _>>(),
            Err(file) => {
                return Err(bad(
                    path,
                    format!("dtype {:?}: expected f8 or f4", file.dtype()),
                ));
            }
        },
    }
    .map_err(|e| bad(path, format!("truncated or unreadable data: {e}")))?;
    if data.len() != shape.iter().product::<usize>() {
        return Err(bad(
            path,
            format!("{} values for shape {shape:?}", data.len()),
        ));
    }
    if let Some(i) = data.iter().position(|v| !v.is_finite()) {
        return Err(bad(path, format!("value {i} is not finite")));
    }
    let values = if fortran && shape.len() > 1 {
        // Fortran index Σ_k i_k Π_{l<k} d_l → C index Σ_k i_k Π_{l>k} d_l
        let mut out = vec![0.0; data.len()];
        let mut index = vec![0usize; shape.len()];
        for &v in &data {
            let c = index
                .iter()
                .zip(&shape)
                .fold(0, |acc, (&i, &d)| acc * d + i);
            out[c] = v;
            for (i, &d) in index.iter_mut().zip(&shape) {
                *i += 1;
                if *i < d {
                    break;
                }
                *i = 0;
            }
        }
        out
    } else {
        data
    };
    Ok((shape, values))
}
