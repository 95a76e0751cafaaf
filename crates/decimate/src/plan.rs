//! Candidate cost and placement [GH97, section 4]: [`State::plan`] is the one entry point;
//! the queue's candidates are planned through it, a vertex's edges at a time.

use cubist_mesh::math::{Vec3, add, scale};

use crate::fan::neighbours_above;
use crate::quadric::Quadric;
use crate::queue::Candidate;
use crate::setup::State;

/// Where the merged vertex goes.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Placement {
    /// At endpoint `a` (the smaller index).
    A,
    /// At endpoint `b`.
    B,
    /// At the midpoint.
    Mid,
    /// At the quadric's minimiser (normalised frame).
    Optimal(Vec3),
}

/// A planned collapse of edge `(a, b)`, `a < b`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Plan {
    pub(crate) placement: Placement,
    pub(crate) position: Vec3,
    pub(crate) cost: f64,
    pub(crate) quadric: Quadric,
}

impl State<'_> {
    /// Placement and cost of collapsing `(a, b)`, `a < b` [GH97, section 4]: the quadric's
    /// minimiser when it is well conditioned, else the best of the endpoints and the midpoint;
    /// a pinned endpoint's position when one is pinned; `None` when both are.
    #[inline(always)]
    pub(crate) fn plan(&self, a: u32, b: u32) -> Option<Plan> {
        let (ai, bi) = (a as usize, b as usize);
        let q = self.verts[ai].q.sum(&self.verts[bi].q);
        let placement = match (self.verts[ai].pinned, self.verts[bi].pinned) {
            (true, true) => return None,
            (true, false) => Placement::A,
            (false, true) => Placement::B,
            (false, false) => match self.optimal_placement.then(|| q.minimizer()).flatten() {
                Some(p) => Placement::Optimal(p),
                None => {
                    let (pa, pb) = (self.verts[ai].pos, self.verts[bi].pos);
                    let mid = scale(add(pa, pb), 0.5);
                    let (ca, cb, cm) = (q.eval(pa), q.eval(pb), q.eval(mid));
                    // Ties go to the midpoint, then `a`: on a flat patch every choice costs 0
                    // and the midpoint keeps the triangles best shaped.
                    if cm <= ca && cm <= cb {
                        Placement::Mid
                    } else if ca <= cb {
                        Placement::A
                    } else {
                        Placement::B
                    }
                }
            },
        };
        let position = match placement {
            Placement::A => self.verts[ai].pos,
            Placement::B => self.verts[bi].pos,
            Placement::Mid => scale(add(self.verts[ai].pos, self.verts[bi].pos), 0.5),
            Placement::Optimal(p) => p,
        };
        Some(Plan { placement, position, cost: q.eval(position), quadric: q })
    }

    /// The queue entries of the edges from `v` to each of `us`, in order, to `push`; none for
    /// an edge that may never collapse (a locked endpoint, or both pinned).
    #[inline]
    pub(crate) fn candidates_to(&self, v: u32, us: &[u32], mut push: impl FnMut(Candidate)) {
        if self.verts[v as usize].locked {
            return;
        }
        for &u in us {
            let (a, b) = if v < u { (v, u) } else { (u, v) };
            if self.verts[a as usize].locked || self.verts[b as usize].locked {
                continue;
            }
            let Some(plan) = self.plan(a, b) else { continue };
            let stamp = self.adj.version(a as usize).wrapping_add(self.adj.version(b as usize));
            push(Candidate::new(plan.cost, a, b, stamp));
        }
    }

    /// The candidates of the edges from `v` to its neighbours above it, to `push` (none for a
    /// locked or removed `v`); `neighbours` is scratch.
    #[inline]
    pub(crate) fn edges_above(&self, v: u32, neighbours: &mut Vec<u32>, push: impl FnMut(Candidate)) {
        let record = &self.verts[v as usize];
        if record.locked || !self.vertex_alive[v as usize] {
            return;
        }
        let n = neighbours_above(&self.faces, self.adj.faces_of(v as usize), v, neighbours);
        self.candidates_to(v, &neighbours[..n], push);
    }

    /// `false` when a candidate is out of date for sure: [`State::is_current`] on the stamps'
    /// low bytes, which mostly hit in cache.
    #[inline]
    pub(crate) fn may_be_current(&self, c: &Candidate) -> bool {
        let low = self.adj.version_low(c.a() as usize).wrapping_add(self.adj.version_low(c.b() as usize));
        low == c.stamp() as u8
    }

    /// Whether a popped candidate still describes the current mesh.
    #[inline]
    pub(crate) fn is_current(&self, c: &Candidate) -> bool {
        // Stamps only grow and a removed vertex's is bumped at its removal, so the sum matches
        // only when neither endpoint changed or disappeared since the push.
        self.adj.version(c.a() as usize).wrapping_add(self.adj.version(c.b() as usize)) == c.stamp()
    }
}
