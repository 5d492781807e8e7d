//! Shard plans: the shard counts that `--shard I/N` runs recorded for a node, and which of
//! them an assembly uses.
//!
//! Stores are put-if-absent, so one record cannot be updated: each count gets its own slot,
//! the first at [`plan_key`] (as before, so an older cache's plan is still found) and the next
//! ones at `plan_key.derive("next", [s])`. A shard run walks the slots and writes its count into
//! the first free one unless a slot already holds it, then reads the slot back: of two runs
//! racing for one slot, the one whose write lost moves on to the next. An assembly reads every
//! slot and uses the first plan whose shards are all in the cache (issue 23: it took the count
//! of whichever plan ran first and ignored a complete set of another count).

use std::sync::Arc;

use crate::cache::{Key, NodeResult, Output};
use crate::node::Shard;
use crate::value::{Cell, Table, Value};

use super::engine::Engine;
use super::node_key::{plan_key, shard_key};
use super::report::NodeReport;

/// Most shard counts recorded for one node (each new count of a re-planned render is one).
pub(super) const MAX_PLANS: usize = 16;

/// The key of plan slot `slot` of the node with key `key`.
pub(super) fn plan_slot(key: &Key, slot: usize) -> Key {
    match slot {
        0 => plan_key(key),
        s => plan_key(key).derive("next", &[s as u64]),
    }
}

/// One recorded plan and what the cache holds of it.
pub(super) struct PlanParts {
    pub(super) count: usize,
    /// Shard `i` of `count`, if cached.
    pub(super) parts: Vec<Option<Arc<NodeResult>>>,
}

impl PlanParts {
    pub(super) fn complete(&self) -> bool {
        self.parts.iter().all(Option::is_some)
    }

    pub(super) fn found(&self) -> usize {
        self.parts.iter().filter(|p| p.is_some()).count()
    }

    /// The shards of this plan not in the cache, each with its key.
    pub(super) fn missing(&self, key: &Key) -> Vec<String> {
        let count = self.count;
        (0..count)
            .filter(|&index| self.parts.get(index).is_some_and(Option::is_none))
            .map(|index| {
                let shard = Shard { index, count };
                format!("{shard} (key {})", shard_key(key, shard).hex())
            })
            .collect()
    }
}

/// The recorded plans as found: the first complete one, those before it that are not, and
/// every count recorded (whose shards an assembly removes, with the plans, once the whole
/// result is stored).
pub(super) struct Chosen {
    pub(super) complete: Option<PlanParts>,
    pub(super) incomplete: Vec<PlanParts>,
    pub(super) counts: Vec<usize>,
    /// The plan slots taken.
    pub(super) slots: usize,
}

impl Chosen {
    /// What an assembly of `key` supersedes once the whole result is stored: the shards of
    /// every recorded plan and the plan slots.
    pub(super) fn superseded(&self, key: &Key) -> Vec<Key> {
        let shards = self
            .counts
            .iter()
            .flat_map(|&count| (0..count).map(move |index| shard_key(key, Shard { index, count })));
        let slots = (0..self.slots).map(|s| plan_slot(key, s));
        shards.chain(slots).collect()
    }
}

impl Engine {
    /// The shard counts recorded for `key`, in slot order, each once, and how many slots
    /// are taken.
    pub(super) fn plans(&self, key: &Key, rep: &mut NodeReport) -> (Vec<usize>, usize) {
        let mut counts = Vec::new();
        for slot in 0..MAX_PLANS {
            match self.read_slot(&plan_slot(key, slot), rep) {
                Some(n) if !counts.contains(&n) => counts.push(n),
                Some(_) => {}
                None => return (counts, slot),
            }
        }
        (counts, MAX_PLANS)
    }

    /// Every recorded plan with what the cache holds of it, up to the first complete one.
    pub(super) fn choose_plan(&self, key: &Key, rep: &mut NodeReport) -> Chosen {
        let (counts, slots) = self.plans(key, rep);
        let mut incomplete: Vec<PlanParts> = Vec::new();
        for &count in &counts {
            let parts = (0..count)
                .map(|index| self.lookup_part(&shard_key(key, Shard { index, count }), rep))
                .collect();
            let plan = PlanParts { count, parts };
            if plan.complete() {
                return Chosen {
                    complete: Some(plan),
                    incomplete,
                    counts,
                    slots,
                };
            }
            incomplete.push(plan);
        }
        Chosen {
            complete: None,
            incomplete,
            counts,
            slots,
        }
    }

    /// Record that `key`'s node was split into `count` shards, unless a slot holds that count
    /// already; whether every persistent store holds the record.
    pub(super) fn write_plan(&self, key: &Key, count: usize, warnings: &mut Vec<String>) -> bool {
        let mut rep = NodeReport::blank("", "");
        for slot in 0..MAX_PLANS {
            let at = plan_slot(key, slot);
            match self.read_slot(&at, &mut rep) {
                Some(n) if n == count => return true,
                Some(_) => continue,
                None => {}
            }
            if !self.put_count(&at, count, warnings) {
                return false;
            }
            // Read back: a run racing for this slot with another count may have won it.
            self.memory.remove(&at);
            if self.read_slot(&at, &mut rep) == Some(count) {
                return true;
            }
        }
        warnings.push(format!(
            "{MAX_PLANS} shard counts are recorded for this node already; clear the cache to \
             plan it again"
        ));
        false
    }

    fn put_count(&self, at: &Key, count: usize, warnings: &mut Vec<String>) -> bool {
        let v = Value::Table(Table {
            columns: vec!["shards".into()],
            rows: vec![vec![Cell::Num(count as f64)]],
        });
        match Output::of(Arc::new(v)) {
            Ok(out) => {
                let mut r = NodeResult::default();
                r.outputs.insert("shards".into(), out);
                self.put(at, Arc::new(r), warnings)
            }
            Err(e) => {
                warnings.push(format!("could not encode the shard plan: {e}"));
                false
            }
        }
    }

    /// The count held by one plan slot.
    fn read_slot(&self, at: &Key, rep: &mut NodeReport) -> Option<usize> {
        let r = self.lookup(at, rep)?;
        let v = r.outputs.get("shards")?.value().ok()?;
        match v.as_ref() {
            Value::Table(t) => match t.rows.first()?.first()? {
                Cell::Num(n) if *n >= 1.0 && n.fract() == 0.0 => Some(*n as usize),
                _ => None,
            },
            _ => None,
        }
    }
}
