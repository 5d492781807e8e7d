//! One Rust file read for its module references: comments, strings and `#[cfg(test)]`
//! items out, then its `mod` declarations, `use` items, paths in code and the names it defines.

use std::collections::{BTreeMap, BTreeSet};

/// The text with comments, string and char literals replaced by spaces.
pub(super) fn strip_comments_and_strings(src: &str) -> String {
    let c: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(src.len());
    let mut i = 0;
    let n = c.len();
    while i < n {
        if c[i] == '/' && i + 1 < n && c[i + 1] == '/' {
            while i < n && c[i] != '\n' {
                i += 1;
            }
        } else if c[i] == '/' && i + 1 < n && c[i + 1] == '*' {
            let mut depth = 0;
            while i < n {
                if c[i] == '/' && i + 1 < n && c[i + 1] == '*' {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && i + 1 < n && c[i + 1] == '/' {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            out.push(' ');
        } else if c[i] == 'r'
            && (i == 0
                || !is_ident(c[i - 1])
                || (c[i - 1] == 'b' && (i < 2 || !is_ident(c[i - 2]))))
            && i + 1 < n
            && (c[i + 1] == '"' || (c[i + 1] == '#' && i + 2 < n && matches!(c[i + 2], '"' | '#')))
        {
            // A raw string r"…", r#"…"#, br#"…"#.
            let mut j = i + 1;
            let mut hashes = 0;
            while j < n && c[j] == '#' {
                hashes += 1;
                j += 1;
            }
            j += 1; // the opening quote
            'raw: while j < n {
                if c[j] == '"' && (0..hashes).all(|h| j + 1 + h < n && c[j + 1 + h] == '#') {
                    j += 1 + hashes;
                    break 'raw;
                }
                j += 1;
            }
            i = j;
            out.push_str("\"\"");
        } else if c[i] == '"' {
            i += 1;
            while i < n && c[i] != '"' {
                if c[i] == '\\' {
                    i += 1;
                }
                i += 1;
            }
            i += 1;
            out.push_str("\"\"");
        } else if c[i] == '\'' {
            // A char literal ('x', '\n', '\u{…}') or a lifetime / label ('a).
            if i + 1 < n && c[i + 1] == '\\' {
                let mut j = i + 2;
                while j < n && c[j] != '\'' {
                    j += 1;
                }
                i = j + 1;
                out.push_str("' '");
            } else if i + 2 < n && c[i + 2] == '\'' {
                i += 3;
                out.push_str("' '");
            } else {
                out.push('\'');
                i += 1;
            }
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

pub(super) fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) enum Tok {
    Ident(String),
    Path, // ::
    Punct(char),
}

pub(super) fn tokenize(clean: &str) -> Vec<Tok> {
    let c: Vec<char> = clean.chars().collect();
    let mut toks = Vec::new();
    let mut i = 0;
    while i < c.len() {
        if c[i].is_whitespace() {
            i += 1;
        } else if is_ident(c[i]) {
            let start = i;
            while i < c.len() && is_ident(c[i]) {
                i += 1;
            }
            let mut word: String = c[start..i].iter().collect();
            if word == "r" && i + 1 < c.len() && c[i] == '#' && is_ident(c[i + 1]) {
                i += 1;
                let s = i;
                while i < c.len() && is_ident(c[i]) {
                    i += 1;
                }
                word = c[s..i].iter().collect();
            }
            toks.push(Tok::Ident(word));
        } else if c[i] == ':' && i + 1 < c.len() && c[i + 1] == ':' {
            toks.push(Tok::Path);
            i += 2;
        } else {
            toks.push(Tok::Punct(c[i]));
            i += 1;
        }
    }
    toks
}

pub(super) fn ident(t: Option<&Tok>) -> Option<&str> {
    match t {
        Some(Tok::Ident(s)) => Some(s),
        _ => None,
    }
}

/// Removes every item under `#[cfg(test)]`; returns the names of `#[cfg(test)] mod x;` files.
pub(super) fn drop_test_items(toks: Vec<Tok>) -> (Vec<Tok>, BTreeSet<String>) {
    let mut out = Vec::with_capacity(toks.len());
    let mut test_mods = BTreeSet::new();
    let mut i = 0;
    let is = |i: usize, t: &Tok| toks.get(i) == Some(t);
    while i < toks.len() {
        let cfg_test = is(i, &Tok::Punct('#'))
            && is(i + 1, &Tok::Punct('['))
            && ident(toks.get(i + 2)) == Some("cfg")
            && is(i + 3, &Tok::Punct('('))
            && ident(toks.get(i + 4)) == Some("test")
            && is(i + 5, &Tok::Punct(')'))
            && is(i + 6, &Tok::Punct(']'));
        if !cfg_test {
            out.push(toks[i].clone());
            i += 1;
            continue;
        }
        let mut j = i + 7;
        // Other attributes of the same item.
        while is(j, &Tok::Punct('#')) && is(j + 1, &Tok::Punct('[')) {
            let mut depth = 0;
            j += 1;
            while j < toks.len() {
                match toks[j] {
                    Tok::Punct('[') => depth += 1,
                    Tok::Punct(']') => depth -= 1,
                    _ => {}
                }
                j += 1;
                if depth == 0 {
                    break;
                }
            }
        }
        let item_start = j;
        while j < toks.len() && !matches!(toks[j], Tok::Punct(';') | Tok::Punct('{')) {
            j += 1;
        }
        if is(j, &Tok::Punct(';')) {
            let head = &toks[item_start..j];
            if let [.., Tok::Ident(m), Tok::Ident(name)] = head {
                if m == "mod" {
                    test_mods.insert(name.clone());
                }
            }
            i = j + 1;
        } else {
            let mut depth = 0;
            while j < toks.len() {
                match toks[j] {
                    Tok::Punct('{') => depth += 1,
                    Tok::Punct('}') => depth -= 1,
                    _ => {}
                }
                j += 1;
                if depth == 0 {
                    break;
                }
            }
            i = j;
        }
    }
    (out, test_mods)
}

/// Where a `use` path starts, before the crate's modules are known.
#[derive(Debug, Clone)]
pub(super) struct UseItem {
    pub(super) path: Vec<String>, // as written, `crate`/`super`/`self` included
    pub(super) glob: bool,
    pub(super) alias: Option<String>, // the name it binds (None for a glob)
    pub(super) public: bool,
}

#[derive(Debug, Default)]
pub(super) struct Parsed {
    pub(super) mods: Vec<String>, // `mod x;` declarations (not under cfg(test))
    pub(super) path_attrs: BTreeMap<String, String>, // `#[path = "…"] mod x;`
    pub(super) uses: Vec<UseItem>,
    pub(super) refs: Vec<Vec<String>>, // paths in code, as written, ≥ 2 segments
    pub(super) defines: BTreeSet<String>,
}

pub(super) fn parse_use_tree(
    toks: &[Tok],
    i: &mut usize,
    prefix: Vec<String>,
    public: bool,
    out: &mut Vec<UseItem>,
) {
    let mut path = prefix;
    if toks.get(*i) == Some(&Tok::Path) {
        *i += 1; // a leading `::`: an extern crate
        path.push("::".into());
    }
    loop {
        match toks.get(*i) {
            Some(Tok::Ident(s)) => {
                path.push(s.clone());
                *i += 1;
                if toks.get(*i) == Some(&Tok::Path) {
                    *i += 1;
                    continue;
                }
                let mut alias = path.last().cloned();
                if ident(toks.get(*i)) == Some("as") {
                    alias = ident(toks.get(*i + 1)).map(str::to_string);
                    *i += 2;
                }
                if path.last().map(String::as_str) == Some("self") {
                    path.pop();
                    if alias.as_deref() == Some("self") {
                        alias = path.last().cloned();
                    }
                }
                out.push(UseItem {
                    path,
                    glob: false,
                    alias,
                    public,
                });
                return;
            }
            Some(Tok::Punct('*')) => {
                *i += 1;
                out.push(UseItem {
                    path,
                    glob: true,
                    alias: None,
                    public,
                });
                return;
            }
            Some(Tok::Punct('{')) => {
                *i += 1;
                loop {
                    match toks.get(*i) {
                        Some(Tok::Punct('}')) => {
                            *i += 1;
                            return;
                        }
                        Some(Tok::Punct(',')) => *i += 1,
                        None => return,
                        _ => parse_use_tree(toks, i, path.clone(), public, out),
                    }
                }
            }
            _ => return,
        }
    }
}

pub(super) fn parse_file(raw: &str) -> Parsed {
    let mut p = Parsed::default();
    // `#[path = "…"]` before cleaning removes the string.
    let mut rest = raw;
    while let Some(at) = rest.find("#[path") {
        rest = &rest[at + 6..];
        let Some(q0) = rest.find('"') else { break };
        let Some(q1) = rest[q0 + 1..].find('"') else {
            break;
        };
        let file = rest[q0 + 1..q0 + 1 + q1].to_string();
        let after = &rest[q0 + 2 + q1..];
        if let Some(m) = after.find("mod ") {
            let name: String = after[m + 4..]
                .chars()
                .take_while(|c| is_ident(*c))
                .collect();
            p.path_attrs.insert(name, file);
        }
    }
    let (toks, test_mods) = drop_test_items(tokenize(&strip_comments_and_strings(raw)));
    let _ = test_mods; // test-only files are simply not declared
    let mut i = 0;
    while i < toks.len() {
        let word = ident(toks.get(i));
        let prev_is_path = i > 0 && toks[i - 1] == Tok::Path;
        match word {
            Some("mod")
                if ident(toks.get(i + 1)).is_some()
                    && toks.get(i + 2) == Some(&Tok::Punct(';')) =>
            {
                p.mods.push(ident(toks.get(i + 1)).unwrap().to_string());
                i += 3;
            }
            Some("use") if !prev_is_path => {
                let public = (i > 0 && ident(toks.get(i - 1)) == Some("pub"))
                    || (i > 0 && toks[i - 1] == Tok::Punct(')') && {
                        let mut k = i - 1;
                        while k > 0 && toks[k] != Tok::Punct('(') {
                            k -= 1;
                        }
                        k > 0 && ident(toks.get(k - 1)) == Some("pub")
                    });
                i += 1;
                parse_use_tree(&toks, &mut i, Vec::new(), public, &mut p.uses);
            }
            Some(
                kw @ ("fn" | "struct" | "enum" | "trait" | "type" | "const" | "static" | "union"
                | "mod"),
            ) => {
                let _ = kw;
                if let Some(name) = ident(toks.get(i + 1)) {
                    p.defines.insert(name.to_string());
                }
                i += 1;
            }
            Some("macro_rules") if toks.get(i + 1) == Some(&Tok::Punct('!')) => {
                if let Some(name) = ident(toks.get(i + 2)) {
                    p.defines.insert(name.to_string());
                }
                i += 1;
            }
            Some(first) if !prev_is_path && toks.get(i + 1) == Some(&Tok::Path) => {
                let mut path = vec![first.to_string()];
                let mut j = i + 1;
                while toks.get(j) == Some(&Tok::Path) {
                    match ident(toks.get(j + 1)) {
                        Some(s) => path.push(s.to_string()),
                        None => break, // `::<` turbofish or `::{`
                    }
                    j += 2;
                }
                if path.len() >= 2 {
                    p.refs.push(path);
                }
                i = j.max(i + 1);
            }
            _ => i += 1,
        }
    }
    p
}
