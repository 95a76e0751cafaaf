//! Local rounds: on a mesh whose data outgrow the last-level cache, greedy order (random in
//! space) makes nearly every vertex a collapse reads a cache miss, so the loop starts cell by
//! cell.
//!
//! ```text
//! cells   the vertices in runs of a Morton-ordered grid, >= 4096 per cell (`cells.rs`)
//! round   threshold t = the median cost of the candidates around a sample of the vertices;
//!         for each cell in order: build its queue from its stash, collapse greedily while
//!         the cheapest candidate costs <= t, drain the queue's current candidates back
//! until   the mesh has at most 8x the target's faces (or a round removed under a tenth)
//! then    the global queue, from the candidates in the stashes, to the target
//! ```
//!
//! Every candidate goes to the stash (or, during its turn, the queue) of its smaller
//! endpoint's cell, whichever cell's collapse made it, so no edge is lost between rounds.
//! Within a cell the order is the exact greedy one; across cells a round's collapses cost at
//! most its threshold. One queue at a time, built for a cell's turn and drained after it,
//! keeps the queue's storage in cache. The cells, thresholds and order depend only on the
//! positions and the numbering, so the result is deterministic.

use crate::Rejections;
use crate::cells::Cells;
use crate::decimate::PROGRESS_EVERY;
use crate::queue::{Candidate, Queue};
use crate::record::Recorder;
use crate::setup::State;

/// The local rounds run while the mesh has more than this many times the target's faces;
/// the global queue makes the rest, in exact greedy order: the last collapses shape the
/// result, and with 4 the coarse-to-full Hausdorff maximum came out above exact greedy's at
/// most targets on the million-face scan.
pub(crate) const LOCAL_UNTIL: usize = 8;

/// Each local round collapses up to this quantile of the current candidates' costs.
const ROUND_QUANTILE: f64 = 0.5;

/// Vertices sampled for a local round's threshold.
const SAMPLE_VERTICES: usize = 4096;

/// When the local rounds run, and on which cells (see `State::local_rounds`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Local {
    /// The rounds run on meshes with at least this many vertices.
    pub(crate) min_vertices: usize,
    /// Vertices per cell (at least).
    pub(crate) cell_vertices: usize,
}

impl Local {
    /// On meshes whose working data outgrow the last-level cache: below `2^17` vertices
    /// (~30 MB of records, lists and faces, the L3 of this machine's core complex is 32 MB)
    /// the global queue's misses hit in L3, and the local rounds' approximation of the
    /// greedy order would buy nothing. Cells of 4096 vertices: a cell's data then take
    /// about a megabyte, the size of a core's L2.
    pub(crate) const DEFAULT: Self = Self { min_vertices: 1 << 17, cell_vertices: 4096 };
    /// `Params::exact_greedy`.
    pub(crate) const NEVER: Self = Self { min_vertices: usize::MAX, cell_vertices: 4096 };
}

impl State<'_> {
    /// The local rounds (see the module doc): while the mesh has more than [`LOCAL_UNTIL`]
    /// times the target's faces, each round takes a cost threshold (a quantile of a sample of
    /// the current candidates' costs) and decimates the cells one after the other, each
    /// greedily from its own queue up to the threshold. Every candidate goes to its smaller
    /// endpoint's cell, so none is lost between rounds. Returns the number of rounds and the
    /// candidates left, for the global queue (`None` when no round ran).
    pub(crate) fn local_rounds(
        &mut self,
        local: Local,
        target: usize,
        faces_alive: &mut usize,
        history: &mut Recorder,
        rejected: &mut Rejections,
        progress: &mut dyn FnMut(usize),
    ) -> (usize, Option<Queue>) {
        let n = self.verts.len();
        if n < local.min_vertices || *faces_alive <= target.saturating_mul(LOCAL_UNTIL) {
            return (0, None);
        }
        let cells = Cells::new(self.verts.iter().map(|v| v.pos), local.cell_vertices);
        // Between its turns a cell's candidates wait in a plain list, its stash: the queue is
        // built from it for the cell's turn and drained back into it afterwards (without the
        // outdated candidates), so that one queue's storage at a time serves every cell and
        // stays in cache, instead of a queue per cell growing its buckets in fresh memory. A
        // cell's first queue is planned when the first round reaches it (candidates pushed
        // there before are planned again then), which brings the cell's data into cache.
        let mut stashes: Vec<Vec<Candidate>> = vec![Vec::new(); cells.len()];
        let mut rounds = 0;
        'rounds: while *faces_alive > target.saturating_mul(LOCAL_UNTIL) {
            let Some(limit) = self.round_threshold() else { break };
            rounds += 1;
            let before = *faces_alive;
            for c in 0..cells.len() {
                let mut queue = if rounds == 1 {
                    stashes[c].clear();
                    self.cell_queue(cells.members(c))
                } else {
                    Queue::from_blocks(&[std::mem::take(&mut stashes[c])])
                };
                while *faces_alive > target {
                    let popped = queue.pop_up_to(limit, |d| self.may_be_current(d), |d| self.is_current(d));
                    let Some(d) = popped else { break };
                    let deleted = self.try_collapse(d, history, rejected, |e| {
                        let t = cells.of(e.a()) as usize;
                        if t == c { queue.push(e) } else { stashes[t].push(e) }
                    });
                    *faces_alive -= deleted;
                    if deleted > 0 && history.len().is_multiple_of(PROGRESS_EVERY) {
                        progress(history.len());
                    }
                }
                stashes[c] = queue.drain_current(|d| self.is_current(d));
                if *faces_alive <= target {
                    break 'rounds;
                }
            }
            if (before - *faces_alive) * 10 < before {
                break;
            }
        }
        // Every cell was planned once a round has run to its end (a round cut short reached the
        // target); with no round, the global queue plans every edge itself.
        (rounds, (rounds > 0).then(|| Queue::from_blocks(&stashes)))
    }

    /// A queue of the candidates of the edges whose smaller endpoint is one of `members`.
    pub(crate) fn cell_queue(&self, members: &[u32]) -> Queue {
        let mut candidates = Vec::with_capacity(3 * members.len());
        let mut neighbours = Vec::new();
        for &v in members {
            self.edges_above(v, &mut neighbours, |c| candidates.push(c));
        }
        Queue::from_blocks(&[candidates])
    }

    /// The next local round's threshold: the [`ROUND_QUANTILE`] quantile of the keys of the
    /// candidates around a regular sample of the vertices (about [`SAMPLE_VERTICES`] of the
    /// full mesh's, fewer as the mesh shrinks); `None` when the sample has none.
    pub(crate) fn round_threshold(&self) -> Option<u32> {
        let n = self.verts.len();
        let mut keys = Vec::new();
        let mut neighbours = Vec::new();
        for v in (0..n).step_by((n / SAMPLE_VERTICES).max(1)) {
            self.edges_above(v as u32, &mut neighbours, |c| keys.push(c.key()));
        }
        let k = ((keys.len().checked_sub(1)?) as f64 * ROUND_QUANTILE) as usize;
        Some(*keys.select_nth_unstable(k).1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Params;
    use crate::StopReason;
    use crate::decimate::decimate_with;
    use cubist_mesh::math::{Vec3, scale};
    use cubist_mesh::{History, TriMesh, shapes};

    /// Mean distance from `full`'s vertices to the nearest face of `coarse` (brute force).
    fn mean_distance(full: &TriMesh, coarse: &TriMesh) -> f64 {
        let tris: Vec<[Vec3; 3]> = (0..coarse.n_faces()).map(|f| coarse.face_positions(f)).collect();
        let nearest = |p: Vec3| {
            tris.iter().map(|&t| crate::closest::closest_on_triangle(p, t).0).fold(f64::INFINITY, f64::min)
        };
        full.positions().iter().map(|&p| nearest(p).sqrt()).sum::<f64>() / full.n_vertices() as f64
    }

    #[test]
    fn local_rounds_replay_exactly_repeat_at_any_thread_count_and_scale_and_stay_close() {
        // Small cells, so that the 10,242-vertex pebble is cut into 40 of them.
        let local = Local { min_vertices: 0, cell_vertices: 256 };
        let mesh = shapes::pebble(5);
        let params = Params::to_faces(400);
        let run = |mesh: &TriMesh, local| decimate_with(mesh, &params, local, &mut |_, _| {}).unwrap();
        let out = run(&mesh, local);
        let r = &out.report;
        assert!(r.local_rounds >= 2, "{r:?}");
        assert_eq!(r.stop, StopReason::TargetReached);
        assert!(r.faces <= 400 && r.faces >= 398, "{r:?}");
        let topology = cubist_mesh::Topology::new(&out.coarse);
        assert_eq!(topology.non_manifold_edges, 0);
        assert_eq!(topology.boundary_edges, 0);
        assert_eq!(topology.components.len(), 1);
        assert_eq!(topology.components[0].euler_characteristic, 2);
        assert_eq!(out.history.coarse_mesh(&mesh).unwrap(), out.coarse);
        assert_eq!(out.history.full_mesh(&out.coarse).unwrap(), mesh);

        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let again = pool.install(|| run(&mesh, local));
            assert_eq!(again.history, out.history, "{threads} threads");
            assert_eq!(again.coarse, out.coarse, "{threads} threads");
        }
        let small = mesh.with_positions(mesh.positions().iter().map(|&p| scale(p, 1e-3)).collect()).unwrap();
        let pairs = |h: &History| h.collapses().iter().map(|c| (c.kept, c.removed)).collect::<Vec<_>>();
        assert_eq!(pairs(&run(&small, local).history), pairs(&out.history));

        // As close to the input as the exact greedy order, within a few percent.
        let exact = run(&mesh, Local::NEVER);
        assert_eq!(exact.report.local_rounds, 0);
        let (d_local, d_exact) = (mean_distance(&mesh, &out.coarse), mean_distance(&mesh, &exact.coarse));
        eprintln!("local rounds {d_local:.3e}, exact greedy {d_exact:.3e}, {} rounds", r.local_rounds);
        assert!(d_local < 1.05 * d_exact, "local rounds {d_local:.3e}, exact greedy {d_exact:.3e}");
    }
}
