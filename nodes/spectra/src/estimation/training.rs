//! Training sets for the Wiener prior and the optimised bands: the shipped reflectance sets on
//! a grid, concatenated, and the ColorChecker-free cut.

use specgraph_types::{ChannelLayout, SampleSet, SpectralGrid};

use crate::spectral::builtin;
use crate::spectral::data;
use crate::spectral::resample::Interpolation;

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

/// Several builtin sets concatenated into one training set.
pub fn training_set(names: &[&str], grid: SpectralGrid) -> Result<SampleSet, String> {
    let mut all = SampleSet::new(ChannelLayout::Spectral(grid), Vec::new(), Vec::new());
    for n in names {
        let s = builtin_set(n, grid)?;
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
    without_colorchecker(&training_set(TRAINING, grid)?, grid)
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
