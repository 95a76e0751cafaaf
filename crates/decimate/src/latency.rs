//! The memory-latency machinery: prefetch hints and the warm-up of a collapse's
//! surroundings. Nothing here changes what is computed, only when its data arrive.
//!
//! The loop's interface is two calls: [`State::prefetch_upcoming`] after each pop, for the
//! candidates the queue hands out next, and [`State::touch_surroundings`] before the guards of
//! a collapse. On x86 a hint is `prefetcht0` through `safe_arch`; elsewhere a no-op.

use crate::fan::around;
use crate::queue::{Candidate, Queue};
use crate::rounds::Local;
use crate::setup::State;

/// Starts loading the cache line holding `r` into every cache level.
#[inline(always)]
pub(crate) fn prefetch<T>(r: &T) {
    #[cfg(all(any(target_arch = "x86", target_arch = "x86_64"), target_feature = "sse"))]
    safe_arch::prefetch_t0(r);
    #[cfg(not(all(any(target_arch = "x86", target_arch = "x86_64"), target_feature = "sse")))]
    let _ = r;
}

/// The pops prefetch ahead on meshes with at least this many vertices, those whose data
/// outgrow the last-level cache (the size from which the local rounds run too); on a smaller
/// mesh the data come from the L2 or L3 cache soon enough and the hints cost more than they
/// spare.
pub(crate) const PREFETCH_FROM: usize = Local::DEFAULT.min_vertices;

/// Candidates prefetched ahead of their pop (see [`State::prefetch_upcoming`]).
const AHEAD: usize = 4;

/// The candidates seen among the queue's upcoming ones at the last collapse, with the level
/// of their loads prefetched so far. A candidate seen again gets the next level: each level
/// reads what the previous one prefetched a whole collapse earlier, so it no longer waits.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Lookahead {
    ahead: [(Candidate, u8); AHEAD],
    n: usize,
}

impl Default for Lookahead {
    fn default() -> Self {
        Self { ahead: [(Candidate::new(0.0, 0, 0, 0), 0); AHEAD], n: 0 }
    }
}

impl Lookahead {
    fn level_of(&self, c: &Candidate) -> Option<u8> {
        self.ahead[..self.n].iter().find(|(d, _)| d == c).map(|&(_, l)| l)
    }
}

impl State<'_> {
    /// Prefetches the surroundings of the candidates that the queue will probably hand out
    /// next, one level of their chain of dependent loads per collapse (see [`Lookahead`]),
    /// so that it arrives while this collapse is made. Nothing on a mesh below
    /// [`PREFETCH_FROM`].
    #[inline]
    pub(crate) fn prefetch_upcoming(&self, queue: &Queue, lookahead: &mut Lookahead) {
        if !self.prefetch_ahead {
            return;
        }
        let mut next = [Candidate::new(0.0, 0, 0, 0); AHEAD];
        let n = queue.upcoming(&mut next);
        let before = *lookahead;
        lookahead.n = n;
        for (k, c) in next[..n].iter().enumerate() {
            let level = before.level_of(c).map_or(0, |l| (l + 1).min(3));
            lookahead.ahead[k] = (*c, level);
            self.prefetch_level(c.a(), c.b(), level);
        }
    }

    /// Prefetches both cache lines of `v`'s record and its slot.
    #[inline]
    pub(crate) fn prefetch_vertex(&self, v: usize) {
        prefetch(&self.verts[v].q);
        prefetch(&self.verts[v].pos);
        self.adj.prefetch_slot(v);
    }

    /// Level `level` of the loads of a collapse of `(a, b)`: 0 the endpoints' slots and
    /// records, 1 their face lists (reading the slots), 2 their faces (reading the lists), 3
    /// the records and slots of the corners after each endpoint (reading the faces).
    #[inline]
    pub(crate) fn prefetch_level(&self, a: u32, b: u32, level: u8) {
        const MAX: usize = 16;
        for v in [a, b] {
            let vi = v as usize;
            match level {
                0 => self.prefetch_vertex(vi),
                1 => self.adj.prefetch_faces(vi),
                2 => {
                    for &fi in self.adj.faces_of(vi).iter().take(MAX) {
                        prefetch(&self.faces[fi as usize]);
                    }
                }
                _ => {
                    for &fi in self.adj.faces_of(vi).iter().take(MAX) {
                        self.prefetch_vertex(around(self.faces[fi as usize], v).0 as usize);
                    }
                }
            }
        }
    }

    /// Loads everything a collapse of `(a, b)` reads, in loops of independent loads, so that
    /// their cache misses overlap instead of being paid one at a time by the guards, the
    /// collapse and the re-queueing: both cache lines of every vertex record around the edge
    /// (marks and positions in one, most of the quadric in the other), their version stamps
    /// (for the new candidates) and the face lists of the corners of the faces on the edge.
    ///
    /// The loads go level by level (the faces of both fans, then per face one corner and one
    /// list), with no branch on loaded data: a loop over all three corners of each face with a
    /// test for the faces on the edge was too long for the core's reorder window to keep the
    /// later faces' misses in flight, and each mispredicted test on a missing face serialised
    /// the faces after it. The corner after `v` in each of `v`'s faces is each neighbour once
    /// (all but one on a boundary).
    #[inline]
    pub(crate) fn touch_surroundings(&self, a: u32, b: u32) {
        /// Longer fans are touched in part (this is only a warm-up).
        const MAX: usize = 16;
        let (ai, bi) = (a as usize, b as usize);
        let mut touch = 0.0;
        let mut stamps = 0u32;
        let (fa, fb) = (self.adj.faces_of(ai), self.adj.faces_of(bi));
        let (fa, fb) = (&fa[..fa.len().min(MAX)], &fb[..fb.len().min(MAX)]);
        let mut corners = [[0u32; 3]; 2 * MAX];
        let (ca, cb) = corners.split_at_mut(fa.len());
        for (slot, &fi) in ca.iter_mut().zip(fa) {
            *slot = self.faces[fi as usize];
        }
        for (slot, &fi) in cb.iter_mut().zip(fb) {
            *slot = self.faces[fi as usize];
        }
        for (fan, v, other) in [(&ca[..], a, b), (&cb[..fb.len()], b, a)] {
            for f in fan {
                let (next, third) = around(*f, v);
                let w = &self.verts[next as usize];
                touch += w.q.m[0] + w.pos[0];
                stamps = stamps.wrapping_add(self.adj.version(next as usize));
                // The faces on the edge are deleted from their third corner's list; any other
                // face reads `v`'s own list again.
                let t = if third == other { next } else { v };
                let t = if next == other { third } else { t };
                stamps = stamps.wrapping_add(self.adj.faces_of(t as usize).first().copied().unwrap_or(0));
            }
        }
        std::hint::black_box((touch, stamps));
    }
}
