//! The retrieval manifest: a CSV file with a header line. The column `path` names a mesh file
//! (`.ply`, `.obj`) or a folder of frames (`frame_*.ply`, in name order); the other columns are
//! labels. Relative paths resolve against the manifest's folder. Fields are separated by commas
//! and may be double-quoted (`""` inside quotes is one `"`); blank lines are skipped.
//!
//! Every error names the manifest and the line (1-based, the header is line 1).

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::error::{Defect, Error};
use crate::mesh::read_mesh;
use crate::retrieval::Item;

/// A parsed manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct Manifest {
    /// The manifest file.
    pub file: PathBuf,
    /// The header's column names.
    pub columns: Vec<String>,
    pub rows: Vec<Row>,
}

/// One data line of a manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// 1-based line number in the manifest.
    pub line: usize,
    /// The `path` field, resolved against the manifest's folder.
    pub path: PathBuf,
    /// Every field, in column order (the `path` field as written).
    pub fields: Vec<String>,
}

/// `file: line N: cannot read TOKEN as EXPECTED`.
fn bad(file: &Path, line: usize, token: &str, expected: impl Into<String>) -> Error {
    Error::BadValue {
        path: file.to_path_buf(),
        line,
        token: token.to_string(),
        expected: expected.into(),
    }
}

/// The comma-separated fields of one line, or `None` for an unterminated quote.
fn split_fields(line: &str) -> Option<Vec<String>> {
    let (mut fields, mut field, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            ('"', _) => quoted = !quoted,
            (',', false) => fields.push(std::mem::take(&mut field)),
            _ => field.push(c),
        }
    }
    fields.push(field);
    (!quoted).then_some(fields)
}

impl Manifest {
    /// Reads and parses `file`.
    pub fn read(file: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(file).map_err(|e| Error::io(file, e))?;
        Self::parse(&text, file)
    }

    /// Parses manifest text; `file` names it in errors and its folder resolves relative paths.
    /// Checks the header (a `path` column, distinct names) and the field count of every line;
    /// the files themselves are checked by [`Manifest::load`].
    pub fn parse(text: &str, file: &Path) -> Result<Self, Error> {
        let base = file.parent().unwrap_or(Path::new(""));
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(k, l)| (k + 1, l.trim_end_matches('\r')))
            .filter(|(_, l)| !l.trim().is_empty());
        let (header_line, header) = lines
            .next()
            .ok_or_else(|| bad(file, 1, "", "a header line (path,label,...)"))?;
        let columns: Vec<String> = split_fields(header)
            .ok_or_else(|| bad(file, header_line, header, "a header with balanced quotes"))?
            .into_iter()
            .map(|c| c.trim().to_string())
            .collect();
        let mut seen = HashSet::with_capacity(columns.len());
        for name in &columns {
            if name.is_empty() {
                return Err(bad(file, header_line, name, "a non-empty column name"));
            }
            if !seen.insert(name.as_str()) {
                return Err(bad(
                    file,
                    header_line,
                    name,
                    "a column name not already in the header",
                ));
            }
        }
        let path_column = columns
            .iter()
            .position(|c| c == "path")
            .ok_or_else(|| bad(file, header_line, header, "a header with a `path` column"))?;
        let rows = lines
            .map(|(line, text)| {
                let fields: Vec<String> = split_fields(text)
                    .ok_or_else(|| bad(file, line, text, "fields with balanced quotes"))?
                    .into_iter()
                    .map(|f| f.trim().to_string())
                    .collect();
                if fields.len() != columns.len() {
                    return Err(bad(
                        file,
                        line,
                        text,
                        format!("{} fields ({})", columns.len(), columns.join(",")),
                    ));
                }
                if fields[path_column].is_empty() {
                    return Err(bad(file, line, text, "a row with a non-empty path"));
                }
                Ok(Row {
                    line,
                    path: base.join(&fields[path_column]),
                    fields,
                })
            })
            .collect::<Result<Vec<_>, Error>>()?;
        if rows.is_empty() {
            return Err(bad(file, header_line + 1, "", "at least one data line"));
        }
        Ok(Manifest {
            file: file.to_path_buf(),
            columns,
            rows,
        })
    }

    /// The labels of `column`, one per row; `Err` (naming line 1) if there is no such column.
    pub fn labels(&self, column: &str) -> Result<Vec<String>, Error> {
        let k = self
            .columns
            .iter()
            .position(|c| c == column)
            .filter(|_| column != "path")
            .ok_or_else(|| {
                bad(
                    &self.file,
                    1,
                    column,
                    format!("a label column of the header ({})", self.columns.join(",")),
                )
            })?;
        Ok(self.rows.iter().map(|r| r.fields[k].clone()).collect())
    }

    /// Reads every row's mesh or frames, in parallel and in row order. A missing path is an
    /// error naming its manifest line; a folder without `frame_*.ply` files is
    /// [`Defect::NoFrames`] on that folder; unreadable meshes name their file.
    pub fn load(&self) -> Result<Vec<Item>, Error> {
        self.rows.par_iter().map(|row| self.load_row(row)).collect()
    }

    fn load_row(&self, row: &Row) -> Result<Item, Error> {
        let missing = || {
            bad(
                &self.file,
                row.line,
                &row.path.display().to_string(),
                "an existing mesh file or folder of frame_*.ply (not found)",
            )
        };
        let metadata = std::fs::metadata(&row.path).map_err(|_| missing())?;
        let (frames, sequence) = if metadata.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(&row.path)
                .map_err(|e| Error::io(&row.path, e))?
                .filter_map(|entry| entry.ok().map(|e| e.path()))
                .filter(|p| {
                    p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
                        n.starts_with("frame_") && n.to_ascii_lowercase().ends_with(".ply")
                    })
                })
                .collect();
            if files.is_empty() {
                return Err(Error::Invalid {
                    path: row.path.clone(),
                    line: None,
                    defect: Defect::NoFrames,
                });
            }
            files.sort();
            let frames = files
                .iter()
                .map(read_mesh)
                .collect::<Result<Vec<_>, Error>>()?;
            (frames, true)
        } else {
            (vec![read_mesh(&row.path)?], false)
        };
        Ok(Item {
            path: row.path.clone(),
            line: row.line,
            frames,
            sequence,
        })
    }
}
