//! Timing helpers: the median of repeated runs, robust to a noisy shared machine.

use std::time::Instant;

/// Median wall time in milliseconds of `reps` calls of `f` (after one warm-up call).
pub fn median_ms<T>(reps: usize, mut f: impl FnMut() -> T) -> f64 {
    std::hint::black_box(f());
    let mut v: Vec<f64> = (0..reps.max(1))
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// The repository root (the bench crate's parent folder).
pub fn repo() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Replace the text between `<!-- {name}:begin … -->` and `<!-- {name}:end -->` in README.md
/// with `body`, so the README's tables are the ones the benchmark just measured. A README
/// without the markers is left alone (and said so).
pub fn update_readme(name: &str, body: &str) {
    let path = repo().join("README.md");
    let Ok(text) = std::fs::read_to_string(&path) else {
        println!("(cannot read {})", path.display());
        return;
    };
    let begin = format!("<!-- {name}:begin");
    let end = format!("<!-- {name}:end -->");
    let (Some(b), Some(e)) = (text.find(&begin), text.find(&end)) else {
        println!("(README.md has no `{name}` markers; not updated)");
        return;
    };
    let Some(line_end) = text[b..].find('\n').map(|i| b + i + 1) else {
        return;
    };
    if e < line_end {
        return;
    }
    let new = format!("{}{}\n{}", &text[..line_end], body.trim_end(), &text[e..]);
    match std::fs::write(&path, new) {
        Ok(()) => println!("(README.md `{name}` table updated)"),
        Err(e) => println!("(cannot write {}: {e})", path.display()),
    }
}
