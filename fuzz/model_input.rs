// The split of a `model` fuzz input into the four files of a model folder, shared by the fuzz
// target (`fuzz_targets/model.rs`) and its replay test (`tests/it/fuzz_regressions.rs`), both of
// which `include!` this file.

/// The four files of a `model` input: `model.json`, `template.ply`, `basis.npy`, `codes.npy`,
/// each but the last preceded by its length (u32 little-endian, clamped to what is left), the
/// last taking the rest; `None` for a file whose length prefix is cut off (not written).
fn split_model_input(mut data: &[u8]) -> [Option<&[u8]>; 4] {
    let mut parts = [None; 4];
    for (k, part) in parts.iter_mut().enumerate() {
        if k == 3 {
            *part = Some(data);
            break;
        }
        let Some((prefix, rest)) = data.split_first_chunk::<4>() else {
            break;
        };
        let len = (u32::from_le_bytes(*prefix) as usize).min(rest.len());
        let (file, rest) = rest.split_at(len);
        *part = Some(file);
        data = rest;
    }
    parts
}
