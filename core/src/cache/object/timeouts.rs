//! The object store's time limits (the module doc of [`super`] lists them and their variables).

use std::collections::HashMap;
use std::time::Duration;

/// The probe of `ObjectCache::open` (one small `LIST`): a healthy server answers in
/// milliseconds, and a silent one must fail the run before any node starts.
pub const PROBE_TIMEOUT: Duration = Duration::from_secs(5);

/// The limits of one object-store cache.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timeouts {
    pub connect: Duration,
    pub request: Duration,
    pub operation: Duration,
}

impl Default for Timeouts {
    fn default() -> Self {
        Timeouts {
            connect: Duration::from_secs(5),
            request: Duration::from_secs(30),
            operation: Duration::from_secs(120),
        }
    }
}

impl Timeouts {
    /// The variables that set them.
    pub const VARS: [&'static str; 3] = [
        "SPECGRAPH_S3_CONNECT_TIMEOUT",
        "SPECGRAPH_S3_TIMEOUT",
        "SPECGRAPH_S3_OPERATION_TIMEOUT",
    ];

    /// The defaults, each replaced by its variable in `vars` if set: seconds, a positive
    /// decimal number up to a day. A bad value is an error naming the variable.
    pub fn from_vars(vars: &HashMap<String, String>) -> Result<Timeouts, String> {
        let mut t = Timeouts::default();
        let slots = [&mut t.connect, &mut t.request, &mut t.operation];
        for (var, slot) in Timeouts::VARS.iter().zip(slots) {
            let Some(v) = vars.get(*var).map(|v| v.trim()).filter(|v| !v.is_empty()) else {
                continue;
            };
            let secs = v
                .parse::<f64>()
                .ok()
                .filter(|s| s.is_finite() && *s > 0.0 && *s <= 86_400.0)
                .ok_or_else(|| {
                    format!(
                        "{var}=`{}`: expected seconds, a number above 0 and at most 86400",
                        crate::excerpt::excerpt(v)
                    )
                })?;
            *slot = Duration::from_secs_f64(secs);
        }
        Ok(t)
    }

    /// The probe's limit: [`PROBE_TIMEOUT`], or the request limit when shorter.
    pub fn probe(&self) -> Duration {
        PROBE_TIMEOUT.min(self.request).min(self.operation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_limit_is_set_by_its_variable_and_bad_values_are_named() {
        let vars = |k: &str, v: &str| HashMap::from([(k.to_string(), v.to_string())]);
        assert_eq!(
            Timeouts::from_vars(&HashMap::new()),
            Ok(Timeouts::default())
        );
        let t = Timeouts::from_vars(&vars("SPECGRAPH_S3_TIMEOUT", "1.5")).unwrap();
        assert_eq!(t.request, Duration::from_millis(1500));
        assert_eq!(t.probe(), Duration::from_millis(1500));
        for bad in ["0", "-1", "1e99", "NaN", "soon"] {
            let e = Timeouts::from_vars(&vars("SPECGRAPH_S3_CONNECT_TIMEOUT", bad)).unwrap_err();
            assert!(e.starts_with("SPECGRAPH_S3_CONNECT_TIMEOUT="), "{e}");
        }
    }
}
