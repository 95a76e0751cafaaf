//! [`Plan`]: which scans of a batch run in which shard, in what order, and when one may start.
//!
//! Each scan's face count and peak memory come from [`crate::estimate`]; the shards from
//! [`crate::shard::assign`]. Within a shard, scans start largest first (the longest ones
//! should not be left for the end, when the other workers are idle), and
//! [`Budget::next_to_start`] admits a scan only while the estimates of the running scans and
//! its own fit in the memory budget.

use crate::batch::Batch;
use crate::shard::{Shard, assign};

/// One scan's estimates and shard.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Planned {
    /// Index in [`Batch::scans`].
    pub scan: usize,
    /// Faces of the input (from its header; 0 when unreadable).
    pub faces: u64,
    /// Estimated peak resident memory of its run, bytes.
    pub peak_bytes: u64,
    /// Its shard, numbered from 1.
    pub shard: usize,
}

/// Every scan's estimates and shard.
#[derive(Debug, Clone)]
pub struct Plan {
    /// One per scan, in [`Batch::scans`]'s order.
    pub entries: Vec<Planned>,
    /// How many shards.
    pub shards: usize,
}

impl Plan {
    /// Estimates every scan and splits the batch into `shards` parts (1: no split).
    pub fn new(batch: &Batch, shards: usize) -> Self {
        let faces: Vec<u64> = batch.scans.iter().map(|s| crate::estimate::face_count(&s.input)).collect();
        let items: Vec<(u64, &str)> =
            faces.iter().zip(&batch.scans).map(|(&f, s)| (f, s.id.as_str())).collect();
        let part = assign(&items, shards.max(1));
        let entries = faces
            .iter()
            .enumerate()
            .map(|(scan, &f)| Planned {
                scan,
                faces: f,
                peak_bytes: crate::estimate::peak_bytes(f),
                shard: part[scan] + 1,
            })
            .collect();
        Self { entries, shards: shards.max(1) }
    }

    /// The scans of `shard` (all of them for `None`), in the order they start: largest
    /// estimate first, then by name (the batch's order).
    pub fn run_order(&self, shard: Option<Shard>) -> Vec<Planned> {
        let mut v: Vec<Planned> =
            self.entries.iter().filter(|e| shard.is_none_or(|s| e.shard == s.index)).copied().collect();
        v.sort_by(|a, b| b.peak_bytes.cmp(&a.peak_bytes).then(a.scan.cmp(&b.scan)));
        v
    }

    /// The largest estimate among `shard`'s scans (all for `None`), bytes; 0 for none.
    pub fn largest_peak(&self, shard: Option<Shard>) -> u64 {
        self.run_order(shard).first().map_or(0, |e| e.peak_bytes)
    }
}

/// How many scans may run at once and in how much memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budget {
    /// Scans running at once, at most.
    pub jobs: usize,
    /// The sum of the running scans' estimated peaks, at most, bytes.
    pub bytes: u64,
}

impl Budget {
    /// Whether a scan of this estimate can ever start (alone).
    pub fn admits(&self, peak_bytes: u64) -> bool {
        peak_bytes <= self.bytes
    }

    /// The first of `pending` (estimates, in run order) that may start now, beside `running`
    /// (the estimates of the scans running): never one that would take the sum over the
    /// budget, nor more than `jobs` at once. A later, smaller scan may start while a larger one
    /// waits for memory.
    pub fn next_to_start(&self, pending: &[u64], running: &[u64]) -> Option<usize> {
        if running.len() >= self.jobs {
            return None;
        }
        let used: u64 = running.iter().sum();
        pending.iter().position(|&p| used.saturating_add(p) <= self.bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn admission_never_exceeds_the_budget() {
        let b = Budget { jobs: 3, bytes: 100 };
        assert_eq!(b.next_to_start(&[60, 50, 30], &[]), Some(0));
        assert_eq!(b.next_to_start(&[50, 30], &[60]), Some(1));
        assert_eq!(b.next_to_start(&[50], &[60, 30]), None);
        assert_eq!(b.next_to_start(&[5], &[60, 30, 1]), None, "jobs cap");
        assert!(!b.admits(101));
        // Simulated run: whatever finishes when, the running sum stays within the budget.
        let mut pending = vec![90, 70, 40, 40, 30, 10, 10];
        let mut running: Vec<u64> = Vec::new();
        let mut finished = 0;
        while !pending.is_empty() || !running.is_empty() {
            while let Some(i) = b.next_to_start(&pending, &running) {
                running.push(pending.remove(i));
                assert!(running.iter().sum::<u64>() <= b.bytes && running.len() <= b.jobs);
            }
            running.remove(finished % running.len());
            finished += 1;
        }
        assert_eq!(finished, 7);
    }
}
