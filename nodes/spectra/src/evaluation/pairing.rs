//! Which sample of one set is compared with which of another (`delta_e`, the ΔE tables): by
//! name, each name once in each set in any order, or row by row whatever the names.

use serde::{Deserialize, Serialize};
use specgraph_types::SampleSet;

/// Two sets that cannot be paired: the message says which names differ and what to do.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct PairingError(pub String);

/// How two sample sets are matched sample by sample.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Pairing {
    /// By name: both sets hold the same names, each once, in any order.
    #[default]
    Name,
    /// Row i of `a` with row i of `b`: for sets named differently (a measurement and its
    /// estimate from two tools, say).
    Position,
}

/// For each row of `a`, the row of `b` it is compared with; errors say which names differ.
pub fn pair_rows(
    a: &SampleSet,
    b: &SampleSet,
    pairing: Pairing,
) -> Result<Vec<usize>, PairingError> {
    if pairing == Pairing::Position {
        if a.len() != b.len() {
            return Err(PairingError(format!(
                "`a` has {} samples and `b` {}: pairing by position needs equal counts",
                a.len(),
                b.len()
            )));
        }
        return Ok((0..a.len()).collect());
    }
    fn index<'s>(
        set: &'s SampleSet,
        port: &str,
    ) -> Result<std::collections::HashMap<&'s str, usize>, PairingError> {
        let mut m = std::collections::HashMap::new();
        for (i, n) in set.names.iter().enumerate() {
            if m.insert(n.as_str(), i).is_some() {
                return Err(PairingError(format!(
                    "sample `{n}` appears more than once in `{port}`, so pairing by name is \
                     ambiguous; set `pairing: Position`"
                )));
            }
        }
        Ok(m)
    }
    let (ia, ib) = (index(a, "a")?, index(b, "b")?);
    let only = |set: &SampleSet, other: &std::collections::HashMap<&str, usize>| {
        let v: Vec<&str> = set
            .names
            .iter()
            .map(String::as_str)
            .filter(|n| !other.contains_key(n))
            .collect();
        let shown: Vec<String> = v.iter().take(3).map(|n| format!("`{n}`")).collect();
        (v.len(), shown.join(", "))
    };
    let ((na, sa), (nb, sb)) = (only(a, &ib), only(b, &ia));
    if na + nb > 0 {
        return Err(PairingError(format!(
            "`a` and `b` name their samples differently: {na} only in `a` ({sa}{}), {nb} only \
             in `b` ({sb}{}); set `pairing: Position` to compare them row by row",
            if na > 3 { ", …" } else { "" },
            if nb > 3 { ", …" } else { "" },
        )));
    }
    Ok(a.names.iter().map(|n| ib[n.as_str()]).collect())
}
