//! [`Shard`]: the I-th of N parts of a batch, balanced by face count, the same on every
//! machine.
//!
//! Scans are dealt largest first, each into the part with the fewest faces so far (the first
//! such part on a tie), and scans of equal size in the order of their names: the greedy
//! longest-processing-time rule, whose heaviest part is within 4/3 of the best possible. The
//! split depends only on the scans' names and face counts, so every array task of a Slurm job,
//! on whatever node, computes the same parts without talking to the others.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// One part of a batch: `index` of `count`, numbered from 1 (`--shard 3/4`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which part, `1..=count`.
    pub index: usize,
    /// How many parts.
    pub count: usize,
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// A shard, checked.
    ///
    /// # Errors
    /// A message for a count of 0 or an index outside `1..=count`.
    pub fn new(index: usize, count: usize) -> Result<Self, String> {
        if count == 0 {
            return Err(format!("{index}/{count}: the number of shards must be at least 1"));
        }
        if index == 0 || index > count {
            return Err(format!(
                "{index}/{count}: shard {index} does not exist (shards are numbered 1 to {count})"
            ));
        }
        Ok(Self { index, count })
    }

    /// The shard of a Slurm array task, from `SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_COUNT`
    /// and `SLURM_ARRAY_TASK_MIN` (task ids `MIN..MIN+COUNT` are shards `1..=COUNT`); `None`
    /// outside an array task. `var` reads the environment (a parameter for tests).
    ///
    /// A task resubmitted alone (`sbatch --array=3`) sees a count of 1; the emitted script
    /// therefore passes `--shard` itself and this is only the fallback for hand-written ones.
    ///
    /// # Errors
    /// A message naming the variable that is not a number or out of range.
    pub fn from_slurm(var: impl Fn(&str) -> Option<String>) -> Result<Option<Self>, String> {
        let Some(id) = var("SLURM_ARRAY_TASK_ID") else { return Ok(None) };
        let number = |name: &str, text: Option<String>| -> Result<usize, String> {
            let text = text.ok_or_else(|| format!("SLURM_ARRAY_TASK_ID is set but {name} is not"))?;
            text.trim().parse().map_err(|_| format!("{name}={text:?} is not a whole number"))
        };
        let id = number("SLURM_ARRAY_TASK_ID", Some(id))?;
        let count = number("SLURM_ARRAY_TASK_COUNT", var("SLURM_ARRAY_TASK_COUNT"))?;
        let min = number("SLURM_ARRAY_TASK_MIN", var("SLURM_ARRAY_TASK_MIN"))?;
        let index = id
            .checked_sub(min)
            .ok_or_else(|| format!("SLURM_ARRAY_TASK_ID {id} is below SLURM_ARRAY_TASK_MIN {min}"))?;
        Self::new(index + 1, count).map(Some).map_err(|e| format!("the Slurm array task's shard {e}"))
    }
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let parsed =
            s.split_once('/').and_then(|(i, n)| Some((i.trim().parse().ok()?, n.trim().parse().ok()?)));
        let Some((index, count)) = parsed else {
            return Err(format!("{s:?}: expected I/N, e.g. 3/4 for the third of four shards"));
        };
        Self::new(index, count)
    }
}

/// The part (0-based) of each item, for items given as `(faces, name)`: see the module doc.
pub fn assign(items: &[(u64, &str)], count: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..items.len()).collect();
    order.sort_by(|&a, &b| items[b].0.cmp(&items[a].0).then_with(|| items[a].1.cmp(items[b].1)));
    let mut load = vec![0u64; count.max(1)];
    let mut part = vec![0; items.len()];
    for i in order {
        // The lightest part, the first on a tie; `load` is never empty.
        let lightest = (0..load.len()).min_by_key(|&p| (load[p], p)).unwrap_or(0);
        // Counting each scan at least one face keeps empty files (estimated 0) spread out.
        load[lightest] += items[i].0.max(1);
        part[i] = lightest;
    }
    part
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn parse_and_refuse() {
        assert_eq!("3/4".parse::<Shard>().unwrap(), Shard { index: 3, count: 4 });
        assert!("0/0".parse::<Shard>().unwrap_err().contains("at least 1"));
        assert!("5/4".parse::<Shard>().unwrap_err().contains("shard 5 does not exist"));
        assert!("0/4".parse::<Shard>().unwrap_err().contains("numbered 1 to 4"));
        assert!("a/4".parse::<Shard>().unwrap_err().contains("expected I/N"));
    }

    #[test]
    fn slurm_environment() {
        let env = |id: &'static str, count: &'static str, min: &'static str| {
            move |k: &str| match k {
                "SLURM_ARRAY_TASK_ID" => Some(id.to_owned()),
                "SLURM_ARRAY_TASK_COUNT" => Some(count.to_owned()),
                "SLURM_ARRAY_TASK_MIN" => Some(min.to_owned()),
                _ => None,
            }
        };
        assert_eq!(Shard::from_slurm(|_| None).unwrap(), None);
        assert_eq!(Shard::from_slurm(env("0", "4", "0")).unwrap(), Some(Shard { index: 1, count: 4 }));
        assert_eq!(Shard::from_slurm(env("4", "4", "1")).unwrap(), Some(Shard { index: 4, count: 4 }));
        assert!(Shard::from_slurm(env("x", "4", "1")).unwrap_err().contains("SLURM_ARRAY_TASK_ID"));
        assert!(Shard::from_slurm(env("9", "4", "1")).unwrap_err().contains("does not exist"));
    }

    #[test]
    fn greedy_balance_largest_first() {
        let items = [(10, "a"), (7, "b"), (6, "c"), (5, "d"), (4, "e"), (4, "f")];
        let part = assign(&items, 2);
        // a -> 0 (10), b -> 1 (7), c -> 1 (13), d -> 0 (15), e -> 1 (17), f -> 0 (19).
        assert_eq!(part, [0, 1, 1, 0, 1, 0]);
        let loads: Vec<u64> = (0..2)
            .map(|p| items.iter().zip(&part).filter(|(_, q)| **q == p).map(|(i, _)| i.0).sum())
            .collect();
        assert_eq!(loads, [19, 17]);
        // Order of the input does not matter, only names and sizes.
        let mut rev = items;
        rev.reverse();
        let part_rev = assign(&rev, 2);
        for (i, item) in items.iter().enumerate() {
            let j = rev.iter().position(|r| r == item).unwrap();
            assert_eq!(part[i], part_rev[j]);
        }
        // More shards than scans: every scan its own shard, the rest empty.
        assert_eq!(assign(&[(1, "x"), (1, "y")], 4), [0, 1]);
    }
}
