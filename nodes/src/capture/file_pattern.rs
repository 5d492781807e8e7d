//! File patterns for bracketed series (`load_exposures`' `paths`): a glob whose file-name
//! extension matches in any case — cameras write `.JPG`, phones `.jpeg`, users type `*.jpg` —
//! and, when a pattern matches nothing, what the folder does hold, with the pattern that would
//! have matched it.
//!
//! The folders of a pattern and the file name's stem match as `glob` does (case-sensitively, as
//! the file system does on Linux); only the extension after the last `.` of the file-name part
//! ignores case, so `IMG_*.jpg` finds `IMG_1.JPG` but not `img_1.jpg`.

use std::path::{Path, PathBuf};

/// Why a pattern gave no files.
#[derive(Debug, thiserror::Error)]
pub enum PatternError {
    #[error("bad glob pattern: {0}")]
    Bad(String),
    #[error("the pattern matches no file{0}")]
    NoMatch(String),
}

fn split_ext(name: &str) -> (&str, Option<&str>) {
    match name.rsplit_once('.') {
        Some((stem, ext)) if !stem.is_empty() => (stem, Some(ext)),
        _ => (name, None),
    }
}

const SENSITIVE: glob::MatchOptions = glob::MatchOptions {
    case_sensitive: true,
    require_literal_separator: true,
    require_literal_leading_dot: true,
};

/// A file-name pattern, compiled once: the stem by `glob` rules, the extension by `glob` rules
/// ignoring case; a pattern without an extension (`shots/*`) matches whole names.
struct NamePattern {
    stem: glob::Pattern,
    ext: Option<glob::Pattern>,
}

impl NamePattern {
    fn new(pat: &str) -> Result<NamePattern, PatternError> {
        let compile = |p: &str| glob::Pattern::new(p).map_err(|e| PatternError::Bad(e.to_string()));
        Ok(match split_ext(pat) {
            (stem, Some(ext)) => NamePattern {
                stem: compile(stem)?,
                ext: Some(compile(ext)?),
            },
            (_, None) => NamePattern {
                stem: compile(pat)?,
                ext: None,
            },
        })
    }

    fn matches(&self, name: &str) -> bool {
        let insensitive = glob::MatchOptions {
            case_sensitive: false,
            ..SENSITIVE
        };
        match (&self.ext, split_ext(name)) {
            (Some(pe), (ns, Some(ne))) => {
                self.stem.matches_with(ns, SENSITIVE) && pe.matches_with(ne, insensitive)
            }
            (None, _) => self.stem.matches_with(name, SENSITIVE),
            (Some(_), (_, None)) => false,
        }
    }
}

/// The files `pattern` (an absolute or graph-relative path with `*`, `?` or `[…]`) matches, in
/// name order. Folders in the pattern expand as `glob` does.
pub fn expand(pattern: &Path) -> Result<Vec<PathBuf>, PatternError> {
    let (Some(parent), Some(file)) = (pattern.parent(), pattern.file_name()) else {
        return Err(PatternError::Bad(format!(
            "`{}` names no file",
            pattern.display()
        )));
    };
    let file = file.to_string_lossy();
    let parent_text = parent.to_string_lossy();
    let folders: Vec<PathBuf> = if parent_text.contains(['*', '?', '[']) {
        glob::glob(&parent_text)
            .map_err(|e| PatternError::Bad(e.to_string()))?
            .filter_map(Result::ok)
            .filter(|p| p.is_dir())
            .collect()
    } else {
        vec![parent.to_path_buf()]
    };
    let file = NamePattern::new(&file)?;
    let mut out = Vec::new();
    for folder in folders {
        let Ok(entries) = std::fs::read_dir(&folder) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if file.matches(&name) && e.path().is_file() {
                out.push(folder.join(&name));
            }
        }
    }
    out.sort();
    if out.is_empty() {
        return Err(PatternError::NoMatch(no_match_hint(pattern)));
    }
    Ok(out)
}

/// For a pattern that matched nothing: the folder's files (a few, and how many), and a
/// did-you-mean — the pattern with the extension that would match most of them.
fn no_match_hint(pattern: &Path) -> String {
    let Some(folder) = pattern.parent().filter(|p| p.is_dir()) else {
        return match pattern.parent() {
            Some(p) => format!("; the folder {} does not exist", p.display()),
            None => String::new(),
        };
    };
    let mut names: Vec<String> = std::fs::read_dir(folder)
        .map(|r| {
            r.flatten()
                .filter(|e| e.path().is_file())
                .map(|e| e.file_name().to_string_lossy().to_string())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    if names.is_empty() {
        return format!("; {} holds no file", folder.display());
    }
    let file = pattern
        .file_name()
        .map(|f| f.to_string_lossy().to_string())
        .unwrap_or_default();
    let (stem, _) = split_ext(&file);
    // The extension that, with the pattern's stem, matches the most files.
    let mut best: Option<(usize, String)> = None;
    let mut exts: Vec<String> = names
        .iter()
        .filter_map(|n| split_ext(n).1.map(str::to_string))
        .collect();
    exts.sort();
    exts.dedup();
    for ext in exts {
        let candidate = format!("{stem}.{ext}");
        let Ok(compiled) = NamePattern::new(&candidate) else {
            continue;
        };
        let count = names.iter().filter(|n| compiled.matches(n)).count();
        if count > 0 && best.as_ref().is_none_or(|(c, _)| count > *c) {
            best = Some((count, candidate));
        }
    }
    let shown: Vec<&str> = names.iter().take(5).map(String::as_str).collect();
    let listing = format!(
        "{} holds {} file{}: {}{}",
        folder.display(),
        names.len(),
        if names.len() == 1 { "" } else { "s" },
        shown.join(", "),
        if names.len() > 5 { ", …" } else { "" }
    );
    match best {
        Some((count, p)) => format!(
            "; {listing} (did you mean `{p}`? it matches {count} file{})",
            if count == 1 { "" } else { "s" }
        ),
        None => format!("; {listing}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn folder(names: &[&str]) -> tempfile::TempDir {
        let d = tempfile::tempdir().unwrap();
        for n in names {
            std::fs::write(d.path().join(n), b"x").unwrap();
        }
        d
    }

    fn names(v: &[PathBuf]) -> Vec<String> {
        v.iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().to_string())
            .collect()
    }

    #[test]
    fn the_extension_matches_in_any_case_and_the_stem_as_written() {
        let d = folder(&[
            "IMG_1.JPG",
            "IMG_2.jpg",
            "IMG_3.Jpg",
            "img_4.jpg",
            "IMG_5.png",
        ]);
        let got = expand(&d.path().join("IMG_*.jpg")).unwrap();
        assert_eq!(names(&got), ["IMG_1.JPG", "IMG_2.jpg", "IMG_3.Jpg"]);
        let all = expand(&d.path().join("*")).unwrap();
        assert_eq!(all.len(), 5);
        // Character classes and `?` keep their meaning on both parts.
        let some = expand(&d.path().join("IMG_[12].?PG")).unwrap();
        assert_eq!(names(&some), ["IMG_1.JPG", "IMG_2.jpg"]);
    }

    #[test]
    fn no_match_lists_the_folder_and_suggests_the_extension_that_matches() {
        let d = folder(&[
            "IMG_1.jpeg",
            "IMG_2.jpeg",
            "IMG_3.jpeg",
            "notes.txt",
            "IMG_9.tif",
        ]);
        let e = expand(&d.path().join("IMG_*.jpg")).unwrap_err().to_string();
        assert!(e.starts_with("the pattern matches no file; "), "{e}");
        assert!(e.contains("holds 5 files: IMG_1.jpeg, IMG_2.jpeg"), "{e}");
        assert!(
            e.contains("did you mean `IMG_*.jpeg`? it matches 3 files"),
            "{e}"
        );
        let gone = expand(&d.path().join("nowhere/*.jpg"))
            .unwrap_err()
            .to_string();
        assert!(gone.contains("does not exist"), "{gone}");
    }
}
