//! Counters of what the bus dropped, and the report-once rule for bad input.

use std::collections::{BTreeMap, HashSet};
use std::sync::Mutex;

/// Why a received payload was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DropReason {
    /// Bytes that do not decode as the topic's message.
    Undecodable,
    /// Encoded by a peer built from another bus schema.
    SchemaMismatch,
    /// Arrived on a key that names no topic of the schema.
    UnknownTopic,
    /// Delivered to a topic's subscriber on another key than the topic's own (a put on a
    /// wildcard key such as `sailbench/<rig>/motor/*` reaches every subscriber it matches).
    KeyMismatch,
    /// Decoded, but fails its message's plausibility check (`sailbench_bus_schema::Plausible`).
    Implausible,
    /// Stamped earlier than a message already taken from the same source.
    OutOfOrder,
}

impl DropReason {
    /// Short name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Undecodable => "undecodable",
            Self::SchemaMismatch => "schema-mismatch",
            Self::UnknownTopic => "unknown-topic",
            Self::KeyMismatch => "key-mismatch",
            Self::Implausible => "implausible",
            Self::OutOfOrder => "out-of-order",
        }
    }
}

#[derive(Debug, Default)]
struct Inner {
    counts: BTreeMap<(DropReason, String), u64>,
    reported: HashSet<(DropReason, String, String)>,
}

/// Shared by every port of one bus handle. Only touched on bad input, so a mutex is fine.
#[derive(Debug, Default)]
pub struct BusStats {
    inner: Mutex<Inner>,
}

impl BusStats {
    /// Counts a dropped payload; logs a warning the first time a (reason, topic, source)
    /// combination is seen, so a flood of garbage does not flood the log.
    pub fn record(&self, reason: DropReason, topic: &str, source: &str, detail: &str) {
        let mut inner = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        *inner.counts.entry((reason, topic.to_string())).or_insert(0) += 1;
        if inner
            .reported
            .insert((reason, topic.to_string(), source.to_string()))
        {
            tracing::warn!(
                reason = reason.name(),
                topic,
                source,
                "dropped a payload: {detail} (further drops of this kind from this source are only counted)"
            );
        }
    }

    /// Drops of `reason` on `topic` so far.
    pub fn count(&self, reason: DropReason, topic: &str) -> u64 {
        let inner = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        inner
            .counts
            .get(&(reason, topic.to_string()))
            .copied()
            .unwrap_or(0)
    }

    /// Drops of `reason` on any topic.
    pub fn total(&self, reason: DropReason) -> u64 {
        let inner = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        inner
            .counts
            .iter()
            .filter(|((r, _), _)| *r == reason)
            .map(|(_, n)| n)
            .sum()
    }

    /// Every counter, for reports: (reason, topic, count).
    pub fn snapshot(&self) -> Vec<(DropReason, String, u64)> {
        let inner = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        inner
            .counts
            .iter()
            .map(|((r, t), n)| (*r, t.clone(), *n))
            .collect()
    }
}
