//! What `nband_trace`'s firefly controls did, as the `image`'s attributes and the run report's
//! note: `nband_trace.firefly` (the sentence) and `nband_trace.firefly_tally` (the exact integer
//! tallies, so the shards of a render add up to the whole render's attributes, bit for bit).

use std::collections::BTreeMap;

use specgraph_render::firefly::FireflyStats;

/// The attribute holding the sentence the run report prints.
pub const SUMMARY_ATTR: &str = "nband_trace.firefly";
/// The attribute holding the tallies: paths, clamped, regularised, energy, removed.
pub const TALLY_ATTR: &str = "nband_trace.firefly_tally";

/// What the controls did, in words: what a user reads in the run report.
pub fn summary(s: &FireflyStats, clamp: Option<f64>, regularise: Option<f64>) -> String {
    let mut parts = Vec::new();
    if let Some(c) = clamp {
        parts.push(format!(
            "clamp_indirect {c}: {} of {} paths clamped, {:.3} % of the energy removed (biased)",
            s.clamped,
            s.paths,
            100.0 * s.removed_fraction()
        ));
    }
    if let Some(r) = regularise {
        parts.push(format!(
            "regularise {r}: {} near-specular vertices roughened (biased)",
            s.regularised
        ));
    }
    parts.join("; ")
}

/// Record `s` in an image's attributes (both attributes).
pub fn record(
    attrs: &mut BTreeMap<String, String>,
    s: &FireflyStats,
    clamp: Option<f64>,
    regularise: Option<f64>,
) {
    attrs.insert(SUMMARY_ATTR.into(), summary(s, clamp, regularise));
    attrs.insert(
        TALLY_ATTR.into(),
        format!(
            "{} {} {} {} {}",
            s.paths, s.clamped, s.regularised, s.energy, s.removed
        ),
    );
}

/// The tallies an image's attributes hold (`None` without firefly control, or if unreadable).
pub fn tally(attrs: &BTreeMap<String, String>) -> Option<FireflyStats> {
    let t = attrs.get(TALLY_ATTR)?;
    let v: Vec<&str> = t.split(' ').collect();
    let [paths, clamped, regularised, energy, removed] = v.as_slice() else {
        return None;
    };
    Some(FireflyStats {
        paths: paths.parse().ok()?,
        clamped: clamped.parse().ok()?,
        regularised: regularised.parse().ok()?,
        energy: energy.parse().ok()?,
        removed: removed.parse().ok()?,
    })
}

/// The sum of the shards' tallies (integer sums: the whole render's, exactly); `None` if a
/// shard has none.
pub fn merged(parts: &[&BTreeMap<String, String>]) -> Option<FireflyStats> {
    let mut total = FireflyStats::default();
    for p in parts {
        total.merge(&tally(p)?);
    }
    Some(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tallies_round_trip_and_merge() {
        let s = FireflyStats {
            paths: 100,
            clamped: 7,
            regularised: 3,
            energy: u128::MAX / 4,
            removed: 12345,
        };
        let mut a = BTreeMap::new();
        record(&mut a, &s, Some(2.0), None);
        assert_eq!(tally(&a), Some(s));
        assert!(a[SUMMARY_ATTR].starts_with("clamp_indirect 2: 7 of 100 paths clamped"));
        let mut b = BTreeMap::new();
        record(&mut b, &s, Some(2.0), None);
        let m = merged(&[&a, &b]).unwrap();
        assert_eq!((m.paths, m.clamped, m.removed), (200, 14, 24690));
        assert_eq!(merged(&[&a, &BTreeMap::new()]), None);
    }
}
