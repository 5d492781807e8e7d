//! Step 3: params, each node type configuring itself from its params' source slice, or after
//! `--set` from the edited tree printed back to RON.

use std::collections::HashMap;
use std::sync::Arc;

use super::loader::{Entry, Loader};
use super::text::{locate, offset_in_slice};
use crate::graph::ron_span::{self, RonNode, RonValue};
use crate::graph::{Diagnostic, Override};
use crate::node::{NodeInstance, NodeType, ParamError};
use crate::suggest::nearest;

/// How many bare-identifier `--set` values the string leniency tries every combination of;
/// beyond this only "all of them as strings" is tried, to bound the work.
const MAX_LENIENT_COMBINATIONS: usize = 6;

/// One `--set` value as RON, or why it is not RON.
pub(super) struct ParsedOverride<'o> {
    ov: &'o Override,
    value: Result<RonNode, ron_span::SyntaxError>,
}

impl ParsedOverride<'_> {
    /// A bare identifier such as `A` is most likely a string whose quotes the shell removed.
    fn is_bare_identifier(&self) -> bool {
        matches!(
            &self.value,
            Ok(RonNode {
                value: RonValue::Ident(_),
                ..
            })
        )
    }

    /// The value to insert: as parsed, or as a RON string of the raw text.
    fn node(&self, as_string: bool) -> RonNode {
        match (&self.value, as_string) {
            (Ok(node), false) => node.clone(),
            _ => RonNode::new(RonValue::Str(self.ov.value.trim().to_string()), 0..0),
        }
    }
}

fn describe_override(ov: &Override) -> String {
    format!("--set {}.{}={}", ov.node, ov.path.join("."), ov.value)
}

impl Loader<'_, '_> {
    /// `--set` values by the index of the node they name; unknown nodes are reported.
    pub(super) fn overrides_by_node<'o>(
        &mut self,
        overrides: &'o [Override],
        ids: &HashMap<String, usize>,
        entries: &[Entry<'_>],
    ) -> HashMap<usize, Vec<ParsedOverride<'o>>> {
        let mut by_node: HashMap<usize, Vec<ParsedOverride<'o>>> = HashMap::new();
        for ov in overrides {
            match ids.get(&ov.node) {
                Some(&i) => by_node.entry(i).or_default().push(ParsedOverride {
                    ov,
                    value: ron_span::parse(&ov.value),
                }),
                None => {
                    let help = nearest(&ov.node, entries.iter().filter_map(|e| e.id.as_deref()))
                        .map(|n| format!("did you mean `{n}`?"));
                    self.diagnostics.push(Diagnostic {
                        code: "bad-override",
                        message: format!(
                            "`{}` names node `{}`, which is not in the graph",
                            describe_override(ov),
                            ov.node
                        ),
                        node: None,
                        span: None,
                        line: 0,
                        col: 0,
                        help,
                    });
                }
            }
        }
        by_node
    }

    /// Configure one node from its params (and its overrides). `None` when the node cannot be
    /// configured; the reason is reported unless it was already (unknown type).
    pub(super) fn configure(
        &mut self,
        entry: &Entry<'_>,
        overrides: &[ParsedOverride<'_>],
    ) -> Option<Arc<dyn NodeInstance>> {
        let node_type = entry.node_type.clone()?;
        let id = entry.id.as_deref();
        let type_name = node_type.descriptor().type_name.clone();
        if overrides.is_empty() {
            let slice = match entry.params {
                Some(p) => Some(self.text.get(p.span.clone()).unwrap_or("")),
                None => None,
            };
            return match node_type.configure(slice) {
                Ok(instance) => Some(instance),
                Err(e) => {
                    let span = match (entry.params, slice) {
                        (Some(p), Some(slice)) if e.line > 0 => {
                            let at = p.span.start + offset_in_slice(slice, e.line, e.col);
                            locate(p, at).unwrap_or_else(|| p.span.clone())
                        }
                        (Some(p), _) => p.span.clone(),
                        (None, _) => entry.span.clone(),
                    };
                    self.report(
                        "bad-param",
                        id,
                        span,
                        format!(
                            "bad params for `{}` ({type_name}): {}",
                            id.unwrap_or("?"),
                            tidy(&e)
                        ),
                        e.help.clone(),
                    );
                    None
                }
            };
        }
        self.configure_overridden(entry, &node_type, overrides)
    }

    /// Params edited by `--set`: applied on the span tree, printed back to RON, configured.
    /// Bare-identifier values are retried as strings (the shell ate the quotes of
    /// `--set illuminant.spec="A"`), and values that are not RON at all are taken as strings.
    pub(super) fn configure_overridden(
        &mut self,
        entry: &Entry<'_>,
        node_type: &Arc<dyn NodeType>,
        overrides: &[ParsedOverride<'_>],
    ) -> Option<Arc<dyn NodeInstance>> {
        let id = entry.id.as_deref();
        let type_name = node_type.descriptor().type_name.clone();
        let place = entry.params.map_or(entry.span.clone(), |p| p.span.clone());
        let base = entry.params.cloned().unwrap_or_else(|| {
            RonNode::new(
                RonValue::Struct {
                    name: None,
                    fields: Vec::new(),
                },
                place.clone(),
            )
        });
        let build = |as_string: &dyn Fn(usize) -> bool| -> Result<String, (usize, String)> {
            let mut params = base.clone();
            for (i, po) in overrides.iter().enumerate() {
                params
                    .set_path(&po.ov.path, po.node(as_string(i)))
                    .map_err(|e| (i, e))?;
            }
            Ok(ron_span::print(&params))
        };
        let lenient: Vec<usize> = overrides
            .iter()
            .enumerate()
            .filter(|(_, po)| po.is_bare_identifier())
            .map(|(i, _)| i)
            .collect();
        let invalid: Vec<usize> = overrides
            .iter()
            .enumerate()
            .filter(|(_, po)| po.value.is_err())
            .map(|(i, _)| i)
            .collect();

        // Attempt 0 changes nothing that parsed; later attempts turn ever more bare
        // identifiers into strings. Values that are not RON are strings in every attempt.
        let attempts: Vec<u64> = if lenient.len() <= MAX_LENIENT_COMBINATIONS {
            let mut masks: Vec<u64> = (0..(1u64 << lenient.len())).collect();
            masks.sort_by_key(|m| m.count_ones());
            masks
        } else {
            vec![0, u64::MAX]
        };
        let mut first_error: Option<ParamError> = None;
        let mut last_error: Option<ParamError> = None;
        for mask in attempts {
            let as_string = |i: usize| {
                invalid.contains(&i)
                    || lenient
                        .iter()
                        .position(|l| *l == i)
                        .is_some_and(|bit| bit >= 64 || mask & (1u64 << bit) != 0)
            };
            let text = match build(&as_string) {
                Ok(text) => text,
                Err((i, message)) => {
                    let ov = overrides.get(i).map(|po| describe_override(po.ov));
                    self.report(
                        "bad-override",
                        id,
                        place,
                        format!("`{}`: {message}", ov.unwrap_or_default()),
                        None,
                    );
                    return None;
                }
            };
            match node_type.configure(Some(&text)) {
                Ok(instance) => return Some(instance),
                Err(e) => {
                    if first_error.is_none() {
                        first_error = Some(e);
                    } else {
                        last_error = Some(e);
                    }
                }
            }
        }
        // The original error: a value that is not RON, else the first attempt's error.
        if let Some(po) = invalid.first().and_then(|i| overrides.get(*i)) {
            if let Err(e) = &po.value {
                self.report(
                    "bad-override",
                    id,
                    place,
                    format!(
                        "`{}`: the value is not valid RON: {}",
                        describe_override(po.ov),
                        e.message
                    ),
                    Some("a string value needs quotes that reach specgraph, e.g. --set 'id.p=\"a b\"'".into()),
                );
                return None;
            }
        }
        let all: Vec<String> = overrides
            .iter()
            .map(|po| describe_override(po.ov))
            .collect();
        let first_help = first_error.as_ref().and_then(|e| e.help.clone());
        let message = first_error.map_or_else(String::new, |e| tidy(&e));
        let help = last_error
            .map(|e| tidy(&e))
            .filter(|m| *m != message)
            .map(|m| format!("read as a string, the value is refused too: {m}"))
            .or(first_help);
        self.report(
            "bad-param",
            id,
            place,
            format!(
                "bad params for `{}` ({type_name}): {message} (after {})",
                id.unwrap_or("?"),
                all.join(", ")
            ),
            help,
        );
        None
    }
}

/// `ron` 0.8 glues a word to a name in some messages ("named `x`in `P`"); fix the spacing.
fn tidy(e: &ParamError) -> String {
    e.message.replace("`in `", "` in `")
}
