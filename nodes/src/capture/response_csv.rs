//! Reading a response curve file for `hdr_merge`'s `response: Csv(path)`: `code,<ch1>[,<ch2>,
//! <ch3>]` of relative exposure per code, as `hdr_merge`'s `response` output and
//! `synthetic_capture` write it. Errors name the file, line and column.

use specgraph_capture::curves::log_table;
use specgraph_core::NodeError;

use crate::spectral::resample::interp_linear;

/// Largest response CSV read (one row per code of a 16-bit camera is about 2 MB).
const MAX_RESPONSE_BYTES: u64 = 64 << 20;

/// Read a response CSV: `code,<ch1>[,<ch2>,<ch3>]`, codes strictly increasing; exposures are
/// linearly interpolated in ln between listed codes and held beyond them. Returns g = ln
/// exposure for every code 0..=max, per channel (one column serves every channel).
pub fn read_response_csv(
    path: &std::path::Path,
    channels: usize,
    max: usize,
) -> Result<Vec<Vec<f64>>, NodeError> {
    let text = specgraph_core::files::read_text_limited(path, MAX_RESPONSE_BYTES)
        .map_err(|e| NodeError::file(path, format!("cannot read: {}", e.reason())))?;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header = rdr
        .headers()
        .map_err(|e| NodeError::file(path, format!("bad header: {e}")))?
        .clone();
    let cols = header.len().saturating_sub(1);
    if header.get(0) != Some("code") || !(cols == 1 || cols == channels) {
        return Err(NodeError::file(
            path,
            format!(
                "line 1: expected `code` then 1 or {channels} channel columns, found {:?}",
                header.iter().collect::<Vec<_>>()
            ),
        ));
    }
    let mut codes: Vec<f64> = Vec::new();
    let mut vals: Vec<Vec<f64>> = vec![Vec::new(); cols];
    for (k, rec) in rdr.records().enumerate() {
        let line = k + 2;
        let rec = rec.map_err(|e| NodeError::file(path, format!("line {line}: {e}")))?;
        if rec.len() != cols + 1 {
            return Err(NodeError::file(
                path,
                format!(
                    "line {line}: {} fields, the header has {}",
                    rec.len(),
                    cols + 1
                ),
            ));
        }
        for (j, f) in rec.iter().enumerate() {
            let v: f64 = f.parse().map_err(|_| {
                NodeError::file(
                    path,
                    format!("line {line}, column {}: `{f}` is not a number", j + 1),
                )
            })?;
            if j == 0 {
                if codes.last().is_some_and(|&p| v <= p) {
                    return Err(NodeError::file(
                        path,
                        format!("line {line}, column 1: codes must increase"),
                    ));
                }
                codes.push(v);
            } else {
                vals[j - 1].push(v);
            }
        }
    }
    if codes.len() < 2 {
        return Err(NodeError::file(path, "needs at least 2 codes"));
    }
    let curves: Vec<Vec<f64>> = vals
        .iter()
        .map(|v| {
            let lg = log_table(v);
            (0..=max)
                .map(|z| interp_linear(&codes, &lg, z as f64))
                .collect()
        })
        .collect();
    Ok(if cols == 1 {
        vec![curves[0].clone(); channels]
    } else {
        curves
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_column_serves_every_channel_and_codes_interpolate_in_ln() {
        // Codes 0 and 255 at exposures 1 and e²: ln is linear in the code, so code 51 (a fifth
        // of the way) is ln 1 + 2/5 (analytic).
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.csv");
        std::fs::write(&p, format!("code,Y\n0,1\n255,{}\n", 2f64.exp())).unwrap();
        let g = read_response_csv(&p, 3, 255).unwrap();
        assert_eq!(g.len(), 3);
        assert!((g[2][51] - 0.4).abs() < 1e-12, "{}", g[2][51]);
    }

    #[test]
    fn bad_files_name_the_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.csv");
        for (text, why) in [
            ("code,R,G,B\n0,0,0,0\n1,x,1,1\n", "line 3, column 2"),
            ("code,R,G\n0,1,1\n1,2,2\n", "line 1"),
            ("code,Y\n1,1\n1,2\n", "codes must increase"),
            ("code,Y\n1,1\n", "at least 2 codes"),
        ] {
            std::fs::write(&p, text).unwrap();
            let e = read_response_csv(&p, 3, 255).unwrap_err().to_string();
            assert!(e.contains("r.csv") && e.contains(why), "{text:?}: {e}");
        }
    }
}
