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
    from_bytes(&bytes, path)
}

/// [`read_f8`] of a file held in memory; `path` names it in errors.
///
/// # Errors
/// [`Error::Npy`], as [`read_f8`].
pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<(Vec<usize>, Vec<f64>), Error> {
    check_header(bytes, path)?;
    let file = npyz::NpyFile::new(bytes)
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

/// Deepest bracket nesting [`check_header`] lets through to the header parser.
const MAX_HEADER_DEPTH: usize = 4;

/// Rejects what `npyz` trusts unchecked: a header length past the end of the file (it allocates
/// that many bytes first) and a shape whose dimensions multiply past `u64` (it multiplies them
/// unchecked, as does [`from_bytes`]) or to more values than the data has bytes; and brackets
/// nested deeper than [`MAX_HEADER_DEPTH`], which its header parser takes exponential time on.
/// Anything else malformed is left to `npyz`, which reports it.
fn check_header(bytes: &[u8], path: &Path) -> Result<(), Error> {
    // `\x93NUMPY`, the major and minor version, the header length: u16 (version 1) or u32, LE.
    let end = match bytes.get(6) {
        Some(1) => 10,
        Some(2 | 3) => 12,
        _ => return Ok(()),
    };
    let Some(length) = bytes.get(8..end) else {
        return Ok(());
    };
    let length = length
        .iter()
        .rev()
        .fold(0, |n, &b| (n << 8) | usize::from(b));
    let Some(header) = bytes[end..].get(..length) else {
        return Err(bad(
            path,
            format!(
                "header of {length} bytes, the file has {} after byte {end}",
                bytes.len() - end
            ),
        ));
    };
    let data_bytes = bytes.len() - end - length;
    // The Python-literal grammar backtracks exponentially in unclosed brackets (ten `{` take
    // seconds); a header of floats nests two deep, a structured dtype's (rejected below) three.
    let mut depth = 0usize;
    for &b in header {
        match b {
            b'(' | b'[' | b'{' => depth += 1,
            b')' | b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
        if depth > MAX_HEADER_DEPTH {
            return Err(bad(
                path,
                format!("header nests brackets more than {MAX_HEADER_DEPTH} deep"),
            ));
        }
    }
    let header = header.strip_suffix(b"\n").unwrap_or(header);
    let Some(py_literal::Value::Dict(entries)) = std::str::from_utf8(header)
        .ok()
        .and_then(|text| text.parse().ok())
    else {
        return Ok(());
    };
    for (_, shape) in entries
        .iter()
        .filter(|(key, _)| key.as_string().is_some_and(|k| k == "shape"))
    {
        let Some(dims) = shape.as_tuple().or(shape.as_list()) else {
            continue;
        };
        // Dimensions that are not u64 (negative, too large) are npyz's errors.
        let dims: Vec<u64> = dims
            .iter()
            .filter_map(|d| d.as_integer().and_then(|d| u64::try_from(d).ok()))
            .collect();
        let values = dims
            .iter()
            .try_fold(1u64, |n, &d| n.checked_mul(d.max(1)))
            .map(|n| if dims.contains(&0) { 0 } else { n });
        match values {
            None => return Err(bad(path, format!("shape {dims:?}: more than 2^64 values"))),
            Some(n) if n > data_bytes as u64 => {
                return Err(bad(
                    path,
                    format!("shape {dims:?}: {n} values in {data_bytes} bytes of data"),
                ));
            }
            Some(_) => {}
        }
    }
    Ok(())
}
