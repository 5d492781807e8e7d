//! `spectra` — a set of named spectra (reflectances) on the run's wavelength grid.
//!
//! | param | default | meaning |
//! |---|---|---|
//! | `source` | `"builtin:colorchecker_n_ohta"` | `builtin:<set>` (see below) or `csv:<path>` (first column `wavelength_nm`, one column a sample) |
//! | `select` | `[]` | keep only these sample names, in this order (empty = all) |
//! | `scale` | `1.0` | factor applied to a `csv:` table's values (`0.01` for a table in percent) |
//! | `interpolation` | `Sprague` | `Sprague` (CIE 167, for smooth reflectances; linear when the source step is not uniform) or `Linear` |
//!
//! Shipped sets: `colorchecker_n_ohta` (alias `colorchecker`), `colorchecker_babelcolor`,
//! `ces99` (CIE 224:2017 CES), `ces99_1nm`, `cri_tcs` (CIE 13.3 TCS01–14),
//! `tcs15_japanese_skin`, `cqs_vs`, `pmc_chart`, `rawtoaces_190`.
//!
//! A user's reflectance above 1.5 (after `scale`) is an error — `validate` says so before a run:
//! it is a table in percent, or not a reflectance — and one between 1 and 1.5 a warning, since
//! fluorescent whitening agents do reflect more than they receive in the visible range.
//!
//! Output `out`: Samples with a spectral layout on the graph's grid, resampled by Sprague
//! interpolation where the table's step is uniform (linear otherwise), end values repeated
//! outside a table's range (CIE 015).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use specgraph_core::{
    ChannelLayout, EvalContext, Inputs, Node, NodeError, Outputs, PortSpec, PortType, SampleSet,
    Value,
};

use specgraph_spectra::spectral::builtin;
use specgraph_spectra::spectral::data;
use specgraph_spectra::spectral::resample::Interpolation;
use specgraph_spectra::spectral::table::SpectralTable;

pub const DOC: &str =
    "A set of named spectra (reflectances) from a shipped table (`builtin:<set>`) \
or a CSV (`csv:<path>`, first column `wavelength_nm`), resampled onto the graph's wavelength grid.";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Spectra {
    pub source: String,
    pub select: Vec<String>,
    pub scale: f64,
    pub interpolation: Interpolation,
}

impl Default for Spectra {
    fn default() -> Self {
        Spectra {
            source: "builtin:colorchecker_n_ohta".into(),
            select: Vec::new(),
            scale: 1.0,
            interpolation: Interpolation::Sprague,
        }
    }
}

/// Where a `source` points.
enum Source {
    Builtin(&'static str),
    Csv(PathBuf),
}

fn parse_source(s: &str) -> Result<Source, String> {
    if let Some(name) = s.strip_prefix("builtin:") {
        builtin::reflectance_file(name)
            .map(Source::Builtin)
            .ok_or_else(|| {
                let names = builtin::REFLECTANCE_SETS.iter().map(|(n, _, _)| *n);
                let hint = specgraph_core::registry::nearest(name, names)
                    .map(|n| format!(" (did you mean `builtin:{n}`?)"))
                    .unwrap_or_default();
                format!("unknown builtin spectra `{name}`{hint}")
            })
    } else if let Some(p) = s.strip_prefix("csv:") {
        Ok(Source::Csv(PathBuf::from(p)))
    } else {
        Err(format!("source `{s}` must start with `builtin:` or `csv:`"))
    }
}

impl Node for Spectra {
    const TYPE: &'static str = "spectra";
    const VERSION: u32 = 2;
    const DOC: &'static str = DOC;

    fn inputs() -> Vec<PortSpec> {
        Vec::new()
    }
    fn outputs() -> Vec<PortSpec> {
        vec![PortSpec::output(
            "out",
            PortType::Samples,
            "the spectra on the graph's grid",
        )]
    }
    fn check(&self) -> Result<(), String> {
        if !(self.scale.is_finite() && self.scale > 0.0) {
            return Err(format!("`scale` must be positive, got {}", self.scale));
        }
        match parse_source(&self.source)? {
            Source::Builtin(_) if self.scale != 1.0 => Err(format!(
                "`scale` applies to a `csv:` table; `{}` is a shipped set in fractions",
                self.source
            )),
            _ => Ok(()),
        }
    }
    fn files(&self, base_dir: &std::path::Path) -> Vec<PathBuf> {
        match parse_source(&self.source) {
            Ok(Source::Csv(p)) => vec![specgraph_core::files::resolve(base_dir, &p)],
            _ => Vec::new(),
        }
    }
    fn check_files(&self, base_dir: &std::path::Path) -> Result<(), String> {
        for path in self.files(base_dir) {
            let table = SpectralTable::read(&path).map_err(|e| e.to_string())?;
            check_fractions(&table, self.scale)?;
        }
        Ok(())
    }

    fn evaluate(&self, ctx: &EvalContext, _inputs: &Inputs) -> Result<Outputs, NodeError> {
        let owned;
        let table: &SpectralTable = match parse_source(&self.source).map_err(NodeError::Invalid)? {
            Source::Builtin(file) => data::table(file).map_err(NodeError::invalid)?,
            Source::Csv(p) => {
                let mut t = SpectralTable::read(&ctx.resolve(&p)).map_err(NodeError::invalid)?;
                // A table off the grid is the more basic mistake: say that first.
                t.check_overlap(&ctx.grid).map_err(NodeError::invalid)?;
                check_fractions(&t, self.scale).map_err(NodeError::Invalid)?;
                if self.scale != 1.0 {
                    for v in t.columns.iter_mut().flatten() {
                        *v *= self.scale;
                    }
                }
                owned = t;
                &owned
            }
        };
        table.check_overlap(&ctx.grid).map_err(NodeError::invalid)?;
        // Only a user's file: the shipped sets are what their provenance says they are.
        if matches!(parse_source(&self.source), Ok(Source::Csv(_))) {
            // `table` is already scaled.
            for w in reflectance_warnings(table, &ctx.grid) {
                ctx.warn(w);
            }
        }
        let indices: Vec<usize> = if self.select.is_empty() {
            (0..table.names.len()).collect()
        } else {
            self.select
                .iter()
                .map(|n| {
                    table.names.iter().position(|m| m == n).ok_or_else(|| {
                        NodeError::invalid(format!("{}: no sample named `{n}`", table.source))
                    })
                })
                .collect::<Result<_, _>>()?
        };
        let mut data = Vec::with_capacity(indices.len() * ctx.grid.len());
        for &j in &indices {
            data.extend(table.resampled(j, &ctx.grid, self.interpolation));
        }
        let names = indices.iter().map(|&j| table.names[j].clone()).collect();
        let mut set = SampleSet::new(ChannelLayout::Spectral(ctx.grid), names, data);
        set.attrs.insert("source".into(), self.source.clone());
        Ok(Outputs::one("out", Value::Samples(set)))
    }
}

/// The largest value of each sample of `table` after `scale`: (sample, value, wavelength,
/// file line).
fn maxima(table: &SpectralTable, scale: f64) -> Vec<(&str, f64, f64, usize)> {
    let mut out = Vec::new();
    for (name, column) in table.names.iter().zip(&table.columns) {
        if let Some((i, &max)) = column.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)) {
            let line = table.lines.get(i).copied().unwrap_or(0);
            out.push((name.as_str(), max * scale, table.wavelengths[i], line));
        }
    }
    out
}

/// Above 1.5 no surface reflects (fluorescent whites reach ~1.3 in the visible): a table in
/// percent, which would render ~100× too bright, or not a reflectance at all.
const MAX_REFLECTANCE: f64 = 1.5;

fn check_fractions(table: &SpectralTable, scale: f64) -> Result<(), String> {
    match maxima(table, scale)
        .into_iter()
        .find(|m| m.1 > MAX_REFLECTANCE)
    {
        Some((name, max, w, line)) => Err(format!(
            "{}:{line}: sample `{name}` is {max} at {w} nm{}, above {MAX_REFLECTANCE}: reflectances \
             are fractions (0–1); if the file is in percent, divide it by 100 or set `scale: 0.01`",
            table.source,
            if scale != 1.0 { format!(" after `scale` {scale}") } else { String::new() },
        )),
        None => Ok(()),
    }
}

/// What a user's reflectance table may get wrong without being refused: values between 1 and
/// 1.5 (possible for fluorescent whites, a mistake otherwise) and a wavelength range short of
/// the run's grid (CIE 015 holds the end values outside it, which is a guess the user should
/// know about). Both are used as given.
fn reflectance_warnings(table: &SpectralTable, grid: &specgraph_core::SpectralGrid) -> Vec<String> {
    let mut out = Vec::new();
    let (Some(&lo), Some(&hi)) = (table.wavelengths.first(), table.wavelengths.last()) else {
        return out;
    };
    if lo > grid.start || hi < grid.end {
        out.push(format!(
            "{}: covers {lo}–{hi} nm, not the run's grid {grid}: the end values are repeated \
             outside {lo}–{hi} nm (CIE 015 extrapolation)",
            table.source
        ));
    }
    for (name, max, w, line) in maxima(table, 1.0) {
        if max > 1.0 {
            out.push(format!(
                "{}:{line}: sample `{name}` is {max} at {w} nm, above 1: more light than it \
                 receives, which only a fluorescent white does; used as given",
                table.source
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::SpectralGrid;

    #[test]
    fn colorchecker_loads_24_patches_on_the_grid() {
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, std::path::Path::new("."));
        let mut out = Spectra::default().evaluate(&ctx, &Inputs::new()).unwrap();
        let Some(Value::Samples(s)) = out.take("out") else {
            panic!("no samples")
        };
        assert_eq!(s.len(), 24);
        assert_eq!(s.channels(), 81);
        // The Ohta table's first patch (dark skin) is 0.048 at 380 nm in the source file.
        assert!((s.row(0)[0] - 0.048).abs() < 1e-12, "{}", s.row(0)[0]);
    }

    #[test]
    fn a_fluorescent_white_or_a_short_range_is_a_warning_naming_the_file() {
        // `a` is a fraction but covers only 400–700 nm of the default 380–780 nm grid; `b`
        // reaches 1.2 at 550 nm (line 3), as a fluorescent white can.
        let d = tempfile::tempdir().unwrap();
        std::fs::write(
            d.path().join("paint.csv"),
            "wavelength_nm,a,b\n400,0.2,0.9\n550,0.5,1.2\n700,0.4,0.8\n",
        )
        .unwrap();
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, d.path());
        let node = Spectra {
            source: "csv:paint.csv".into(),
            ..Default::default()
        };
        assert_eq!(node.check_files(d.path()), Ok(()));
        let mut out = node.evaluate(&ctx, &Inputs::new()).unwrap();
        let w = ctx.take_warnings();
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(
            w[0].contains("paint.csv") && w[0].contains("400–700 nm"),
            "{w:?}"
        );
        assert!(
            w[1].contains("paint.csv:3:") && w[1].contains("`b` is 1.2 at 550 nm"),
            "{w:?}"
        );
        let Some(Value::Samples(s)) = out.take("out") else {
            panic!("no samples")
        };
        assert!(s.row(1).iter().any(|&v| v > 1.1));
        // A shipped table raises neither.
        Spectra::default().evaluate(&ctx, &Inputs::new()).unwrap();
        assert!(ctx.take_warnings().is_empty());
    }

    #[test]
    fn a_table_in_percent_is_refused_before_the_run_unless_scaled() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(
            d.path().join("paint.csv"),
            "wavelength_nm,a,b\n380,20,9\n550,50,87\n780,40,30\n",
        )
        .unwrap();
        let ctx = EvalContext::standalone(SpectralGrid::DEFAULT, d.path());
        let node = Spectra {
            source: "csv:paint.csv".into(),
            ..Default::default()
        };
        // `validate`'s hook and the run say the same: file, line, sample, value, the remedy.
        let e = node.check_files(d.path()).unwrap_err();
        assert!(
            e.contains("paint.csv:3:")
                && e.contains("`a` is 50 at 550 nm")
                && e.contains("scale: 0.01"),
            "{e}"
        );
        let run = node.evaluate(&ctx, &Inputs::new()).unwrap_err().to_string();
        assert!(run.contains("`a` is 50"), "{run}");
        // Scaled, it is the same table in fractions: 0.5 at 550 nm, as the file says in percent.
        let scaled = Spectra {
            scale: 0.01,
            ..node
        };
        assert_eq!(scaled.check_files(d.path()), Ok(()));
        let mut out = scaled.evaluate(&ctx, &Inputs::new()).unwrap();
        let Some(Value::Samples(s)) = out.take("out") else {
            panic!("no samples")
        };
        let at_550 = (550.0 - SpectralGrid::DEFAULT.start) / SpectralGrid::DEFAULT.step;
        assert!((s.row(0)[at_550 as usize] - 0.5).abs() < 1e-12);
        assert!(ctx.take_warnings().is_empty());
        // `scale` is for a user's table only.
        assert!(Spectra {
            scale: 0.01,
            ..Default::default()
        }
        .check()
        .is_err());
    }

    #[test]
    fn bad_sources_are_refused_at_check_time() {
        let e = Spectra {
            source: "builtin:colorcheker".into(),
            ..Default::default()
        }
        .check()
        .unwrap_err();
        assert!(e.contains("did you mean `builtin:colorchecker"), "{e}");
        assert!(Spectra {
            source: "file.csv".into(),
            ..Default::default()
        }
        .check()
        .is_err());
    }
}
