//! The table format of the ΔE study (issue 6, `graphs/evaluate.ron`, `docs/evaluation.md`),
//! shared by the `evaluation_report` node, the regeneration command (`specgraph-bench
//! evaluate`) and the tests that compare the docs' table with the CSV: one formatting function,
//! so the two can only agree or visibly disagree.

use specgraph_types::{Cell, Table};

/// One case of the evaluation: a method at N bands under one illuminant.
#[derive(Clone, Debug, PartialEq)]
pub struct EvaluationRow {
    pub case: String,
    pub n: usize,
    pub illuminant: String,
    pub pixels: usize,
    pub mean: f64,
    pub p95: f64,
    pub p99: f64,
    pub max: f64,
}

/// The header of `evaluation.csv`.
pub const CSV_HEADER: &str = "case,N,illuminant,pixels,mean,p95,p99,max";

/// Decimals in the CSV and in the Markdown table.
pub const CSV_DECIMALS: usize = 4;
pub const MARKDOWN_DECIMALS: usize = 2;

fn num(t: &Table, row: &[Cell], col: &str) -> Result<f64, String> {
    let i = t
        .columns
        .iter()
        .position(|c| c == col)
        .ok_or_else(|| format!("the table has no column `{col}` (it has {:?})", t.columns))?;
    match row.get(i) {
        Some(Cell::Num(v)) => Ok(*v),
        other => Err(format!("column `{col}` holds {other:?}, not a number")),
    }
}

fn text(t: &Table, row: &[Cell], col: &str) -> Result<String, String> {
    let i = t
        .columns
        .iter()
        .position(|c| c == col)
        .ok_or_else(|| format!("the table has no column `{col}` (it has {:?})", t.columns))?;
    match row.get(i) {
        Some(Cell::Text(s)) => Ok(s.clone()),
        Some(Cell::Num(v)) => Ok(v.to_string()),
        other => Err(format!("column `{col}` holds {other:?}, not text")),
    }
}

/// The rows of a `relight_delta_e` stats table (or of several concatenated).
pub fn rows_from_table(t: &Table) -> Result<Vec<EvaluationRow>, String> {
    t.rows
        .iter()
        .map(|r| {
            Ok(EvaluationRow {
                case: text(t, r, "case")?,
                n: num(t, r, "N")? as usize,
                illuminant: text(t, r, "illuminant")?,
                pixels: num(t, r, "pixels")? as usize,
                mean: num(t, r, "mean")?,
                p95: num(t, r, "p95")?,
                p99: num(t, r, "p99")?,
                max: num(t, r, "max")?,
            })
        })
        .collect()
}

/// `evaluation.csv`: [`CSV_HEADER`], one line per row, ΔE to [`CSV_DECIMALS`] decimals.
pub fn csv_text(rows: &[EvaluationRow]) -> String {
    let d = CSV_DECIMALS;
    let mut s = format!("{CSV_HEADER}\n");
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{:.d$},{:.d$},{:.d$},{:.d$}\n",
            r.case, r.n, r.illuminant, r.pixels, r.mean, r.p95, r.p99, r.max
        ));
    }
    s
}

/// Parse `evaluation.csv` (the output of [`csv_text`]); errors name the line.
pub fn parse_csv(text: &str) -> Result<Vec<EvaluationRow>, String> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.trim() == CSV_HEADER => {}
        Some((_, h)) => return Err(format!("line 1: header `{h}`, expected `{CSV_HEADER}`")),
        None => return Err("empty file".into()),
    }
    let mut rows = Vec::new();
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        let [case, n, ill, px, mean, p95, p99, max] = f[..] else {
            return Err(format!("line {}: {} fields, expected 8", i + 1, f.len()));
        };
        let p = |s: &str| -> Result<f64, String> {
            s.trim()
                .parse::<f64>()
                .map_err(|_| format!("line {}: `{s}` is not a number", i + 1))
        };
        rows.push(EvaluationRow {
            case: case.to_string(),
            n: p(n)? as usize,
            illuminant: ill.to_string(),
            pixels: p(px)? as usize,
            mean: p(mean)?,
            p95: p(p95)?,
            p99: p(p99)?,
            max: p(max)?,
        });
    }
    Ok(rows)
}

/// The order illuminants appear in, first seen first.
pub fn illuminants(rows: &[EvaluationRow]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for r in rows {
        if !out.contains(&r.illuminant) {
            out.push(r.illuminant.clone());
        }
    }
    out
}

/// The (case, N) pairs of `rows`, first seen first.
fn case_keys(rows: &[EvaluationRow]) -> Vec<(String, usize)> {
    let mut keys: Vec<(String, usize)> = Vec::new();
    for r in rows {
        let k = (r.case.clone(), r.n);
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys
}

/// `| case | N | <one column per illuminant> |` and its alignment line.
fn table_header(ills: &[String], column: impl Fn(&str) -> String) -> String {
    let mut s = String::from("| case | N |");
    for i in ills {
        s.push_str(&format!(" {} |", column(i)));
    }
    s.push_str("\n|---|---:|");
    for _ in ills {
        s.push_str("---:|");
    }
    s.push('\n');
    s
}

/// The Markdown table of the docs: one line per (case, N) in first-seen order, one column per
/// illuminant holding `mean / p95 / p99 / max` to [`MARKDOWN_DECIMALS`] decimals.
pub fn markdown_table(rows: &[EvaluationRow]) -> String {
    let ills = illuminants(rows);
    let keys = case_keys(rows);
    let d = MARKDOWN_DECIMALS;
    let mut s = table_header(&ills, |i| i.to_string());
    for (case, n) in &keys {
        s.push_str(&format!("| {case} | {n} |"));
        for i in &ills {
            match rows
                .iter()
                .find(|r| &r.case == case && r.n == *n && &r.illuminant == i)
            {
                Some(r) => s.push_str(&format!(
                    " {:.d$} / {:.d$} / {:.d$} / {:.d$} |",
                    r.mean, r.p95, r.p99, r.max
                )),
                None => s.push_str(" – |"),
            }
        }
        s.push('\n');
    }
    s
}

/// The cases whose change between spp levels is Monte Carlo noise left in a CRN comparison
/// (not `noise_floor`, two independent renders, nor `reference`, exactly 0).
pub const METHOD_CASES: &[&str] = &[
    "nband",
    "optimised",
    "rgb_ibl",
    "spectral_estimated_env",
    "nband_vs_estimated",
    "optimised_vs_estimated",
];

/// The convergence table (issue 16): per (case, N) and illuminant the mean ΔE00 at 1× and at
/// `factor`× spp and the change, then a `crn_floor` line: per illuminant, the largest |change|
/// over [`METHOD_CASES`] — the Monte Carlo noise that remains in the table's means.
pub fn convergence_table(
    one: &[EvaluationRow],
    more: &[EvaluationRow],
    factor: u32,
) -> Result<String, String> {
    let ills = illuminants(one);
    let d = MARKDOWN_DECIMALS;
    let mut s = table_header(&ills, |i| format!("{i}: 1× → {factor}× (Δ)"));
    let keys = case_keys(one);
    let mut floor = vec![0.0f64; ills.len()];
    for (case, n) in &keys {
        s.push_str(&format!("| {case} | {n} |"));
        for (k, i) in ills.iter().enumerate() {
            let pick = |rows: &[EvaluationRow]| {
                rows.iter()
                    .find(|r| &r.case == case && r.n == *n && &r.illuminant == i)
                    .map(|r| r.mean)
            };
            match (pick(one), pick(more)) {
                (Some(a), Some(b)) => {
                    if METHOD_CASES.contains(&case.as_str()) {
                        floor[k] = floor[k].max((b - a).abs());
                    }
                    s.push_str(&format!(" {a:.d$} → {b:.d$} ({:+.d$}) |", b - a));
                }
                (Some(_), None) => {
                    return Err(format!("the {factor}× run has no row {case}, N = {n}, {i}"))
                }
                _ => s.push_str(" – |"),
            }
        }
        s.push('\n');
    }
    s.push_str("| **crn_floor** (largest \\|Δ\\| of a method row) | |");
    for f in &floor {
        s.push_str(&format!(" {f:.d$} |"));
    }
    s.push('\n');
    Ok(s)
}

/// The Markdown table between `<!-- begin -->` and `<!-- end -->` markers of `doc`.
pub fn extract_between<'a>(doc: &'a str, begin: &str, end: &str) -> Result<&'a str, String> {
    let b = doc
        .find(begin)
        .ok_or_else(|| format!("marker `{begin}` not found"))?;
    let rest = &doc[b + begin.len()..];
    let e = rest
        .find(end)
        .ok_or_else(|| format!("marker `{end}` not found after `{begin}`"))?;
    Ok(rest[..e].trim_matches('\n'))
}

/// The markers around the generated table in `docs/evaluation.md`.
pub const TABLE_BEGIN: &str = "<!-- evaluation-table:begin (generated by `cargo run --release -p specgraph-bench -- evaluate`) -->";
pub const TABLE_END: &str = "<!-- evaluation-table:end -->";
pub const TABLE_2X_BEGIN: &str = "<!-- evaluation-2x:begin (generated by `cargo run --release -p specgraph-bench -- evaluate`) -->";
pub const TABLE_2X_END: &str = "<!-- evaluation-2x:end -->";

#[cfg(test)]
mod tests {
    use super::*;

    fn row(case: &str, n: usize, ill: &str, mean: f64) -> EvaluationRow {
        EvaluationRow {
            case: case.into(),
            n,
            illuminant: ill.into(),
            pixels: 100,
            mean,
            p95: mean * 2.0,
            p99: mean * 2.5,
            max: mean * 3.0,
        }
    }

    #[test]
    fn csv_round_trips_and_the_markdown_table_is_wide() {
        let rows = vec![
            row("nband", 3, "D65", 1.23456),
            row("nband", 3, "A", 2.0),
            row("rgb_ibl", 3, "D65", 0.5),
        ];
        let text = csv_text(&rows);
        assert!(text.starts_with(
            "case,N,illuminant,pixels,mean,p95,p99,max\nnband,3,D65,100,1.2346,2.4691,3.0864,3.7037\n"
        ));
        let back = parse_csv(&text).unwrap();
        assert_eq!(back.len(), 3);
        assert_eq!(back[0].mean, 1.2346);
        let md = markdown_table(&back);
        // Hand-written expectation of the layout.
        assert_eq!(
            md,
            "| case | N | D65 | A |\n|---|---:|---:|---:|\n\
             | nband | 3 | 1.23 / 2.47 / 3.09 / 3.70 | 2.00 / 4.00 / 5.00 / 6.00 |\n\
             | rgb_ibl | 3 | 0.50 / 1.00 / 1.25 / 1.50 | – |\n"
        );
        assert!(parse_csv("case,N\n").unwrap_err().contains("line 1"));
        assert!(parse_csv(&format!("{CSV_HEADER}\nx,3,D65,1,a,2,3,4\n"))
            .unwrap_err()
            .contains("line 2: `a`"));
        let doc = format!("intro\n{TABLE_BEGIN}\n{md}{TABLE_END}\n");
        assert_eq!(
            extract_between(&doc, TABLE_BEGIN, TABLE_END).unwrap(),
            md.trim_end()
        );
    }

    #[test]
    fn the_convergence_table_shows_each_change_and_the_largest_of_the_method_rows() {
        // Hand-computed: nband moves by +0.03 and −0.05, rgb_ibl by +0.01; noise_floor's
        // change (0.5) is not a method row and does not set the floor.
        let one = vec![
            row("nband", 6, "D65", 1.0),
            row("nband", 6, "A", 2.0),
            row("rgb_ibl", 3, "D65", 3.0),
            row("noise_floor", 81, "D65", 1.0),
        ];
        let two = vec![
            row("nband", 6, "D65", 1.03),
            row("nband", 6, "A", 1.95),
            row("rgb_ibl", 3, "D65", 3.01),
            row("noise_floor", 81, "D65", 0.5),
        ];
        let t = convergence_table(&one, &two, 2).unwrap();
        assert!(
            t.contains("| nband | 6 | 1.00 → 1.03 (+0.03) | 2.00 → 1.95 (-0.05) |"),
            "{t}"
        );
        assert!(t.ends_with("| 0.03 | 0.05 |\n"), "{t}");
        assert!(convergence_table(&one, &two[..1], 2)
            .unwrap_err()
            .contains("nband, N = 6, A"));
    }
}
