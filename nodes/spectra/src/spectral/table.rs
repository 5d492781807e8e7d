//! Tabulated spectral data: the CSV format of `nodes/spectra/data/` (and of users' files), parsed with
//! errors that name the file, the line and the column.
//!
//! Format: a header row whose first column is `wavelength_nm`, then one column per sample or
//! channel; one row per wavelength, strictly increasing.

use std::path::Path;

use specgraph_types::excerpt::excerpt;
use specgraph_types::files::{read_text_limited, ReadError};

/// What is wrong with a spectral CSV. `line` and `column` are 1-based.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TableError {
    #[error("{file}: cannot read: {message}")]
    Io { file: String, message: String },
    #[error("{file}:1:1: the file is empty")]
    Empty { file: String },
    #[error("{file}:1:1: the first column must be `{expected}`, found `{found}`")]
    Header {
        file: String,
        expected: String,
        found: String,
    },
    #[error("{file}:1:2: no data columns after `{key}`")]
    NoColumns { file: String, key: String },
    #[error("{file}:2:1: no data rows")]
    NoRows { file: String },
    /// `column` is the first missing field (short row) or the first extra one (long row).
    #[error("{file}:{line}:{column}: row has {found} fields, the header has {expected}")]
    Ragged {
        file: String,
        line: usize,
        column: usize,
        expected: usize,
        found: usize,
    },
    #[error("{file}:{line}:{column}: `{text}` is not a number")]
    NotNumeric {
        file: String,
        line: usize,
        column: usize,
        text: String,
    },
    #[error("{file}:{line}:1: wavelength {nm} nm does not increase (previous row: {prev} nm)")]
    NotMonotonic {
        file: String,
        line: usize,
        nm: f64,
        prev: f64,
    },
    #[error("{file}: no column named `{column}` (columns: {available})")]
    NoSuchColumn {
        file: String,
        column: String,
        available: String,
    },
    #[error("{file}:{line}:1: data covers {lo}–{hi} nm, which does not overlap the grid {grid}")]
    OutOfRange {
        file: String,
        /// The line of the first data row.
        line: usize,
        lo: f64,
        hi: f64,
        grid: String,
    },
    #[error(
        "{file}: the file is larger than {limit} bytes; spectral tables over 64 MiB are refused"
    )]
    TooLarge { file: String, limit: u64 },
}

/// A spectral table as read: irregular wavelengths allowed, one column per named sample.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectralTable {
    /// Where it came from (a path, or `builtin:<file>`), for error messages.
    pub source: String,
    pub wavelengths: Vec<f64>,
    pub names: Vec<String>,
    /// `columns[j][i]` is sample j at wavelength i.
    pub columns: Vec<Vec<f64>>,
    /// 1-based line of each data row (blank lines are skipped), for errors about values.
    pub lines: Vec<usize>,
}

/// Largest spectral CSV we will read into memory.
const MAX_TABLE_BYTES: u64 = 64 << 20;

impl SpectralTable {
    /// Read a spectral CSV from disk.
    pub fn read(path: &Path) -> Result<SpectralTable, TableError> {
        SpectralTable::read_keyed(path, "wavelength_nm")
    }

    /// Parse CSV text; `source` names it in errors.
    pub fn parse(text: &str, source: &str) -> Result<SpectralTable, TableError> {
        SpectralTable::parse_keyed(text, source, "wavelength_nm")
    }

    /// Parse a numeric CSV whose first column is called `key` and must increase strictly (a
    /// spectral table: `wavelength_nm`; a response-curve LUT: `input`). The parsed key column
    /// is `wavelengths`.
    pub fn parse_keyed(text: &str, source: &str, key: &str) -> Result<SpectralTable, TableError> {
        let file = source.to_string();
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let mut records = rdr.records();
        let header = match records.next() {
            None => return Err(TableError::Empty { file }),
            Some(Err(e)) => {
                return Err(TableError::Io {
                    file,
                    message: e.to_string(),
                })
            }
            Some(Ok(h)) => h,
        };
        let first = header.get(0).unwrap_or("").trim_start_matches('\u{feff}');
        if first != key {
            return Err(TableError::Header {
                file,
                expected: key.to_string(),
                found: excerpt(first).into_owned(),
            });
        }
        let names: Vec<String> = header.iter().skip(1).map(|s| s.to_string()).collect();
        if names.is_empty() {
            return Err(TableError::NoColumns {
                file,
                key: key.to_string(),
            });
        }
        let width = names.len() + 1;
        let mut wavelengths = Vec::new();
        let mut columns = vec![Vec::new(); names.len()];
        let mut lines = Vec::new();
        for rec in records {
            let rec = rec.map_err(|e| TableError::Io {
                file: file.clone(),
                message: e.to_string(),
            })?;
            let line = rec.position().map(|p| p.line() as usize).unwrap_or(0);
            if rec.len() == 1 && rec.get(0).is_some_and(|s| s.is_empty()) {
                continue; // a blank line
            }
            if rec.len() != width {
                return Err(TableError::Ragged {
                    file,
                    line,
                    column: rec.len().min(width) + 1,
                    expected: width,
                    found: rec.len(),
                });
            }
            lines.push(line);
            for (c, field) in rec.iter().enumerate() {
                let v: f64 = match field.parse::<f64>() {
                    Ok(v) if v.is_finite() => v,
                    _ => {
                        return Err(TableError::NotNumeric {
                            file,
                            line,
                            column: c + 1,
                            text: excerpt(field).into_owned(),
                        })
                    }
                };
                if c == 0 {
                    if let Some(&prev) = wavelengths.last() {
                        if v <= prev {
                            return Err(TableError::NotMonotonic {
                                file,
                                line,
                                nm: v,
                                prev,
                            });
                        }
                    }
                    wavelengths.push(v);
                } else {
                    columns[c - 1].push(v);
                }
            }
        }
        if wavelengths.is_empty() {
            return Err(TableError::NoRows { file });
        }
        Ok(SpectralTable {
            source: file,
            wavelengths,
            names,
            columns,
            lines,
        })
    }

    /// The column called `name`.
    pub fn column(&self, name: &str) -> Result<&[f64], TableError> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
            .ok_or_else(|| TableError::NoSuchColumn {
                file: self.source.clone(),
                column: name.to_string(),
                available: self.names.join(", "),
            })
    }

    /// Uniform step, if the wavelengths are equally spaced (Sprague needs it).
    pub fn uniform_step(&self) -> Option<f64> {
        if self.wavelengths.len() < 2 {
            return None;
        }
        let step = self.wavelengths[1] - self.wavelengths[0];
        self.wavelengths
            .windows(2)
            .all(|w| ((w[1] - w[0]) - step).abs() < 1e-6)
            .then_some(step)
    }
}

impl SpectralTable {
    /// Read a numeric CSV from disk whose first column is `key` (see [`SpectralTable::parse_keyed`]).
    pub fn read_keyed(path: &Path, key: &str) -> Result<SpectralTable, TableError> {
        let file = path.display().to_string();
        // A regular file only, at most MAX_TABLE_BYTES read whatever its metadata says: a
        // FIFO or /dev/zero named as an illuminant is refused, not read forever.
        let text = read_text_limited(path, MAX_TABLE_BYTES).map_err(|e| match e {
            ReadError::TooLarge { .. } => TableError::TooLarge {
                file: file.clone(),
                limit: MAX_TABLE_BYTES,
            },
            e => TableError::Io {
                file: file.clone(),
                message: e.reason(),
            },
        })?;
        SpectralTable::parse_keyed(&text, &file, key)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_a_small_table() {
        let t =
            SpectralTable::parse("wavelength_nm,a,b\n380,0.1,0.2\n385,0.3,0.4\n", "t.csv").unwrap();
        assert_eq!(t.wavelengths, vec![380.0, 385.0]);
        assert_eq!(t.names, vec!["a", "b"]);
        assert_eq!(t.column("b").unwrap(), &[0.2, 0.4]);
        assert_eq!(t.uniform_step(), Some(5.0));
    }

    #[test]
    fn malformed_tables_name_file_line_and_column() {
        let cases: &[(&str, &str)] = &[
            ("", "t.csv:1:1: the file is empty"),
            (
                "nm,a\n380,1\n",
                "t.csv:1:1: the first column must be `wavelength_nm`",
            ),
            ("wavelength_nm\n380\n", "t.csv:1:2: no data columns"),
            ("wavelength_nm,a\n", "t.csv:2:1: no data rows"),
            (
                "wavelength_nm,a,b\n380,1,2\n385,1\n",
                "t.csv:3:3: row has 2 fields, the header has 3",
            ),
            (
                "wavelength_nm,a\n380,1\n385,1,7\n",
                "t.csv:3:3: row has 3 fields, the header has 2",
            ),
            (
                "wavelength_nm,a\n380,1\n385,x\n",
                "t.csv:3:2: `x` is not a number",
            ),
            (
                "wavelength_nm,a\n380,1\n375,1\n",
                "t.csv:3:1: wavelength 375 nm does not increase",
            ),
            (
                "wavelength_nm,a\n380,NaN\n",
                "t.csv:2:2: `NaN` is not a number",
            ),
        ];
        for (text, want) in cases {
            let err = SpectralTable::parse(text, "t.csv").unwrap_err().to_string();
            assert!(
                err.starts_with(want),
                "{text:?}: got `{err}`, want `{want}…`"
            );
        }
    }
}
