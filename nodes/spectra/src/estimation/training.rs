//! Training sets for the Wiener prior and the optimised bands: the shipped reflectance sets on
//! a grid, concatenated, and the ColorChecker-free cut.

use std::path::{Path, PathBuf};

use specgraph_types::{ChannelLayout, SampleSet, SpectralGrid};

use crate::spectral::builtin;
use crate::spectral::data;
use crate::spectral::resample::Interpolation;
use crate::spectral::table::SpectralTable;

/// A shipped reflectance set on `grid`: exactly what the `spectra` node gives for
/// `builtin:<name>` (all samples, Sprague, attr `source`), without the node.
pub fn builtin_set(name: &str, grid: SpectralGrid) -> Result<SampleSet, String> {
    let file = builtin::reflectance_file(name).ok_or_else(|| {
        let names = builtin::REFLECTANCE_SETS.iter().map(|(n, _, _)| *n);
        let hint = specgraph_types::suggest::nearest(name, names)
            .map(|n| format!(" (did you mean `builtin:{n}`?)"))
            .unwrap_or_default();
        format!("unknown builtin spectra `{name}`{hint}")
    })?;
    let table = data::table(file).map_err(|e| e.to_string())?;
    table.check_overlap(&grid).map_err(|e| e.to_string())?;
    let mut values = Vec::with_capacity(table.names.len() * grid.len());
    for j in 0..table.names.len() {
        values.extend(table.resampled(j, &grid, Interpolation::Sprague));
    }
    let mut set = SampleSet::new(ChannelLayout::Spectral(grid), table.names.clone(), values);
    set.attrs.insert("source".into(), format!("builtin:{name}"));
    Ok(set)
}

/// Where a reflectance set of a training or held-out list comes from: a shipped set
/// (`builtin:NAME`, or the bare `NAME` the lists have always taken) or a user's spectral CSV
/// (`csv:PATH`, relative to the folder [`ReflectanceSource::load`] is given: the graph's).
#[derive(Clone, Debug, PartialEq)]
pub enum ReflectanceSource {
    Builtin(String),
    Csv(PathBuf),
}

impl ReflectanceSource {
    /// Parse a list entry; an unknown builtin name is an error with the nearest name.
    pub fn parse(entry: &str) -> Result<ReflectanceSource, String> {
        if let Some(p) = entry.strip_prefix("csv:") {
            if p.is_empty() {
                return Err("`csv:` names no file".into());
            }
            return Ok(ReflectanceSource::Csv(p.into()));
        }
        let name = entry.strip_prefix("builtin:").unwrap_or(entry);
        if builtin::reflectance_file(name).is_none() {
            let names = builtin::REFLECTANCE_SETS.iter().map(|(n, _, _)| *n);
            let hint = specgraph_types::suggest::nearest(name, names)
                .map(|n| format!(" (did you mean `{n}`?)"))
                .unwrap_or_default();
            return Err(format!(
                "unknown builtin spectra `{name}`{hint}; a file of your own is `csv:PATH`"
            ));
        }
        Ok(ReflectanceSource::Builtin(name.into()))
    }

    /// The file a `csv:` entry reads, resolved against `base_dir`; none for a shipped set.
    pub fn file(&self, base_dir: &Path) -> Option<PathBuf> {
        match self {
            ReflectanceSource::Builtin(_) => None,
            ReflectanceSource::Csv(p) => Some(specgraph_types::files::resolve(base_dir, p)),
        }
    }

    /// The set on `grid`: a CSV (resolved against `base_dir`) as the `spectra` node reads it
    /// (Sprague where its step is uniform, linear otherwise), a shipped set as [`builtin_set`].
    pub fn load(&self, grid: SpectralGrid, base_dir: &Path) -> Result<SampleSet, String> {
        match self {
            ReflectanceSource::Builtin(name) => builtin_set(name, grid),
            ReflectanceSource::Csv(p) => {
                let path = specgraph_types::files::resolve(base_dir, p);
                let table = SpectralTable::read(&path).map_err(|e| e.to_string())?;
                table.check_overlap(&grid).map_err(|e| e.to_string())?;
                let mut values = Vec::with_capacity(table.names.len() * grid.len());
                for j in 0..table.names.len() {
                    values.extend(table.resampled(j, &grid, Interpolation::Sprague));
                }
                let mut set =
                    SampleSet::new(ChannelLayout::Spectral(grid), table.names.clone(), values);
                set.attrs
                    .insert("source".into(), format!("csv:{}", p.display()));
                Ok(set)
            }
        }
    }
}

/// Several reflectance sets (each a [`ReflectanceSource`] entry) concatenated into one
/// training set, each sample named `entry/sample`; `csv:` paths are relative to `base_dir`.
pub fn training_set(
    names: &[&str],
    grid: SpectralGrid,
    base_dir: &Path,
) -> Result<SampleSet, String> {
    let mut all = SampleSet::new(ChannelLayout::Spectral(grid), Vec::new(), Vec::new());
    for n in names {
        let s = ReflectanceSource::parse(n)?.load(grid, base_dir)?;
        all.names.extend(s.names.iter().map(|x| format!("{n}/{x}")));
        all.data.extend_from_slice(&s.data);
    }
    Ok(all)
}

/// The shipped sets the ColorChecker-free prior is trained on.
pub const TRAINING: &[&str] = &["ces99", "cri_tcs", "rawtoaces_190"];

/// Training spectra closer than this (RMS reflectance) to any ColorChecker patch are removed.
pub const EXCLUSION_RMS: f64 = 0.05;

/// A prior training set that excludes the ColorChecker: CES99 (CIE 224:2017), the CIE 13.3
/// TCS01-14 and the RAW to ACES 190 patches, minus every spectrum within [`EXCLUSION_RMS`] of a
/// ColorChecker patch (N. Ohta or BabelColor average). The data README warns that 11 of the 24
/// BabelColor patches have a RAW to ACES neighbour within 0.02 RMS; the 0.05 cut is stricter
/// than that. CQS VS is left out (VS1 is 0.007 RMS from the ColorChecker's red). Returns the set
/// and how many spectra the cut removed.
pub fn colorchecker_free_training(grid: SpectralGrid) -> Result<(SampleSet, usize), String> {
    without_colorchecker(&training_set(TRAINING, grid, Path::new(""))?, grid)
}

/// `all` minus every spectrum within [`EXCLUSION_RMS`] of a ColorChecker patch (N. Ohta or
/// BabelColor average), and how many that removed.
pub fn without_colorchecker(
    all: &SampleSet,
    grid: SpectralGrid,
) -> Result<(SampleSet, usize), String> {
    let cc = builtin_set("colorchecker_n_ohta", grid)?;
    let bc = builtin_set("colorchecker_babelcolor", grid)?;
    let mut kept = SampleSet::new(all.layout.clone(), Vec::new(), Vec::new());
    let mut removed = 0;
    for j in 0..all.len() {
        let r = all.row(j);
        let near = (0..cc.len())
            .map(|i| rms(cc.row(i), r).min(rms(bc.row(i), r)))
            .fold(f64::INFINITY, f64::min);
        if near <= EXCLUSION_RMS {
            removed += 1;
        } else {
            kept.names.push(all.names[j].clone());
            kept.data.extend_from_slice(r);
        }
    }
    Ok((kept, removed))
}

/// RMS difference of two spectra.
pub fn rms(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / a.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_builtin_set_is_its_table_on_the_grid_and_unknown_names_suggest() {
        // Independent expectation: the shipped N. Ohta table holds 24 patches, each resampled
        // onto the default 81-sample grid, reflectances in [0, 1].
        let s = builtin_set("colorchecker_n_ohta", SpectralGrid::DEFAULT).unwrap();
        assert_eq!(s.len(), 24);
        assert_eq!(s.data.len(), 24 * 81);
        assert!(s.data.iter().all(|v| (-0.01..=1.01).contains(v)));
        assert_eq!(
            s.attrs.get("source").map(String::as_str),
            Some("builtin:colorchecker_n_ohta")
        );
        let e = builtin_set("colorchecker_n_ohtaa", SpectralGrid::DEFAULT).unwrap_err();
        assert!(
            e.contains("did you mean `builtin:colorchecker_n_ohta`"),
            "{e}"
        );
        // The cut removes the ColorChecker itself entirely (RMS 0 ≤ EXCLUSION_RMS).
        let (kept, removed) = without_colorchecker(&s, SpectralGrid::DEFAULT).unwrap();
        assert_eq!((kept.len(), removed), (0, 24));
    }
}
