//! `cache clear --older-than DAYS`: an age in days as people write it (`30`, `0.5`, `1e3`),
//! parsed without a panic whatever the number.

use std::time::Duration;

/// An age that is not a non-negative number of days.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--older-than `{text}`: expected a non-negative number of days (e.g. 30 or 0.5)")]
pub struct AgeError {
    pub text: String,
}

/// The age `text` days. An age beyond what a [`Duration`] holds (`1e99`) is the longest one:
/// nothing in a cache is that old, so nothing is removed — the meaning of the words, where
/// `Duration::from_secs_f64` would panic.
pub fn parse_days(text: &str) -> Result<Duration, AgeError> {
    let err = || AgeError {
        text: text.to_string(),
    };
    let days: f64 = text.trim().parse().map_err(|_| err())?;
    if days.is_nan() || days < 0.0 {
        return Err(err());
    }
    Ok(Duration::try_from_secs_f64(days * 86400.0).unwrap_or(Duration::MAX))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn days_become_seconds() {
        assert_eq!(parse_days("30"), Ok(Duration::from_secs(30 * 86400)));
        assert_eq!(parse_days(" 0.5 "), Ok(Duration::from_secs(43200)));
        assert_eq!(parse_days("0"), Ok(Duration::ZERO));
    }

    #[test]
    fn an_age_too_long_for_a_duration_is_the_longest_not_a_panic() {
        for huge in ["1e99", "1e300", "inf", "1.8e308"] {
            assert_eq!(parse_days(huge), Ok(Duration::MAX), "{huge}");
        }
    }

    #[test]
    fn what_is_not_a_non_negative_number_is_an_error_quoting_it() {
        for bad in ["-1", "NaN", "lots", "", "3 days", "-inf"] {
            let e = parse_days(bad).unwrap_err();
            assert_eq!(e.text, bad);
            assert!(e.to_string().starts_with(&format!("--older-than `{bad}`")));
        }
    }
}
