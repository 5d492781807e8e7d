//! A parameter sweep, planned on the graph: `--sweep id.param=v1,v2,…` (CLI) or a list of values
//! (Python) becomes, for each value, the overrides of one run, in which every file sink
//! downstream of the swept node writes `<stem>_<value><ext>` and the other sinks write their
//! one file once (the relightable EXR of Step A under an illuminant sweep, say).
//!
//! A value is any RON value: the values are split only at commas outside brackets, parentheses,
//! braces and strings, so `trace.bands=[4,6],[8,10]` sweeps two lists and
//! `spectra.names=["a,b"]` one string. (Splitting on every `,` made a list unsweepable.)
//!
//! "Downstream" is reachability in the graph's data flow, by petgraph's depth-first search,
//! not a hand-rolled walk.

use std::path::{Path, PathBuf};

use petgraph::graph::{DiGraph, NodeIndex};
use petgraph::visit::Dfs;
use specgraph_core::graph::{Graph, Override};

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SweepError {
    #[error("`--sweep {0}`: expected id.param=v1,v2,…")]
    Syntax(String),
    #[error("`--sweep {0}`: no values")]
    NoValues(String),
    #[error("`--sweep {spec}`: {problem}")]
    Values { spec: String, problem: String },
    #[error("`--sweep {spec}`: no node `{node}` in the graph")]
    UnknownNode { spec: String, node: String },
    #[error("`--sweep {spec}`: the values {a} and {b} would write the same files (`…_{label}…`)")]
    SameFiles {
        spec: String,
        a: String,
        b: String,
        label: String,
    },
}

/// What to sweep: `node.path…` and its values, each a RON value as written.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSpec {
    /// The whole spec as written, for messages.
    pub raw: String,
    /// `id.param[.field…]`, as written.
    pub target: String,
    pub node: String,
    pub values: Vec<String>,
}

impl SweepSpec {
    /// Parse `id.param[.field…]=v1,v2,…`.
    pub fn parse(spec: &str) -> Result<SweepSpec, SweepError> {
        let (target, values) = spec
            .split_once('=')
            .ok_or_else(|| SweepError::Syntax(spec.to_string()))?;
        let target = target.trim();
        // The same grammar as `--set`, checked once here with a placeholder value.
        let o = Override::parse(&format!("{target}=()"))
            .map_err(|_| SweepError::Syntax(spec.to_string()))?;
        let values = split_values(values).map_err(|problem| SweepError::Values {
            spec: spec.to_string(),
            problem,
        })?;
        if values.is_empty() {
            return Err(SweepError::NoValues(spec.to_string()));
        }
        Ok(SweepSpec {
            raw: spec.to_string(),
            target: target.to_string(),
            node: o.node,
            values,
        })
    }

    /// The override that sets the swept parameter to `value`.
    pub fn set(&self, value: &str) -> Override {
        let mut o = Override::parse(&format!("{}=()", self.target))
            .expect("the target was parsed by SweepSpec::parse");
        o.value = value.to_string();
        o
    }
}

/// The values of a sweep, split at top-level commas; empty items are dropped.
pub fn split_values(s: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut depth: Vec<char> = Vec::new();
    let mut in_string = false;
    let mut escaped = false;
    let mut start = 0;
    for (i, c) in s.char_indices() {
        if in_string {
            match (escaped, c) {
                (true, _) => escaped = false,
                (false, '\\') => escaped = true,
                (false, '"') => in_string = false,
                _ => {}
            }
            continue;
        }
        match c {
            '"' => in_string = true,
            '[' => depth.push(']'),
            '(' => depth.push(')'),
            '{' => depth.push('}'),
            ']' | ')' | '}' if depth.pop() != Some(c) => {
                return Err(format!("unbalanced `{c}` at byte {i} of the values"));
            }
            ',' if depth.is_empty() => {
                out.push(s[start..i].trim().to_string());
                start = i + 1;
            }
            _ => {}
        }
    }
    if in_string {
        return Err("a string in the values is not closed".into());
    }
    if let Some(close) = depth.last() {
        return Err(format!(
            "a bracket in the values is not closed (expected `{close}`)"
        ));
    }
    out.push(s[start..].trim().to_string());
    out.retain(|v| !v.is_empty());
    Ok(out)
}

/// A value made safe for a file name: `daylight:6504` → `daylight-6504`, `"A"` → `A`,
/// `["srgb", "rec2020"]` → `srgb-rec2020`. Each run of other characters becomes one `-`, and
/// none is left at either end (a `-` the value itself has, as in `-0.5`, stays).
pub fn label(value: &str) -> String {
    let mut out = String::new();
    let mut gap = false;
    for c in value.trim().chars() {
        if c.is_ascii_alphanumeric() || matches!(c, '-' | '.' | '_') {
            if gap && !out.is_empty() {
                out.push('-');
            }
            gap = false;
            out.push(c);
        } else {
            gap = true;
        }
    }
    out
}

/// `p` with `_suffix` before its extension.
pub fn with_suffix(p: &Path, suffix: &str) -> PathBuf {
    let stem = p
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match p.extension() {
        Some(e) => format!("{stem}_{suffix}.{}", e.to_string_lossy()),
        None => format!("{stem}_{suffix}"),
    };
    p.with_file_name(name)
}

/// `path` of a node's canonical params, if it has one.
pub fn path_param(canonical: &str) -> Option<PathBuf> {
    let v: ron::Value = ron::from_str(canonical).ok()?;
    let ron::Value::Map(m) = v else { return None };
    m.into_iter().find_map(|(k, v)| match (k, v) {
        (ron::Value::String(k), ron::Value::String(p)) if k == "path" => Some(PathBuf::from(p)),
        _ => None,
    })
}

/// For `n` nodes and the data-flow `edges` (from, to): `true` for `start` and every node that
/// (transitively) reads one of its outputs.
pub fn reachable_from(
    n: usize,
    edges: impl IntoIterator<Item = (usize, usize)>,
    start: usize,
) -> Vec<bool> {
    let mut g = DiGraph::<(), ()>::with_capacity(n, 0);
    for _ in 0..n {
        g.add_node(());
    }
    for (a, b) in edges {
        g.add_edge(NodeIndex::new(a), NodeIndex::new(b), ());
    }
    let mut down = vec![false; n];
    let mut dfs = Dfs::new(&g, NodeIndex::new(start));
    while let Some(i) = dfs.next(&g) {
        down[i.index()] = true;
    }
    down
}

/// The nodes of `g` downstream of node `start`, `start` included.
pub fn downstream_of(g: &Graph, start: usize) -> Vec<bool> {
    let edges = g
        .nodes
        .iter()
        .enumerate()
        .flat_map(|(to, n)| n.inputs.iter().map(move |e| (e.from, to)));
    reachable_from(g.nodes.len(), edges, start)
}

/// A sweep on a loaded graph: which sinks get one file per value.
#[derive(Clone, Debug)]
pub struct SweepPlan {
    pub spec: SweepSpec,
    /// Each file sink downstream of the swept node: its id and its `path` as written.
    pub sinks: Vec<(String, PathBuf)>,
    /// Each value's file-name label ([`label`]; its place in the sweep if that is empty),
    /// distinct.
    pub labels: Vec<String>,
}

impl SweepPlan {
    /// `plain` is the graph as the run's `--set`s make it, before any sweep value.
    pub fn new(spec: SweepSpec, plain: &Graph) -> Result<SweepPlan, SweepError> {
        let Some(start) = plain.nodes.iter().position(|n| n.id == spec.node) else {
            return Err(SweepError::UnknownNode {
                spec: spec.raw.clone(),
                node: spec.node.clone(),
            });
        };
        let down = downstream_of(plain, start);
        let sinks = plain
            .nodes
            .iter()
            .enumerate()
            .filter(|(i, _)| down[*i])
            .map(|(_, n)| n)
            .filter(|n| n.node_type.descriptor().sink)
            .filter_map(|n| path_param(&n.instance.canonical_params()).map(|p| (n.id.clone(), p)))
            .collect();
        let labels: Vec<String> = spec
            .values
            .iter()
            .enumerate()
            .map(|(i, v)| {
                Some(label(v))
                    .filter(|l| !l.is_empty())
                    .unwrap_or(i.to_string())
            })
            .collect();
        for (j, l) in labels.iter().enumerate() {
            if let Some(i) = labels[..j].iter().position(|k| k == l) {
                return Err(SweepError::SameFiles {
                    spec: spec.raw.clone(),
                    a: spec.values[i].clone(),
                    b: spec.values[j].clone(),
                    label: l.clone(),
                });
            }
        }
        Ok(SweepPlan {
            spec,
            sinks,
            labels,
        })
    }

    /// Each run of the sweep: its value and its file-name label.
    pub fn runs(&self) -> impl Iterator<Item = (&str, &str)> {
        self.spec
            .values
            .iter()
            .map(String::as_str)
            .zip(self.labels.iter().map(String::as_str))
    }

    /// The overrides of the run for `value` labelled `tag`, after the run's own `base` ones.
    pub fn overrides(&self, base: &[Override], value: &str, tag: &str) -> Vec<Override> {
        let mut ov = base.to_vec();
        ov.push(self.spec.set(value));
        for (id, p) in &self.sinks {
            ov.push(Override {
                node: id.clone(),
                path: vec!["path".into()],
                value: format!("{:?}", with_suffix(p, tag).to_string_lossy()),
            });
        }
        ov
    }

    /// The PNG sinks, whose images of all values make a contact sheet.
    pub fn png_sinks(&self) -> impl Iterator<Item = &(String, PathBuf)> {
        self.sinks
            .iter()
            .filter(|(_, p)| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_and_suffixes() {
        assert_eq!(label("daylight:6504"), "daylight-6504");
        assert_eq!(label("\"A\""), "A");
        assert_eq!(label(r#"["srgb", "rec2020"]"#), "srgb-rec2020");
        assert_eq!(label("-0.5"), "-0.5");
        assert_eq!(label("(a: 1)"), "a-1");
        assert_eq!(
            with_suffix(Path::new("../out/paper.png"), "A"),
            PathBuf::from("../out/paper_A.png")
        );
        assert_eq!(
            path_param("(path:\"../out/x.png\",bits:8)"),
            Some(PathBuf::from("../out/x.png"))
        );
    }

    #[test]
    fn values_split_only_at_top_level_commas() {
        let s = |v: &str| split_values(v).unwrap();
        assert_eq!(s("D65, A ,F11"), ["D65", "A", "F11"]);
        assert_eq!(s("[4,6],[8,10]"), ["[4,6]", "[8,10]"]);
        assert_eq!(
            s(r#""a,b",(x:1,y:[2,3]),{"k":1}"#),
            [r#""a,b""#, "(x:1,y:[2,3])", r#"{"k":1}"#]
        );
        assert_eq!(
            s(r#""say \"hi, there\"",2"#),
            [r#""say \"hi, there\"""#, "2"]
        );
        assert_eq!(s(",,1,"), ["1"]);
        assert!(split_values("[1,2").unwrap_err().contains("not closed"));
        assert!(split_values("(1,2]").unwrap_err().contains("unbalanced"));
        assert!(split_values("\"a").unwrap_err().contains("string"));
    }

    #[test]
    fn a_spec_names_its_node_and_keeps_each_value_as_written() {
        let s = SweepSpec::parse("trace.bands=[4,6], [8,10]").unwrap();
        assert_eq!(s.node, "trace");
        assert_eq!(s.values, ["[4,6]", "[8,10]"]);
        let o = s.set("[4,6]");
        assert_eq!(
            (o.node.as_str(), o.path.clone(), o.value.as_str()),
            ("trace", vec!["bands".to_string()], "[4,6]")
        );
        assert_eq!(
            SweepSpec::parse("trace.spp"),
            Err(SweepError::Syntax("trace.spp".into()))
        );
        assert_eq!(
            SweepSpec::parse("trace=1"),
            Err(SweepError::Syntax("trace=1".into()))
        );
        assert_eq!(
            SweepSpec::parse("a.b= , "),
            Err(SweepError::NoValues("a.b= , ".into()))
        );
    }

    /// The reference: the fixed-point walk the CLI used before (every node reading a marked
    /// node is marked, until nothing changes), on pseudo-random DAGs.
    #[test]
    fn reachability_matches_a_brute_force_fixed_point() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        for _ in 0..200 {
            let n = 1 + (next() % 12) as usize;
            let edges: Vec<(usize, usize)> = (0..n * 2)
                .filter_map(|_| {
                    let (a, b) = ((next() % n as u64) as usize, (next() % n as u64) as usize);
                    (a < b).then_some((a, b))
                })
                .collect();
            let start = (next() % n as u64) as usize;
            let mut want = vec![false; n];
            want[start] = true;
            let mut changed = true;
            while changed {
                changed = false;
                for &(a, b) in &edges {
                    if want[a] && !want[b] {
                        want[b] = true;
                        changed = true;
                    }
                }
            }
            assert_eq!(reachable_from(n, edges.iter().copied(), start), want);
        }
    }
}
