//! Whether a `--cache` value names an object store or a folder (issue 23).
//!
//! A value that looks like a URL (`scheme:/…`, the scheme a letter then letters, digits, `+`,
//! `.` or `-`, RFC 3986) is never a folder: `S3://bucket/x` and `s3:/bucket/x` silently became
//! local folders named `S3:` and `s3:`, and the shared cache was not used. Only exactly
//! `s3://bucket[/prefix]` with a valid bucket name is an object store; any other URL-looking
//! value is an error with a did-you-mean. A one-letter scheme is a Windows drive (`C:/cache`),
//! a folder.

/// A `--cache` value that looks like a URL but is not a usable `s3://` URL.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--cache `{given}`: {problem}{}", suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default())]
pub struct CacheUrlError {
    /// The value as given (cut to an excerpt).
    pub given: String,
    pub problem: String,
    pub suggestion: Option<String>,
}

/// Whether `value` looks like a URL (a scheme of two characters or more, then `:/`).
pub fn looks_like_url(value: &str) -> bool {
    let Some((scheme, _)) = value.split_once(":/") else {
        return false;
    };
    let mut chars = scheme.chars();
    chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && scheme.len() >= 2
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '.' | '-'))
}

/// `value` checked as an object-store URL: itself when it is `s3://bucket[/prefix]` with a
/// valid bucket name, else why not and what was probably meant.
pub fn check_url(value: &str) -> Result<&str, CacheUrlError> {
    let fail = |problem: String, suggestion: Option<String>| CacheUrlError {
        given: specgraph_core::excerpt::excerpt(value).into_owned(),
        problem,
        suggestion,
    };
    let (scheme, rest) = value.split_once(':').unwrap_or((value, ""));
    let path = rest.trim_start_matches('/');
    if !scheme.eq_ignore_ascii_case("s3") {
        return Err(fail(
            format!("`{scheme}:` is not a cache URL; a cache is a folder or `s3://bucket/prefix`"),
            Some(format!("s3://{path}")).filter(|_| !path.is_empty()),
        ));
    }
    let canonical = format!("s3://{path}");
    if scheme != "s3" || !rest.starts_with("//") || rest.starts_with("///") {
        return Err(fail(
            "an object-store URL is written exactly `s3://bucket/prefix`".into(),
            Some(canonical),
        ));
    }
    let bucket = path.split('/').next().unwrap_or("");
    if let Some(problem) = bucket_problem(bucket) {
        return Err(fail(problem, None));
    }
    Ok(value)
}

/// What is wrong with an S3 bucket name (3–63 characters: lowercase letters, digits, `.` and
/// `-`, AWS's rules; uppercase and `_` as legacy buckets and S3-compatible servers allow).
fn bucket_problem(bucket: &str) -> Option<String> {
    let shown = specgraph_core::excerpt::excerpt(bucket);
    if !(3..=63).contains(&bucket.chars().count()) {
        return Some(format!(
            "bucket name `{shown}` must have 3 to 63 characters (s3://bucket/prefix)"
        ));
    }
    if let Some(c) = bucket
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_')))
    {
        return Some(format!(
            "bucket name `{shown}` has `{}`, but a bucket name has only letters, digits, `.`, `-` and `_`",
            c.escape_default()
        ));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_well_formed_s3_url_is_an_object_store() {
        assert_eq!(check_url("s3://bucket/x"), Ok("s3://bucket/x"));
        assert_eq!(check_url("s3://my.bucket-1"), Ok("s3://my.bucket-1"));
        for folder in ["/tmp/cache", "cache", "./s3://b", "C:/cache", "a:b", "s3"] {
            assert!(!looks_like_url(folder), "{folder}");
        }
        for url in ["S3://b/x", "s3:/b/x", "gs://b/x", "http://h/x", "s3+x://b"] {
            assert!(looks_like_url(url), "{url}");
        }
    }

    #[test]
    fn mis_cased_or_malformed_urls_say_what_was_meant() {
        let e = check_url("S3://bucket/x").unwrap_err();
        assert_eq!(e.suggestion.as_deref(), Some("s3://bucket/x"));
        assert_eq!(
            e.to_string(),
            "--cache `S3://bucket/x`: an object-store URL is written exactly \
             `s3://bucket/prefix` (did you mean `s3://bucket/x`?)"
        );
        let e = check_url("s3:/bucket/x").unwrap_err();
        assert_eq!(e.suggestion.as_deref(), Some("s3://bucket/x"));
        let e = check_url("s3:///bucket/x").unwrap_err();
        assert_eq!(e.suggestion.as_deref(), Some("s3://bucket/x"));
        let e = check_url("gs://bucket/x").unwrap_err();
        assert!(e.problem.starts_with("`gs:` is not a cache URL"), "{e}");
    }

    /// The panic of issue 23 (object_store's InvalidUriChar, exit 101) is this error now.
    #[test]
    fn a_bucket_name_with_a_space_is_an_error_not_a_panic() {
        let e = check_url("s3://bucket with space/x").unwrap_err();
        assert_eq!(
            e.problem,
            "bucket name `bucket with space` has ` `, but a bucket name has only letters, \
             digits, `.`, `-` and `_`"
        );
        assert!(check_url("s3://ab/x").is_err());
        assert!(check_url("s3:///x").is_err());
    }
}
