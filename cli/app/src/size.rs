//! The disk cache's cap as people write it: `10G`, `500MiB`, `1.5K`, `1024` (ripgrep's
//! `grep-cli::human::parse_human_readable_size`, with binary multiples as sccache's
//! `SCCACHE_CACHE_SIZE`).

/// A cap that is not a size. The text is the one the CLI has always printed for
/// `--cache-size`, so Python's `cache_size=` says the same.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("cache size `{text}`: expected bytes or a number with K, M, G or T (e.g. 10G, 500MiB)")]
pub struct SizeError {
    pub text: String,
}

/// Bytes, or a number (fractions allowed) followed by K, M, G or T, binary multiples, with an
/// optional `B` or `iB`; spaces around the number are ignored.
pub fn parse_size(text: &str) -> Result<u64, SizeError> {
    parse(text).ok_or_else(|| SizeError {
        text: specgraph_core::excerpt::excerpt(text).into_owned(),
    })
}

fn parse(s: &str) -> Option<u64> {
    let t = s.trim();
    let t = t
        .strip_suffix("iB")
        .or_else(|| t.strip_suffix('B'))
        .unwrap_or(t);
    let (num, mult) = match t.char_indices().last()? {
        (i, 'K' | 'k') => (&t[..i], 1u64 << 10),
        (i, 'M' | 'm') => (&t[..i], 1 << 20),
        (i, 'G' | 'g') => (&t[..i], 1 << 30),
        (i, 'T' | 't') => (&t[..i], 1 << 40),
        _ => (t, 1),
    };
    let v: f64 = num.trim().parse().ok()?;
    // The product is checked in f64 before the cast, which would saturate silently.
    (v.is_finite() && v >= 0.0 && v * (mult as f64) < u64::MAX as f64)
        .then_some((v * mult as f64) as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_with_and_without_units() {
        for (text, bytes) in [
            ("1024", 1024),
            ("0", 0),
            ("1.5K", 1536),
            ("1.5k", 1536),
            ("200M", 200 << 20),
            ("500MiB", 500 << 20),
            ("10G", 10 << 30),
            ("10GB", 10 << 30),
            ("10GiB", 10 << 30),
            ("2T", 2 << 40),
            (" 3 G ", 3 << 30),
            ("512B", 512),
        ] {
            assert_eq!(parse_size(text), Ok(bytes), "{text}");
        }
    }

    #[test]
    fn what_is_not_a_size_is_an_error_quoting_it() {
        for text in [
            "", " ", "lots", "G", "KB", "-1", "-1G", "1X", "NaN", "infG", "1e30T", "10 G B",
        ] {
            let e = parse_size(text).expect_err(text);
            assert_eq!(e.text, text);
            assert!(
                e.to_string().starts_with(&format!("cache size `{text}`: ")),
                "{e}"
            );
        }
    }
}
