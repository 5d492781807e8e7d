//! The maths crates, and every way one of them reaches `specgraph-core` or `specgraph-nodes`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The maths crates of a `cargo metadata` (with its resolve graph), as package ids.
pub(super) fn maths_crates(meta: &serde_json::Value, root: &Path) -> Vec<(String, String)> {
    let members: BTreeSet<&str> = meta["workspace_members"]
        .as_array()
        .expect("workspace_members")
        .iter()
        .filter_map(|m| m.as_str())
        .collect();
    let nodes_dir = root.join("nodes");
    let types_dir = root.join("core").join("types");
    meta["packages"]
        .as_array()
        .expect("packages")
        .iter()
        .filter(|p| members.contains(p["id"].as_str().unwrap_or("")))
        .filter(|p| {
            let manifest = Path::new(p["manifest_path"].as_str().unwrap_or(""));
            let name = p["name"].as_str().unwrap_or("");
            (manifest.starts_with(&nodes_dir) && name != "specgraph-nodes")
                || (name == "specgraph-types" && manifest.starts_with(&types_dir))
        })
        .map(|p| {
            (
                p["id"].as_str().unwrap().to_string(),
                p["name"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

/// Every way a maths crate reaches `specgraph-core` or `specgraph-nodes`: as a dependency its
/// manifest lists (any kind), or through the resolve graph (transitively).
pub(super) fn maths_violations(meta: &serde_json::Value, root: &Path) -> Vec<String> {
    const FORBIDDEN: [&str; 2] = ["specgraph-core", "specgraph-nodes"];
    let name_of: BTreeMap<&str, &str> = meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p["id"].as_str().unwrap(), p["name"].as_str().unwrap()))
        .collect();
    let deps_of: BTreeMap<&str, Vec<&str>> = meta["resolve"]["nodes"]
        .as_array()
        .map(|nodes| {
            nodes
                .iter()
                .map(|n| {
                    let deps = n["deps"]
                        .as_array()
                        .map(|d| d.iter().filter_map(|d| d["pkg"].as_str()).collect())
                        .unwrap_or_default();
                    (n["id"].as_str().unwrap(), deps)
                })
                .collect()
        })
        .unwrap_or_default();
    let mut out = Vec::new();
    for (id, name) in maths_crates(meta, root) {
        let pkg = meta["packages"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["id"].as_str() == Some(&id))
            .unwrap();
        for d in pkg["dependencies"].as_array().into_iter().flatten() {
            let dn = d["name"].as_str().unwrap_or("");
            if FORBIDDEN.contains(&dn) {
                out.push(format!("maths crate {name} lists {dn} as a dependency"));
            }
        }
        // Transitively, with the chain that gets there.
        let mut prev: BTreeMap<&str, &str> = BTreeMap::new();
        let mut queue = std::collections::VecDeque::from([id.as_str()]);
        while let Some(v) = queue.pop_front() {
            for &w in deps_of.get(v).into_iter().flatten() {
                if w == id || prev.contains_key(w) {
                    continue;
                }
                prev.insert(w, v);
                if FORBIDDEN.contains(&name_of.get(w).copied().unwrap_or("")) {
                    let mut chain = vec![name_of[w]];
                    let mut x = v;
                    while x != id {
                        chain.push(name_of[x]);
                        x = prev[x];
                    }
                    chain.push(&name);
                    chain.reverse();
                    out.push(format!(
                        "maths crate {name} depends on {}: {}",
                        name_of[w],
                        chain.join(" -> ")
                    ));
                } else {
                    queue.push_back(w);
                }
            }
        }
    }
    out
}
