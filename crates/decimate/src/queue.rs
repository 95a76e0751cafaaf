//! The collapse queue: a monotone radix heap of candidate edges with lazy invalidation.
//!
//! A candidate remembers the version stamps its endpoints had when it was pushed (as their
//! sum: stamps only grow, so the sum is unchanged exactly when both are); any change to a
//! vertex (it moves, gains a quadric, or disappears) bumps its stamp, so outdated candidates
//! are recognised and skipped when popped instead of being searched for and removed
//! [GH97, section 3.3].
//!
//! # Why a radix heap and not `std::collections::BinaryHeap`
//! On the million-face benchmark the queue sees 5.4 million pushes and pops. With a binary
//! heap of 24-byte entries the pops were 65% of the run time (a 4-ary heap of 16-byte entries
//! still 44%), nearly all of it cache misses on the way down the tree. Greedy decimation pops
//! costs in increasing order and new candidates cost at least what was last popped (a summed
//! quadric's minimum is at least either part's), which is exactly the case a radix heap
//! [Ahuja et al. 1990] serves with appends and sequential scans only: bucket `i` holds the
//! keys whose highest bit differing from the last popped key is bit `i - 1`. It made the
//! whole decimation about twice as fast again.
//!
//! Keys are the bit patterns of the costs rounded to `f32` (a non-negative float orders like
//! its bits): 16-byte entries and at most 32 moves per entry, and the order is exact up to
//! costs that agree to 7 digits. A candidate cheaper than the last popped one (possible with the fallback
//! placement, by rounding) is queued at the last popped cost, i.e. next. Candidates of equal
//! cost pop in last-in first-out order. Every step is deterministic, so the sequence of
//! collapses depends only on the input.
//!
//! # Memory
//! The first refill moves the 1.6 million initial candidates down into lower buckets, and
//! later refills move large buckets again; growing the receiving buckets by doubling was a
//! fifth of the run's page faults (and the copies of `realloc`), while the emptied bucket kept
//! its storage unused. A large bucket now hands its storage to the lower bucket that receives
//! most of it when that one is empty (filtered in place, the same order): peak memory 395 ->
//! 341 MB on igea-loop-1m, re-queueing 0.29 -> 0.27 s. Filtering a refilled bucket without a
//! branch on the staleness test (write every candidate, advance past the current ones) was
//! slower: the pops took 0.32 s instead of 0.23 s.

/// One candidate collapse of edge `(a, b)`, `a < b`: 16 bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Candidate {
    /// The bit pattern of the cost rounded to `f32`.
    key: u32,
    a: u32,
    b: u32,
    stamp: u32,
}

impl Candidate {
    /// A candidate with cost `cost` (negative or NaN counts as 0) for edge `(a, b)`, `a < b`,
    /// with the endpoints' current version stamps summed.
    #[inline]
    pub fn new(cost: f64, a: u32, b: u32, stamp: u32) -> Self {
        let c = cost as f32;
        let key = if c > 0.0 { c.to_bits() } else { 0 };
        Self { key, a, b, stamp }
    }

    /// Smaller endpoint.
    #[inline]
    pub fn a(&self) -> u32 {
        self.a
    }

    /// Larger endpoint.
    #[inline]
    pub fn b(&self) -> u32 {
        self.b
    }

    /// The version stamps' sum at push time.
    #[inline]
    pub fn stamp(&self) -> u32 {
        self.stamp
    }

    /// The key: the bit pattern of the cost rounded to `f32`, which orders as the cost.
    #[inline]
    pub fn key(&self) -> u32 {
        self.key
    }

    /// The cost as queued.
    #[cfg(test)]
    pub fn cost(&self) -> f64 {
        f32::from_bits(self.key) as f64
    }
}

/// The queue of candidate collapses, cheapest first.
#[derive(Debug)]
pub struct Queue {
    /// `buckets[0]` holds keys equal to `last`; `buckets[i]`, `i >= 1`, keys whose highest bit
    /// differing from `last` is bit `i - 1`.
    buckets: Vec<Vec<Candidate>>,
    last: u32,
    /// Bit `i`, `i >= 1`, is set exactly when `buckets[i]` holds candidates (every push there
    /// goes through [`Queue::put`], and only a refill or a drain empties a bucket above 0); bit
    /// 0 may stay set after the pops empty bucket 0. Finding the lowest non-empty bucket and
    /// listing the upcoming candidates skip the empty ones without looking at them: on
    /// rocker-arm at 1 % the scans over all 33 buckets were 2 % of the run's instructions.
    occupied: u64,
}

/// Buckets at least this long hand their storage down in [`Queue::refill`]; below it the
/// counting pass costs more than the growth it spares.
const TAKE_OVER_MIN: usize = 4096;

/// One bucket per key bit, plus bucket 0.
const N_BUCKETS: usize = 33;

#[inline]
fn bucket(key: u32, last: u32) -> usize {
    (32 - (key ^ last).leading_zeros()) as usize
}

impl Queue {
    /// A queue holding the candidates of `blocks`, in order.
    ///
    /// Nearly all initial costs share their top key bits, so one bucket takes almost every
    /// candidate: each bucket is allocated once at its exact size and filled in one pass, which
    /// spares concatenating the blocks first (a copy as large as the input).
    pub fn from_blocks(blocks: &[Vec<Candidate>]) -> Self {
        let mut q = Self { buckets: vec![Vec::new(); N_BUCKETS], last: 0, occupied: 0 };
        let mut counts = [0usize; N_BUCKETS];
        for c in blocks.iter().flatten() {
            counts[bucket(c.key, 0)] += 1;
        }
        for (i, (b, n)) in q.buckets.iter_mut().zip(counts).enumerate() {
            b.reserve_exact(n);
            if n > 0 {
                q.occupied |= 1 << i;
            }
        }
        for &c in blocks.iter().flatten() {
            q.buckets[bucket(c.key, 0)].push(c);
        }
        q
    }

    /// A queue holding `candidates`.
    #[cfg(test)]
    pub fn from_vec(candidates: Vec<Candidate>) -> Self {
        Self::from_blocks(&[candidates])
    }

    /// Adds a candidate.
    #[inline]
    pub fn push(&mut self, mut c: Candidate) {
        if c.key < self.last {
            c.key = self.last;
        }
        self.put(bucket(c.key, self.last), c);
    }

    /// Appends `c` to bucket `i`, which then holds candidates.
    #[inline]
    fn put(&mut self, i: usize, c: Candidate) {
        self.buckets[i].push(c);
        self.occupied |= 1 << i;
    }

    /// Removes and returns the cheapest candidate that `is_current` accepts, dropping the
    /// outdated ones on the way. `may_be_current` is a cheaper, conservative form of the same
    /// test (it may accept an outdated candidate, never reject a current one): the refills
    /// filter with it alone and a popped candidate must pass both, so the candidates returned
    /// and their order are those of `is_current` alone, as long as no outdated candidate that
    /// the filter lets through is the cheapest of a refilled bucket (it then only sets the
    /// bucket boundaries, see [`Queue::refill`]).
    ///
    /// The decimator's filter compares the low bytes of the version stamps, one byte per
    /// vertex in an array that stays in cache, where the full test reads two 16-byte slots
    /// from an 8.6 MB array on igea-loop-1m: simulated misses of a 1 MB last-level cache
    /// (`valgrind --tool=cachegrind --LL=1048576,16,64`) went from 50.6 to 44.1 million reads,
    /// the refills' staleness tests from 9.9 to 1.6 million, with the output byte for byte the
    /// same.
    #[inline]
    pub fn pop(
        &mut self,
        may_be_current: impl Fn(&Candidate) -> bool,
        is_current: impl Fn(&Candidate) -> bool,
    ) -> Option<Candidate> {
        self.pop_up_to(u32::MAX, may_be_current, is_current)
    }

    /// [`Queue::pop`], but only a candidate whose key is at most `limit`; `None` leaves the
    /// cheaper ones queued as they were, and the queue's last popped key at most `limit` (so
    /// later pushes down to it keep their keys).
    #[inline]
    pub fn pop_up_to(
        &mut self,
        limit: u32,
        may_be_current: impl Fn(&Candidate) -> bool,
        is_current: impl Fn(&Candidate) -> bool,
    ) -> Option<Candidate> {
        loop {
            if self.buckets[0].is_empty() {
                self.refill(limit, &may_be_current)?;
            }
            let c = self.buckets[0].pop()?;
            if may_be_current(&c) && is_current(&c) {
                return Some(c);
            }
        }
    }

    /// Every queued candidate that `is_current` accepts, in no particular order, emptying the
    /// queue.
    pub fn drain_current(&mut self, is_current: impl Fn(&Candidate) -> bool) -> Vec<Candidate> {
        let mut out = Vec::with_capacity(self.buckets.iter().map(Vec::len).sum());
        for b in &mut self.buckets {
            out.extend(b.drain(..).filter(&is_current));
        }
        self.occupied = 0;
        out
    }

    /// Candidates likely to be popped soon, for prefetching their data: bucket 0 from its end
    /// (the next pops, last in first out), then the next buckets while they fit whole (the
    /// cheapest of each is among them); outdated ones included. Returns how many it wrote.
    pub fn upcoming(&self, out: &mut [Candidate]) -> usize {
        let mut n = 0;
        let mut bits = self.occupied | 1;
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let bucket = &self.buckets[i];
            if i > 0 && bucket.len() > out.len() - n {
                break;
            }
            for &c in bucket.iter().rev().take(out.len() - n) {
                out[n] = c;
                n += 1;
            }
            if n == out.len() {
                break;
            }
        }
        n
    }

    /// Moves the lowest non-empty bucket down, so that its cheapest candidate that
    /// `may_be_current` accepts lands in bucket 0; the candidates it rejects are dropped.
    /// When that cheapest key is above `limit`, the bucket stays where it is and `None` is
    /// returned.
    ///
    /// Nine in ten candidates go out of date before they are popped (on the million-face mesh,
    /// 4.8 of 5.4 million). Testing them here, in a loop of independent loads whose cache
    /// misses overlap, instead of one at a time between collapses, and dropping them before
    /// they are moved again, took the staleness test from 15% of the run time to 5% and the
    /// refills from 10% to 4%.
    #[cold]
    fn refill(&mut self, limit: u32, may_be_current: &impl Fn(&Candidate) -> bool) -> Option<()> {
        loop {
            let above = self.occupied & !1;
            if above == 0 {
                return None;
            }
            let i = above.trailing_zeros() as usize;
            let mut moving = std::mem::take(&mut self.buckets[i]);
            let mut cheapest = u32::MAX;
            moving.retain(|c| {
                let current = may_be_current(c);
                if current {
                    cheapest = cheapest.min(c.key);
                }
                current
            });
            if !moving.is_empty() && cheapest > limit {
                self.buckets[i] = moving;
                return None;
            }
            if !moving.is_empty() {
                self.last = cheapest;
            }
            // Every key of bucket `i` agrees with the new `last` above bit `i - 1`, so it lands
            // in a lower bucket. A large bucket mostly lands in one lower bucket: when that one
            // is empty, it takes over this bucket's storage (filtered in place, in the same
            // order) instead of growing a second allocation as large by doubling. The growth
            // was a fifth of the run's page faults on the million-face mesh.
            let target = if moving.len() >= TAKE_OVER_MIN { self.main_target(&moving) } else { None };
            if let Some(t) = target {
                let last = self.last;
                moving.retain(|&c| {
                    let j = bucket(c.key, last);
                    if j != t {
                        self.put(j, c);
                    }
                    j == t
                });
                self.occupied |= 1 << t;
                // `buckets[t]` is empty: swap its (unused) storage in for bucket `i`.
                std::mem::swap(&mut self.buckets[t], &mut moving);
            } else {
                for &c in &moving {
                    self.put(bucket(c.key, self.last), c);
                }
                // Keep the allocation for the next time this bucket fills.
                moving.clear();
            }
            self.buckets[i] = moving;
            self.occupied &= !(1 << i);
            if !self.buckets[0].is_empty() {
                return Some(());
            }
        }
    }

    /// The bucket that most of `moving` lands in, if it is empty (so it can take `moving`'s
    /// storage over).
    fn main_target(&self, moving: &[Candidate]) -> Option<usize> {
        let mut counts = [0usize; N_BUCKETS];
        for c in moving {
            counts[bucket(c.key, self.last)] += 1;
        }
        let t = (0..N_BUCKETS).max_by_key(|&j| (counts[j], std::cmp::Reverse(j)))?;
        self.buckets[t].is_empty().then_some(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic pseudo-random sequence: the top 31 bits of the crate's test generator.
    fn lcg(seed: u64) -> impl FnMut() -> u32 {
        let mut next = crate::testing::lcg(seed);
        move || (next() >> 33) as u32
    }

    /// `n` candidates `(i, i + 1)` with costs `1 + k / levels`, `k` random below `levels`.
    fn random_candidates(n: u32, levels: u32, next: &mut impl FnMut() -> u32) -> Vec<Candidate> {
        (0..n).map(|i| Candidate::new(1.0 + (next() % levels) as f64 / levels as f64, i, i + 1, 0)).collect()
    }

    #[test]
    fn pops_cheapest_first() {
        let c = |cost, a, b| Candidate::new(cost, a, b, 0);
        let mut q = Queue::from_vec(vec![c(2.0, 0, 1), c(1.5, 5, 6), c(1.0, 2, 9), c(0.0, 7, 8)]);
        q.push(c(1.25, 2, 3));
        let order: Vec<(u32, u32)> =
            std::iter::from_fn(|| q.pop(|_| true, |_| true)).map(|c| (c.a(), c.b())).collect();
        assert_eq!(order, [(7, 8), (2, 9), (2, 3), (5, 6), (0, 1)]);
    }

    #[test]
    fn outdated_candidates_are_dropped_in_every_bucket() {
        // Odd `a` marks a candidate as outdated; they sit in bucket 0 and in higher buckets.
        let c = |cost, a| Candidate::new(cost, a, a + 1, 0);
        let mut q = Queue::from_vec(vec![c(0.0, 1), c(0.0, 2), c(1.0, 3), c(2.0, 4), c(3.0, 5), c(3.0, 7)]);
        let current = |c: &Candidate| c.a().is_multiple_of(2);
        let order: Vec<u32> = std::iter::from_fn(|| q.pop(current, current)).map(|c| c.a()).collect();
        assert_eq!(order, [2, 4]);
        assert_eq!(q.pop(|_| true, |_| true), None);
    }

    #[test]
    fn upcoming_lists_the_next_pops_first() {
        let c = |cost, a| Candidate::new(cost, a, a + 1, 0);
        let mut q = Queue::from_vec(vec![c(1.0, 0), c(1.0, 2), c(1.5, 4), c(3.0, 6), c(100.0, 8)]);
        assert_eq!(q.pop(|_| true, |_| true).map(|c| c.a()), Some(2));
        let mut out = [c(0.0, 99); 3];
        // Bucket 0 holds the other candidate at cost 1, the next bucket the one at 1.5; the
        // two at 3 and 100 share a bucket that does not fit in the third place.
        let n = q.upcoming(&mut out);
        assert_eq!(out[..n].iter().map(|u| u.a()).collect::<Vec<_>>(), [0, 4]);
        let pops: Vec<u32> = std::iter::from_fn(|| q.pop(|_| true, |_| true)).map(|p| p.a()).collect();
        assert_eq!(pops, [0, 4, 6, 8]);
        assert_eq!(q.upcoming(&mut out), 0);
    }

    #[test]
    fn a_conservative_filter_changes_nothing() {
        // Outdated: `a` odd. The filter lets the outdated ones with `a % 4 == 1` through; the
        // pops must be those of the exact test alone, in the same order.
        let mut next = lcg(7);
        let initial = random_candidates(400, 50, &mut next);
        let current = |c: &Candidate| c.a().is_multiple_of(2);
        let filter = |c: &Candidate| c.a() % 4 != 3;
        let (mut exact, mut filtered) = (Queue::from_vec(initial.clone()), Queue::from_vec(initial));
        let mut popped = 0;
        loop {
            let (e, f) = (exact.pop(current, current), filtered.pop(filter, current));
            assert_eq!(e, f);
            let Some(c) = e else { break };
            assert!(current(&c));
            popped += 1;
            // Pushes at or above the last popped cost, current and outdated ones.
            for k in 0..2 {
                let pushed = Candidate::new(
                    f32::from_bits(c.key) as f64 + 0.01 * k as f64,
                    1000 + popped * 2 + k,
                    0,
                    0,
                );
                exact.push(pushed);
                filtered.push(pushed);
            }
            if popped > 600 {
                break;
            }
        }
        assert!(popped > 300, "{popped}");
    }

    #[test]
    fn matches_a_sorted_oracle_on_monotone_use() {
        // Pseudo-random pushes at or above the last popped cost, against a sorted oracle.
        let mut next = lcg(12345);
        let initial = random_candidates(500, 1000, &mut next);
        let mut oracle: Vec<f64> = initial.iter().map(|c| c.cost()).collect();
        let mut q = Queue::from_vec(initial);
        let mut last = 0.0;
        for step in 0..3000u32 {
            if next().is_multiple_of(3) {
                let c = Candidate::new(last + (next() % 1000) as f64 * 1e-3, step, step + 1, 0);
                q.push(c);
                oracle.push(c.cost());
            } else {
                oracle.sort_by(|x, y| y.total_cmp(x));
                let got = q.pop(|_| true, |_| true).map(|c| c.cost());
                assert_eq!(got, oracle.pop());
                last = got.unwrap_or(last);
            }
        }
        // A cheaper late push is served next, at the last popped cost.
        q.push(Candidate::new(0.0, 1, 2, 0));
        assert_eq!(q.pop(|_| true, |_| true).map(|c| (c.a(), c.cost())), Some((1, last)));
    }
}
