//! Circles: strongly connected files, and folders (sibling modules), of a crate target.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use super::modules::{file_graph, Module};

/// Strongly connected components of ≥ 2 nodes (Tarjan), each sorted.
pub(super) fn circles(n: usize, edges: &[BTreeSet<usize>]) -> Vec<Vec<usize>> {
    struct T<'a> {
        edges: &'a [BTreeSet<usize>],
        index: Vec<Option<usize>>,
        low: Vec<usize>,
        on: Vec<bool>,
        stack: Vec<usize>,
        next: usize,
        out: Vec<Vec<usize>>,
    }
    fn visit(t: &mut T, v: usize) {
        t.index[v] = Some(t.next);
        t.low[v] = t.next;
        t.next += 1;
        t.stack.push(v);
        t.on[v] = true;
        for &w in t.edges[v].clone().iter() {
            match t.index[w] {
                None => {
                    visit(t, w);
                    t.low[v] = t.low[v].min(t.low[w]);
                }
                Some(iw) if t.on[w] => t.low[v] = t.low[v].min(iw),
                _ => {}
            }
        }
        if Some(t.low[v]) == t.index[v] {
            let mut scc = Vec::new();
            loop {
                let w = t.stack.pop().unwrap();
                t.on[w] = false;
                scc.push(w);
                if w == v {
                    break;
                }
            }
            if scc.len() > 1 {
                scc.sort();
                t.out.push(scc);
            }
        }
    }
    let mut t = T {
        edges,
        index: vec![None; n],
        low: vec![0; n],
        on: vec![false; n],
        stack: Vec::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in 0..n {
        if t.index[v].is_none() {
            visit(&mut t, v);
        }
    }
    t.out
}

/// One cycle through the first member of `scc`, staying inside it (breadth first).
pub(super) fn witness(scc: &[usize], edges: &[BTreeSet<usize>]) -> Vec<usize> {
    let start = scc[0];
    let inside: BTreeSet<usize> = scc.iter().copied().collect();
    let mut prev = BTreeMap::new();
    let mut queue = std::collections::VecDeque::from([start]);
    while let Some(v) = queue.pop_front() {
        for &w in &edges[v] {
            if !inside.contains(&w) {
                continue;
            }
            if w == start {
                let mut path = vec![start];
                let mut x = v;
                while x != start {
                    path.push(x);
                    x = prev[&x];
                }
                path.push(start);
                let n = path.len();
                path[1..n - 1].reverse();
                return path;
            }
            if let std::collections::btree_map::Entry::Vacant(e) = prev.entry(w) {
                e.insert(v);
                queue.push_back(w);
            }
        }
    }
    scc.to_vec()
}

/// A circle: its key (sorted members joined by ` <-> `) and one cycle through it.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub(super) struct Circle {
    pub(super) key: String,
    pub(super) cycle: String,
}

pub(super) fn circle(names: &[String], scc: &[usize], edges: &[BTreeSet<usize>]) -> Circle {
    let mut scc = scc.to_vec();
    scc.sort_by(|a, b| names[*a].cmp(&names[*b]));
    let members: Vec<&str> = scc.iter().map(|&i| names[i].as_str()).collect();
    let one: Vec<&str> = witness(&scc, edges)
        .iter()
        .map(|&i| names[i].as_str())
        .collect();
    let mut through = vec![one.join(" -> ")];
    if scc.len() > 2 {
        // The members that use each other directly, both ways.
        for (k, &a) in scc.iter().enumerate() {
            for &b in &scc[k + 1..] {
                if edges[a].contains(&b) && edges[b].contains(&a) {
                    through.push(format!("{} <-> {}", names[a], names[b]));
                }
            }
        }
    }
    Circle {
        key: members.join(" <-> "),
        cycle: through.join("; "),
    }
}

pub(super) fn slash(p: &Path) -> String {
    p.to_string_lossy().replace('\\', "/")
}

/// The file circles and folder circles of one crate target.
pub(super) fn target_circles(mods: &[Module]) -> Vec<Circle> {
    let g = file_graph(mods);
    let names: Vec<String> = g.files.iter().map(|f| slash(f)).collect();
    let mut found: Vec<Circle> = circles(g.files.len(), &g.edges)
        .iter()
        .map(|s| circle(&names, s, &g.edges))
        .collect();
    // Folder level: nodes are modules; an edge between the two siblings under the common ancestor.
    let by_path: BTreeMap<&[String], usize> = g
        .modules
        .iter()
        .enumerate()
        .map(|(i, m)| (m.as_slice(), i))
        .collect();
    let mut sib = vec![BTreeSet::new(); g.modules.len()];
    for (a, targets) in g.edges.iter().enumerate() {
        for &b in targets {
            let (ma, mb) = (&g.modules[a], &g.modules[b]);
            let k = ma.iter().zip(mb.iter()).take_while(|(x, y)| x == y).count();
            if k < ma.len() && k < mb.len() {
                if let (Some(&sa), Some(&sb)) = (by_path.get(&ma[..=k]), by_path.get(&mb[..=k])) {
                    sib[sa].insert(sb);
                }
            }
        }
    }
    let is_folder = |i: usize| {
        g.modules
            .iter()
            .any(|m| m.len() > g.modules[i].len() && m.starts_with(&g.modules[i]))
    };
    let folder_names: Vec<String> = (0..g.modules.len())
        .map(|i| {
            if is_folder(i) {
                let f = &g.files[i];
                let dir = if f.file_stem().and_then(|s| s.to_str()) == Some("mod") {
                    f.parent().unwrap().to_path_buf()
                } else {
                    f.with_extension("")
                };
                format!("{}/", slash(&dir))
            } else {
                names[i].clone()
            }
        })
        .collect();
    for scc in circles(g.modules.len(), &sib) {
        if scc.iter().any(|&i| is_folder(i)) {
            found.push(circle(&folder_names, &scc, &sib));
        }
    }
    found
}

/// The crate roots under `<crate>/src`.
pub(super) fn crate_roots(src: &Path, abs_root: &Path) -> Vec<PathBuf> {
    let mut roots = Vec::new();
    for name in ["lib.rs", "main.rs"] {
        if abs_root.join(src).join(name).is_file() {
            roots.push(src.join(name));
        }
    }
    if let Ok(dir) = std::fs::read_dir(abs_root.join(src).join("bin")) {
        let mut bins: Vec<PathBuf> = dir
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == "rs"))
            .collect();
        bins.sort();
        roots.extend(
            bins.iter()
                .map(|b| src.join("bin").join(b.file_name().unwrap())),
        );
    }
    roots
}
