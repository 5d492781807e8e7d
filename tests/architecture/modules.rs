//! A crate target's module tree (from its root through `mod` declarations) and its file
//! graph: each file's references resolved, through re-exports, to the file that defines them.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use super::source::{parse_file, Parsed};

pub(super) struct Module {
    pub(super) path: Vec<String>,
    pub(super) file: PathBuf, // relative to the workspace root
    pub(super) parsed: Parsed,
}

/// Reads a file relative to the workspace root.
pub(super) type Reader<'a> = &'a dyn Fn(&Path) -> Option<String>;

/// The modules reachable from one crate root, in discovery order (the root first).
pub(super) fn module_tree(root_file: &Path, read: Reader) -> Vec<Module> {
    let mut mods = Vec::new();
    let mut stack = vec![(Vec::<String>::new(), root_file.to_path_buf())];
    let mut seen = BTreeSet::new();
    while let Some((path, file)) = stack.pop() {
        if !seen.insert(file.clone()) {
            continue;
        }
        let Some(text) = read(&file) else { continue };
        let parsed = parse_file(&text);
        let dir = file.parent().unwrap_or(Path::new("")).to_path_buf();
        let stem = file.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        let owns_dir = path.is_empty() || stem == "mod";
        let child_dir = if owns_dir {
            dir.clone()
        } else {
            dir.join(stem)
        };
        for m in &parsed.mods {
            let mut child = path.clone();
            child.push(m.clone());
            if let Some(p) = parsed.path_attrs.get(m) {
                stack.push((child, normalise(&dir.join(p))));
                continue;
            }
            let flat = child_dir.join(format!("{m}.rs"));
            let nested = child_dir.join(m).join("mod.rs");
            let f = if read(&flat).is_some() { flat } else { nested };
            stack.push((child, f));
        }
        mods.push(Module { path, file, parsed });
    }
    mods
}

pub(super) fn normalise(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            std::path::Component::ParentDir => {
                out.pop();
            }
            std::path::Component::CurDir => {}
            c => out.push(c),
        }
    }
    out
}

pub(super) struct Graph {
    pub(super) files: Vec<PathBuf>,
    pub(super) modules: Vec<Vec<String>>,
    pub(super) edges: Vec<BTreeSet<usize>>,
}

pub(super) struct Resolver<'a> {
    pub(super) mods: &'a [Module],
    pub(super) by_path: BTreeMap<Vec<String>, usize>,
    /// Per module: re-exported name → absolute target (None: outside the crate).
    pub(super) reexports: Vec<BTreeMap<String, Option<Vec<String>>>>,
    pub(super) globs: Vec<Vec<Vec<String>>>,
}

impl Resolver<'_> {
    /// A path as written in module `m` made absolute (None: another crate, or a local name).
    pub(super) fn absolute(
        &self,
        m: usize,
        path: &[String],
        aliases: &BTreeMap<String, Vec<String>>,
    ) -> Option<Vec<String>> {
        let here = &self.mods[m].path;
        let first = path.first()?.as_str();
        let (mut base, rest) = match first {
            "crate" => (Vec::new(), &path[1..]),
            "self" => (here.clone(), &path[1..]),
            "super" => {
                let mut b = here.clone();
                let mut k = 0;
                while path.get(k).map(String::as_str) == Some("super") {
                    b.pop();
                    k += 1;
                }
                (b, &path[k..])
            }
            name if self.mods[m].parsed.mods.iter().any(|c| c == name) => (here.clone(), path),
            name => match aliases.get(name) {
                Some(target) => (target.clone(), &path[1..]),
                None => return None,
            },
        };
        base.extend(rest.iter().cloned());
        Some(base)
    }

    /// The module whose file defines what `path` names.
    pub(super) fn resolve(&self, path: &[String], depth: usize) -> Option<usize> {
        let k = (0..=path.len())
            .rev()
            .find(|k| self.by_path.contains_key(&path[..*k]))?;
        let m = self.by_path[&path[..k]];
        if k == path.len() || depth > 16 {
            return Some(m);
        }
        let name = &path[k];
        if let Some(target) = self.reexports[m].get(name) {
            let mut full = target.clone()?;
            full.extend(path[k + 1..].iter().cloned());
            return self.resolve(&full, depth + 1);
        }
        if !self.mods[m].parsed.defines.contains(name) {
            for g in &self.globs[m] {
                if let Some(&gm) = self.by_path.get(g) {
                    if self.mods[gm].parsed.defines.contains(name)
                        || self.reexports[gm].contains_key(name)
                    {
                        let mut full = g.clone();
                        full.extend(path[k..].iter().cloned());
                        return self.resolve(&full, depth + 1);
                    }
                }
            }
        }
        Some(m)
    }
}

pub(super) fn file_graph(mods: &[Module]) -> Graph {
    let by_path: BTreeMap<Vec<String>, usize> = mods
        .iter()
        .enumerate()
        .map(|(i, m)| (m.path.clone(), i))
        .collect();
    let mut r = Resolver {
        mods,
        by_path,
        reexports: vec![BTreeMap::new(); mods.len()],
        globs: vec![Vec::new(); mods.len()],
    };
    // Pass 1: every file's aliases and re-exports, made absolute.
    let mut aliases: Vec<BTreeMap<String, Vec<String>>> = vec![BTreeMap::new(); mods.len()];
    for (i, m) in mods.iter().enumerate() {
        for u in &m.parsed.uses {
            let abs = r.absolute(i, &u.path, &aliases[i]);
            if let (Some(alias), Some(abs)) = (&u.alias, &abs) {
                aliases[i].insert(alias.clone(), abs.clone());
            }
            if u.public {
                match (&u.alias, u.glob) {
                    (Some(alias), false) => {
                        r.reexports[i].insert(alias.clone(), abs);
                    }
                    (_, true) => {
                        if let Some(abs) = abs {
                            r.globs[i].push(abs);
                        }
                    }
                    _ => {}
                }
            }
        }
    }
    // Pass 2: the dependencies.
    let mut edges = vec![BTreeSet::new(); mods.len()];
    for (i, m) in mods.iter().enumerate() {
        let mut targets = Vec::new();
        for u in m.parsed.uses.iter().filter(|u| !u.public) {
            let Some(abs) = r.absolute(i, &u.path, &aliases[i]) else {
                continue;
            };
            if !u.glob && r.by_path.contains_key(&abs) {
                continue; // a module imported as a name
            }
            targets.push(abs);
        }
        for path in &m.parsed.refs {
            if let Some(abs) = r.absolute(i, path, &aliases[i]) {
                targets.push(abs);
            }
        }
        for t in targets {
            if let Some(j) = r.resolve(&t, 0) {
                if j != i {
                    edges[i].insert(j);
                }
            }
        }
    }
    Graph {
        files: mods.iter().map(|m| m.file.clone()).collect(),
        modules: mods.iter().map(|m| m.path.clone()).collect(),
        edges,
    }
}
