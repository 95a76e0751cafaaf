//! The driver: \[GH97\]'s algorithm box.
//!
//! ```text
//! set up: normalise, lock non-manifold vertices, vertex quadrics (faces + boundary penalties),
//!         one candidate per edge in a heap
//! loop    pop the cheapest candidate; skip it if outdated; refuse it if a guard fails;
//!         else collapse, record, and re-queue the edges around the kept vertex
//! until   the face target is reached or the heap is empty; refused edges get a new pass
//!         while the last pass made progress
//! ```
//!
//! The set-up (vertex records with their quadrics, the fan analysis, the first candidates) runs
//! on rayon's pool, per vertex or per block of vertices, and is joined in vertex order, so it
//! gives the same bits at any thread count; it was a sixth of the run on the million-face mesh.
//! With a pool of one thread it runs on the calling thread instead (`sweep.rs`). The loop
//! itself is sequential: every collapse changes what the next one sees.
//!
//! # Local rounds
//! Greedy order is random in space. On a mesh whose data outgrow the last-level cache (from
//! `2^17` vertices, see `Local::DEFAULT`) nearly every vertex a collapse reads is then a
//! cache miss, so the loop starts with local rounds (`State::local_rounds`) instead:
//!
//! ```text
//! cells   the vertices in runs of a Morton-ordered grid, >= 4096 per cell (`cells.rs`)
//! round   threshold t = the median cost of the candidates around a sample of the vertices;
//!         for each cell in order: warm its data up (a sweep of prefetches), build its queue
//!         from its stash, collapse greedily while the cheapest candidate costs <= t, and
//!         drain the queue's current candidates back into the stash
//! until   the mesh has at most 8x the target's faces (or a round removed under a tenth)
//! then    the global queue, from the candidates in the stashes, to the target
//! ```
//!
//! Every candidate goes to the stash (or, during its turn, the queue) of its smaller
//! endpoint's cell, whichever cell's collapse made it, so no edge is lost between rounds;
//! one whose cell already had its turn in this round waits for the next. Within a cell the
//! order is the exact greedy one, across cells the collapses of a round cost at most its
//! threshold, and each round's threshold is 4-6x the previous one's (the median of the costs
//! left, on igea-loop-1m), so the order is greedy up to that band. The last 8x of the
//! faces, where the collapses that shape the result are made, come from the global queue in
//! exact order (`LOCAL_UNTIL` says why 8 and not 4). A cell's first queue is planned when
//! the first round reaches it, so that planning its edges brings its data in; later turns
//! warm a cell up with prefetches of its members' records, lists and faces (independent
//! loads, which overlap) before its collapses read them. One queue at a time, built for the
//! turn and drained after it, keeps the queue's storage in cache too: with a queue per cell,
//! growing ~260 queues' buckets in fresh memory (reallocations, fresh allocator pages, first
//! touch) took about 7 % of the run, and the peak memory was 396 MB against 303 MB now.
//!
//! Quality, `scripts/sweep_decimation.py` on igea-loop-1m (geometric means of the ratios to
//! pymeshlab's Hausdorff distances, full to coarse and coarse to full, mean / max, each
//! distance measured in a fresh process; 2026-12-17 13:05-13:17), local rounds against exact
//! greedy: over 4000-6000 faces (5 targets) 0.790 / 0.786 and 0.796 / 0.770 against 0.783 /
//! 0.766 and 0.788 / 0.750; over 18000-22000 (3 targets) 0.744 / 0.769 and 0.755 / 0.871
//! against 0.742 / 0.769 and 0.752 / 0.862; every distance below pymeshlab's at all 16
//! (target, method) pairs, the worst single ratio 0.974 (exact greedy's 0.981), both the
//! coarse-to-full maximum. The means move by under 1 %, the maxima within the spread that
//! any change of order gives. On the pebble cut into 40 cells the mean distance from the
//! input to the coarse mesh is 2 % below exact greedy's (the test allows 5 % above).
//!
//! `Params::exact_greedy` turns the rounds off. Everything stays deterministic: the cells,
//! the thresholds and the order of the cells depend on the positions and the numbering only.
//!
//! Everything runs in a normalised frame: positions translated to the bounding box's centre,
//! divided by its diagonal and rounded to a grid of `2^-40` diagonals. The rounding makes the
//! frame exactly the same for a scaled copy of the mesh (scaling perturbs the last bits of the
//! normalised coordinates, the grid absorbs that), so costs, ties and therefore every decision
//! are identical at any scale. Positions written to the history and the coarse mesh are in
//! the input's units: an untouched vertex keeps its input coordinates bit for bit.
//!
//! # Performance
//! Where the time goes, what each optimisation bought and what was tried and dropped, with
//! the measurements and their commands, is in the crate's `PERFORMANCE.md` ("Where the time
//! goes", "Where it stands", "Mispredicted branches", ...): a dated log, kept out of this
//! doc so that it says what the driver does.

use cubist_mesh::geometry::Aabb;
use cubist_mesh::math::{Vec3, add, cross, dot, normalized, scale, sub};
use cubist_mesh::{Collapse, History, RemovedFace, TriMesh};
use rayon::prelude::*;
use wide::u32x8;

use crate::adjacency::Adjacency;
use crate::branch_free::{Compact, corner_of, holds, select};
use crate::cells::Cells;
use crate::guards::{self, FaceCheck, Guard, Marks};
use crate::prefetch::prefetch;
use crate::quadric::Quadric;
use crate::queue::{Candidate, Queue};
use crate::vertex::{MASKED_FAN_MAX, UNKNOWN_FAN, Vertex};
use crate::{Error, Params, Rejections, Report, StopReason};

/// Grid of the normalised frame, in bounding-box diagonals (see the module doc). `2^-40` is
/// about 1e-12: far below any feature a scan resolves, far above the ~1e-16 perturbation a
/// scaling leaves in normalised coordinates.
const FRAME_GRID: f64 = 1.0 / (1u64 << 40) as f64;

/// A pass re-queues every edge refused in the previous one; passes stop when one makes no
/// collapse, or after this many (each costs one sweep over the edges, and past a few passes
/// the few collapses gained are not worth another sweep).
const MAX_PASSES: usize = 6;

/// The local rounds run while the mesh has more than this many times the target's faces;
/// the global queue makes the rest, in exact greedy order. With 4 the coarse-to-full
/// Hausdorff maximum on igea-loop-1m came out above exact greedy's at most targets (geometric
/// mean of the ratios to pymeshlab's over 4000-6000 faces 0.819 against 0.719, over
/// 18000-22000 0.823 against 0.765, one target at 0.995); with 8 it was 0.766 and 0.777, the
/// means unchanged, for 0-7 % more time (measured before the stashes, which changed the
/// order of ties: 0.789 and 0.777 since).
const LOCAL_UNTIL: usize = 8;

/// Each local round collapses up to this quantile of the current candidates' costs.
const ROUND_QUANTILE: f64 = 0.5;

/// Vertices sampled for a local round's threshold.
const SAMPLE_VERTICES: usize = 4096;

/// Progress is reported every this many collapses.
const PROGRESS_EVERY: usize = 4096;

/// The result of [`decimate`].
#[derive(Debug, Clone)]
pub struct Decimated {
    /// The coarse mesh, numbered as [`History::coarse_vertices`] and
    /// [`History::coarse_faces`]: `history.coarse_mesh(input) == coarse`.
    pub coarse: TriMesh,
    /// Every collapse, in order, in the input's numbering.
    pub history: History,
    /// What was achieved.
    pub report: Report,
}

/// Where the merged vertex goes.
#[derive(Debug, Clone, Copy)]
enum Placement {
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
struct Plan {
    placement: Placement,
    position: Vec3,
    cost: f64,
    quadric: Quadric,
}

/// The mesh being decimated, in full numbering, and everything the loop needs.
struct State {
    /// Per-vertex working data, one cache-line pair per vertex.
    verts: Vec<Vertex>,
    /// Positions in the input's units.
    out: Vec<Vec3>,
    faces: Vec<[u32; 3]>,
    face_alive: Vec<bool>,
    vertex_alive: Vec<bool>,
    adj: Adjacency,
    marks: Marks,
    optimal_placement: bool,
    face_check: FaceCheck,
    max_error2: f64,
    frame: Frame,
    /// Whether the set-up's sweeps and the pops prefetch ahead (see [`PREFETCH_FROM`]).
    prefetch_ahead: bool,
    /// No collapse yet: every fan is the one the set-up analysed, so the masks of
    /// [`Vertex::first_above`] hold.
    fresh: bool,
    // Scratch, reused by every collapse.
    neighbours: Vec<u32>,
    /// The faces a collapse moves a corner of, and where that corner is in each.
    moved: Vec<(u32, usize)>,
    fan: Vec<u32>,
    removed_faces: Vec<RemovedFace>,
    gone: Vec<u32>,
    renamed: Vec<u32>,
}

/// The set-up's sweeps and the loop's pops prefetch ahead (`prefetch_sweep`,
/// `State::prefetch_upcoming`) on meshes with at least this many vertices, those whose data
/// outgrow the last-level cache: the size from which the local rounds run too. On a smaller mesh what they would
/// prefetch comes from the L2 or L3 cache soon enough, and issuing the hints costs more than
/// it spares. Rocker-arm at 1 %, rounds of A B B A processes of 20 calls (fastest / median
/// call): 0.97x / 0.98x the time without the sweeps' prefetches (8 rounds), and then 0.97x /
/// 0.95x without the pops' (6 rounds); the bunny at 1 % 0.96x / 0.96x without the pops'.
const PREFETCH_FROM: usize = Local::DEFAULT.min_vertices;

/// Decimates `mesh` by quadric edge collapses until `params`' target, recording every
/// collapse. `progress(done, planned)` is called every few thousand collapses with the
/// collapses made and the number the face target needs (an estimate: two faces per collapse).
///
/// Non-manifold vertices, vertices on non-manifold edges and the corners of faces with a
/// repeated vertex are locked (never collapsed), so any input is accepted; clean it first
/// ([`cubist_mesh::clean()`]) to let those regions simplify too.
///
/// # Errors
/// [`Error::NoTarget`] or [`Error::InvalidParameter`] for bad parameters,
/// [`Error::TooManyFaces`] past `u32::MAX / 3` faces.
pub fn decimate(
    mesh: &TriMesh,
    params: &Params,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Decimated, Error> {
    let local = if params.exact_greedy { Local::NEVER } else { Local::DEFAULT };
    decimate_with(mesh, params, local, progress)
}

/// When the local rounds run, and on which cells (see `State::local_rounds`).
#[derive(Debug, Clone, Copy)]
struct Local {
    /// The rounds run on meshes with at least this many vertices.
    min_vertices: usize,
    /// Vertices per cell (at least).
    cell_vertices: usize,
}

impl Local {
    /// On meshes whose working data outgrow the last-level cache: below `2^17` vertices
    /// (~30 MB of records, lists and faces, the L3 of this machine's core complex is 32 MB)
    /// the global queue's misses hit in L3, and the local rounds' approximation of the
    /// greedy order would buy nothing. Cells of 4096 vertices: a cell's data then take
    /// about a megabyte, the size of a core's L2.
    const DEFAULT: Self = Self { min_vertices: 1 << 17, cell_vertices: 4096 };
    /// `Params::exact_greedy`.
    const NEVER: Self = Self { min_vertices: usize::MAX, cell_vertices: 4096 };
}

/// [`decimate`] with the local rounds' settings given.
fn decimate_with(
    mesh: &TriMesh,
    params: &Params,
    local: Local,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Decimated, Error> {
    params.validate()?;
    let n_faces = mesh.n_faces();
    if n_faces > (u32::MAX / 3) as usize {
        return Err(Error::TooManyFaces { n_faces });
    }
    let target = params.target_face_count(n_faces);
    let planned = n_faces.saturating_sub(target).div_ceil(2);
    let mut state = State::new(mesh, params);
    let locked_vertices = state.verts.iter().filter(|v| v.locked).count();
    let mut history = History::new(mesh.n_vertices(), n_faces);
    // Each collapse of an interior edge deletes two faces and renames the corners of the
    // removed vertex's other faces, four at the average valence of six.
    history.reserve(planned, 2 * planned, 4 * planned);
    let mut rejected = Rejections::default();
    let mut faces_alive = n_faces;
    let mut passes = 0;
    let (local_rounds, mut left) =
        state.local_rounds(local, target, &mut faces_alive, &mut history, &mut rejected, &mut |n| {
            progress(n, planned)
        });
    let mut lookahead = Lookahead::default();
    let stop = loop {
        if faces_alive <= target {
            break StopReason::TargetReached;
        }
        passes += 1;
        // The first pass goes on from the candidates the local rounds left; later ones queue
        // every edge again, the refused ones included.
        let mut queue = left.take().unwrap_or_else(|| state.initial_queue());
        let before = history.len();
        while faces_alive > target {
            let Some(c) = queue.pop(|c| state.may_be_current(c), |c| state.is_current(c)) else { break };
            state.prefetch_upcoming(&queue, &mut lookahead);
            let deleted = state.try_collapse(c, &mut history, &mut rejected, |d| queue.push(d));
            faces_alive -= deleted;
            if deleted > 0 && history.len().is_multiple_of(PROGRESS_EVERY) {
                progress(history.len(), planned);
            }
        }
        if faces_alive > target && (history.len() == before || passes == MAX_PASSES) {
            break StopReason::NoValidCollapse;
        }
    };
    progress(history.len(), planned);
    let polished_vertices = if params.polish { state.polish(mesh, params, &mut history) } else { 0 };
    let coarse = state.coarse_mesh();
    let report = Report {
        input_faces: n_faces,
        target_faces: target,
        faces: coarse.n_faces(),
        vertices: coarse.n_vertices(),
        collapses: history.len(),
        max_error_rel: history.max_error().sqrt(),
        stop,
        passes,
        local_rounds,
        locked_vertices,
        rejected,
        polished_vertices,
    };
    debug_assert_eq!(report.faces, faces_alive);
    Ok(Decimated { coarse, history, report })
}

fn count(r: &mut Rejections, g: Guard) {
    match g {
        Guard::Link => r.link += 1,
        Guard::BoundaryBridge => r.boundary_bridge += 1,
        Guard::Tetrahedron => r.tetrahedron += 1,
        Guard::NormalFlip => r.normal_flip += 1,
        Guard::Sliver => r.sliver += 1,
        Guard::ErrorLimit => r.error_limit += 1,
    }
}

/// Rounds a normalised coordinate to the frame grid (ties away from zero).
#[inline]
fn to_grid(x: f64) -> f64 {
    (x / FRAME_GRID).round() * FRAME_GRID
}

/// The normalised frame (see the module doc): the bounding box's centre and diagonal.
#[derive(Debug, Clone, Copy)]
struct Frame {
    center: Vec3,
    diag: f64,
}

impl Frame {
    fn of(mesh: &TriMesh) -> Self {
        match Aabb::of(mesh.positions()) {
            Some(b) if b.diagonal() > 0.0 => Self { center: b.center(), diag: b.diagonal() },
            _ => Self { center: [0.0; 3], diag: 1.0 },
        }
    }

    /// A position in the input's units, in the frame, on its grid.
    #[inline]
    fn to_frame(self, p: Vec3) -> Vec3 {
        // Listed, not mapped: `array::map` compiled to a call here.
        let [x, y, z] = scale(sub(p, self.center), 1.0 / self.diag);
        [to_grid(x), to_grid(y), to_grid(z)]
    }

    /// A position in the frame, in the input's units.
    #[inline]
    fn to_input(self, p: Vec3) -> Vec3 {
        add(scale(p, self.diag), self.center)
    }
}

/// Candidates prefetched ahead of their pop (see [`State::prefetch_upcoming`]).
const AHEAD: usize = 4;

/// The candidates seen among the queue's upcoming ones at the last collapse, with the level
/// of their loads prefetched so far. A candidate seen again gets the next level: each level
/// reads what the previous one prefetched a whole collapse earlier, so it no longer waits.
#[derive(Debug, Clone, Copy)]
struct Lookahead {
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

impl State {
    fn new(mesh: &TriMesh, params: &Params) -> Self {
        let n = mesh.n_vertices();
        let faces = mesh.faces().to_vec();
        let frame = Frame::of(mesh);
        let prefetch_ahead = n >= PREFETCH_FROM;
        let positions = mesh.positions();
        let pos: Vec<Vec3> =
            (0..n).into_par_iter().with_min_len(1024).map(|v| frame.to_frame(positions[v])).collect();

        // Faces with a repeated corner have no edges to collapse; they are kept as they are and
        // their corners locked.
        let repeated = |f: &[u32; 3]| f[0] == f[1] || f[1] == f[2] || f[0] == f[2];
        let mut locked = vec![false; n];
        for f in &faces {
            if repeated(f) {
                for &v in f {
                    locked[v as usize] = true;
                }
            }
        }
        let adj = Adjacency::new(n, &faces, |fi| repeated(&faces[fi]));

        // Each vertex record on its own, in parallel: position, flags and the fan's analysis.
        let mut verts: Vec<Vertex> = (0..n).into_par_iter().with_min_len(1024).map_init(Fan::default, |fan, v| {
            // The fan analysis reads the faces only.
            if prefetch_ahead {
                prefetch_faces_ahead(&adj, &faces, in_order(n), v);
            }
            let (manifold, boundary, first_above) = match closed_disk(v as u32, adj.faces_of(v), &faces) {
                Some(mask) => (true, false, mask),
                None => {
                    let (manifold, boundary) = fan.analyse(v, adj.faces_of(v), &faces);
                    (manifold, boundary, UNKNOWN_FAN)
                }
            };
            Vertex {
                pos: pos[v],
                locked: locked[v] || !manifold,
                boundary,
                pinned: params.lock_boundary && boundary,
                first_above,
                ..Vertex::default()
            }
        }).collect();

        // The face quadrics (each face's plane weighted by its area [GH97, section 5 / 6.2]),
        // scattered to the corners in face order: each vertex sums its faces in increasing
        // order, the same bits at any thread count as the gather per vertex this replaced,
        // which computed every face's plane at each of its three corners. Single-threaded on
        // igea-loop-1m the set-up went from 0.18-0.20 to 0.12-0.16 s (warm, timers); with two
        // threads, where the gather ran in parallel, it is unchanged (0.10-0.14 s). The
        // corners' records are prefetched sixteen faces ahead.
        const AHEAD_FACES: usize = 16;
        for (fi, f) in faces.iter().enumerate() {
            if let Some(g) = faces.get(fi + AHEAD_FACES).filter(|_| prefetch_ahead) {
                for &c in g {
                    let w = &verts[c as usize];
                    prefetch(&w.q.m[0]);
                    prefetch(&w.q.weight);
                    prefetch(&pos[c as usize]);
                }
            }
            if repeated(f) {
                continue;
            }
            if let Some(fq) = face_quadric(f.map(|c| pos[c as usize])) {
                for &c in f {
                    verts[c as usize].q.add(&fq);
                }
            }
        }
        drop(pos);

        // Boundary penalty quadrics [GH97, section 6.2], on each boundary edge once (from its
        // smaller endpoint), sequentially: an edge's quadric goes to both endpoints.
        let mut fan = Fan::default();
        for v in 0..n {
            if !verts[v].boundary {
                continue;
            }
            fan.analyse(v, adj.faces_of(v), &faces);
            for &(u, count, li) in &fan.edges {
                if count != 1 || (u as usize) < v {
                    continue;
                }
                let [p0, p1, p2] =
                    faces[adj.faces_of(v)[li as usize] as usize].map(|c| verts[c as usize].pos);
                let (pv, pu) = (verts[v].pos, verts[u as usize].pos);
                let e = sub(pu, pv);
                if let Some(m) = normalized(cross(sub(p1, p0), sub(p2, p0)))
                    .and_then(|face_normal| normalized(cross(e, face_normal)))
                {
                    let q = Quadric::plane(m, -dot(m, pv), params.boundary_weight * dot(e, e));
                    verts[v].q.add(&q);
                    verts[u as usize].q.add(&q);
                }
            }
        }
        let turn = params.max_normal_turn_deg.to_radians().cos();
        Self {
            out: mesh.positions().to_vec(),
            verts,
            face_alive: vec![true; faces.len()],
            faces,
            vertex_alive: vec![true; n],
            adj,
            marks: Marks::default(),
            optimal_placement: params.optimal_placement,
            face_check: FaceCheck { cos_max_turn: turn, min_quality: params.min_quality },
            max_error2: params.max_error_rel.map_or(f64::INFINITY, |e| e * e),
            frame,
            prefetch_ahead,
            fresh: true,
            neighbours: Vec::new(),
            moved: Vec::new(),
            fan: Vec::new(),
            removed_faces: Vec::new(),
            gone: Vec::new(),
            renamed: Vec::new(),
        }
    }

    /// One candidate per collapsible edge of the current mesh, from its smaller endpoint, in
    /// vertex order. Blocks of vertices are planned in parallel and joined in order, so the
    /// queue is the same at any thread count.
    fn initial_queue(&self) -> Queue {
        const BLOCK: usize = 4096;
        let n = self.verts.len();
        let blocks: Vec<Vec<Candidate>> = (0..n.div_ceil(BLOCK))
            .into_par_iter()
            .map(|b| {
                // A closed mesh has three edges per vertex.
                let mut out = Vec::with_capacity(3 * BLOCK);
                self.plan_sweep(in_order(n), b * BLOCK..n.min((b + 1) * BLOCK), &mut out);
                out
            })
            .collect();
        Queue::from_blocks(&blocks)
    }

    /// The queue entries of the edges from `v` to each of `us`, in order, to `push`; none for
    /// an edge that may never collapse (a locked endpoint, or both pinned).
    #[inline]
    fn candidates_to(&self, v: u32, us: &[u32], mut push: impl FnMut(Candidate)) {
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

    /// `false` when a candidate is out of date for sure: [`State::is_current`] on the stamps'
    /// low bytes, which mostly hit in cache.
    #[inline]
    fn may_be_current(&self, c: &Candidate) -> bool {
        let low = self.adj.version_low(c.a() as usize).wrapping_add(self.adj.version_low(c.b() as usize));
        low == c.stamp() as u8
    }

    /// Whether a popped candidate still describes the current mesh.
    #[inline]
    fn is_current(&self, c: &Candidate) -> bool {
        // Stamps only grow and a removed vertex's is bumped at its removal, so the sum matches
        // only when neither endpoint changed or disappeared since the push.
        self.adj.version(c.a() as usize).wrapping_add(self.adj.version(c.b() as usize)) == c.stamp()
    }

    /// Placement and cost of collapsing `(a, b)`, `a < b` [GH97, section 4]: the quadric's
    /// minimiser when it is well conditioned, else the best of the endpoints and the midpoint;
    /// a pinned endpoint's position when one is pinned; `None` when both are.
    #[inline(always)]
    fn plan(&self, a: u32, b: u32) -> Option<Plan> {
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

    /// Runs every guard on collapsing `(a, b)`; on success, which endpoint is kept, which
    /// removed, and the plan.
    fn evaluate(&mut self, a: u32, b: u32) -> Result<(u32, u32, Plan), Guard> {
        let (ai, bi) = (a as usize, b as usize);
        self.touch_surroundings(a, b);
        // Branch-free tests on the corners, here and below (see `branch_free`).
        let n_shared =
            self.adj.faces_of(ai).iter().map(|&fi| holds(self.faces[fi as usize], b) as usize).sum();
        if guards::is_boundary_bridge(n_shared, self.verts[ai].boundary, self.verts[bi].boundary) {
            return Err(Guard::BoundaryBridge);
        }
        let (deg_a, deg_b) = (self.adj.degree(ai), self.adj.degree(bi));
        if guards::closes_tetrahedron(deg_a, deg_b, n_shared) {
            return Err(Guard::Tetrahedron);
        }
        if !guards::link_condition(&self.adj, &self.faces, &mut self.verts, &mut self.marks, a, b, n_shared) {
            return Err(Guard::Link);
        }
        let Some(plan) = self.plan(a, b) else { return Err(Guard::ErrorLimit) };
        if plan.quadric.weight > 0.0 && plan.cost > self.max_error2 * plan.quadric.weight {
            return Err(Guard::ErrorLimit);
        }
        // The faces that survive with a moved corner: those of `a` without `b` and of `b`
        // without `a`, listed first with the place of the moving corner.
        let mut moved = Compact::new(&mut self.moved, deg_a + deg_b);
        for (v, other) in [(a, b), (b, a)] {
            for &fi in self.adj.faces_of(v as usize) {
                let f = self.faces[fi as usize];
                moved.push((fi, corner_of(f, v)), !holds(f, other));
            }
        }
        let n = moved.len();
        for &(fi, k) in &self.moved[..n] {
            let f = self.faces[fi as usize];
            let before = f.map(|c| self.verts[c as usize].pos);
            let mut after = before;
            after[k] = plan.position;
            self.face_check.check(before, after)?;
        }
        // Keep the endpoint with the larger fan (fewer corners to rename), a pinned one
        // always; ties keep the smaller index.
        let keep_a = match (self.verts[ai].pinned, self.verts[bi].pinned) {
            (true, _) => true,
            (_, true) => false,
            _ => deg_a >= deg_b,
        };
        Ok(if keep_a { (a, b, plan) } else { (b, a, plan) })
    }

    /// Collapses candidate `c` if every guard passes, and then hands the new candidates of the
    /// edges around the kept vertex to `push`; returns the number of faces deleted (0 when
    /// refused, the guard counted in `rejected`).
    fn try_collapse(
        &mut self,
        c: Candidate,
        history: &mut History,
        rejected: &mut Rejections,
        push: impl FnMut(Candidate),
    ) -> usize {
        match self.evaluate(c.a(), c.b()) {
            Ok((kept, removed, plan)) => {
                let deleted = self.collapse(kept, removed, &plan, history);
                self.requeue_around(kept, push);
                deleted
            }
            Err(g) => {
                count(rejected, g);
                0
            }
        }
    }

    /// The local rounds (see the module doc): while the mesh has more than [`LOCAL_UNTIL`]
    /// times the target's faces, each round takes a cost threshold (a quantile of a sample of
    /// the current candidates' costs) and decimates the cells one after the other, each
    /// greedily from its own queue up to the threshold. Every candidate goes to its smaller
    /// endpoint's cell, so none is lost between rounds. Returns the number of rounds and the
    /// candidates left, for the global queue (`None` when no round ran).
    fn local_rounds(
        &mut self,
        local: Local,
        target: usize,
        faces_alive: &mut usize,
        history: &mut History,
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
                    self.warm_up(cells.members(c));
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

    /// A queue of the candidates of the edges whose smaller endpoint is one of `members`
    /// (increasing), prefetching as [`State::initial_queue`] does.
    fn cell_queue(&self, members: &[u32]) -> Queue {
        let mut candidates = Vec::with_capacity(3 * members.len());
        self.plan_sweep(in_list(members), 0..members.len(), &mut candidates);
        Queue::from_blocks(&[candidates])
    }

    /// Appends to `out` the candidates of the edges above the `i`-th vertex of a sweep
    /// (`vertex_at`, see [`prefetch_sweep`]) for each `i` in `range`, in order, prefetching
    /// the vertices ahead.
    fn plan_sweep(
        &self,
        vertex_at: impl Fn(usize) -> Option<usize>,
        range: std::ops::Range<usize>,
        out: &mut Vec<Candidate>,
    ) {
        let mut neighbours = Vec::new();
        for i in range {
            if self.prefetch_ahead {
                prefetch_sweep(&self.adj, &self.faces, &vertex_at, i, |c| self.prefetch_vertex(c as usize));
            }
            if let Some(v) = vertex_at(i) {
                self.edges_above(v as u32, &mut neighbours, |c| out.push(c));
            }
        }
    }

    /// The candidates of the edges from `v` to its neighbours above it, to `push` (none for a
    /// locked or removed `v`); `neighbours` is scratch.
    #[inline]
    fn edges_above(&self, v: u32, neighbours: &mut Vec<u32>, push: impl FnMut(Candidate)) {
        let record = &self.verts[v as usize];
        if record.locked || !self.vertex_alive[v as usize] {
            return;
        }
        let fan = self.adj.faces_of(v as usize);
        let n = if self.fresh && record.first_above != UNKNOWN_FAN {
            listed_above(&self.faces, fan, v, record.first_above, neighbours)
        } else {
            neighbours_above(&self.faces, fan, v, neighbours)
        };
        self.candidates_to(v, &neighbours[..n], push);
    }

    /// Prefetches the data of `members` and their faces' corners, which the collapses in
    /// their cell are about to read, in a sweep of independent loads.
    fn warm_up(&self, members: &[u32]) {
        for i in 0..members.len() {
            prefetch_sweep(&self.adj, &self.faces, in_list(members), i, |c| self.prefetch_vertex(c as usize));
        }
    }

    /// The next local round's threshold: the [`ROUND_QUANTILE`] quantile of the keys of the
    /// candidates around a regular sample of the vertices (about [`SAMPLE_VERTICES`] of the
    /// full mesh's, fewer as the mesh shrinks); `None` when the sample has none.
    fn round_threshold(&self) -> Option<u32> {
        let n = self.verts.len();
        let mut keys = Vec::new();
        let mut neighbours = Vec::new();
        for v in (0..n).step_by((n / SAMPLE_VERTICES).max(1)) {
            self.edges_above(v as u32, &mut neighbours, |c| keys.push(c.key()));
        }
        let k = ((keys.len().checked_sub(1)?) as f64 * ROUND_QUANTILE) as usize;
        Some(*keys.select_nth_unstable(k).1)
    }

    /// Prefetches the surroundings of the candidates that the queue will probably hand out
    /// next, one level of their chain of dependent loads per collapse (see [`Lookahead`]),
    /// so that it arrives while this collapse is made. Nothing on a mesh below
    /// [`PREFETCH_FROM`].
    #[inline]
    fn prefetch_upcoming(&self, queue: &Queue, lookahead: &mut Lookahead) {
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
    fn prefetch_vertex(&self, v: usize) {
        prefetch(&self.verts[v].q);
        prefetch(&self.verts[v].pos);
        self.adj.prefetch_slot(v);
    }

    /// Level `level` of the loads of a collapse of `(a, b)`: 0 the endpoints' slots and
    /// records, 1 their face lists (reading the slots), 2 their faces (reading the lists), 3
    /// the records and slots of the corners after each endpoint (reading the faces).
    #[inline]
    fn prefetch_level(&self, a: u32, b: u32, level: u8) {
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
                        self.prefetch_vertex(around(self.faces[fi as usize], v).1.0 as usize);
                    }
                }
            }
        }
    }

    /// Loads everything a collapse of `(a, b)` reads, in loops of independent loads, so that
    /// their cache misses overlap instead of being paid one at a time by the guards, the
    /// collapse and the re-queueing: both cache lines of every vertex record around the edge
    /// (marks and positions in one, most of the quadric in the other), their version stamps
    /// (for the new candidates), the face lists of the corners of the faces on the edge and
    /// the endpoints' positions in the input's units.
    ///
    /// The loads go level by level (the faces of both fans, then per face one corner and one
    /// list), with no branch on loaded data: a loop over all three corners of each face with a
    /// test for the faces on the edge was too long for the core's reorder window to keep the
    /// later faces' misses in flight, and each mispredicted test on a missing face serialised
    /// the faces after it. The corner after `v` in each of `v`'s faces is each neighbour once
    /// (all but one on a boundary). Timed on igea-loop-1m: 0.49-0.56 s against 0.57-0.60 s
    /// for the old loop (both with the stamps next to the slots, see `Adjacency::version`,
    /// which took the touch from 0.66 to 0.55 s and the pops from 0.21 to 0.26 s).
    #[inline]
    fn touch_surroundings(&self, a: u32, b: u32) {
        /// Longer fans are touched in part (this is only a warm-up).
        const MAX: usize = 16;
        let (ai, bi) = (a as usize, b as usize);
        let mut touch = self.out[ai][0] + self.out[bi][0];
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
                let (next, third) = around(*f, v).1;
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

    /// Collapses `removed` into `kept` at the plan's position, records it, and returns the
    /// number of faces deleted.
    fn collapse(&mut self, kept: u32, removed: u32, plan: &Plan, history: &mut History) -> usize {
        let (ki, ri) = (kept as usize, removed as usize);
        self.fresh = false;
        self.fan.clear();
        self.fan.extend_from_slice(self.adj.faces_of(ri));
        self.removed_faces.clear();
        self.renamed.clear();
        // Arithmetic rather than searches with an early exit (see `branch_free`): `removed` is
        // a corner of each face of its fan (the lists are exact), and the faces on the edge
        // hold `kept` and `removed` once each, so their third corner is what the XOR of the
        // three leaves.
        for &fi in &self.fan {
            let f = self.faces[fi as usize];
            if holds(f, kept) {
                self.removed_faces.push(RemovedFace { face: fi, corners: f });
            } else {
                let k = corner_of(f, removed);
                self.faces[fi as usize][k] = kept;
                self.renamed.push(fi * 3 + k as u32);
            }
        }
        for r in &self.removed_faces {
            self.face_alive[r.face as usize] = false;
            let [c0, c1, c2] = r.corners;
            self.adj.remove((c0 ^ c1 ^ c2 ^ kept ^ removed) as usize, r.face);
        }
        // The lists are exact, so the faces to drop from the two fans are the ones just
        // deleted (two, one on a boundary): a search of those instead of a random read of
        // `face_alive` per face, and no counting pass.
        self.gone.clear();
        self.gone.extend(self.removed_faces.iter().map(|r| r.face));
        self.adj.merge(ki, ri, &self.gone);

        let (a, b) = if kept < removed { (ki, ri) } else { (ri, ki) };
        let new_out = match plan.placement {
            Placement::A => self.out[a],
            Placement::B => self.out[b],
            Placement::Mid => scale(add(self.out[a], self.out[b]), 0.5),
            Placement::Optimal(p) => self.frame.to_input(p),
        };
        let error = if plan.quadric.weight > 0.0 { plan.cost / plan.quadric.weight } else { 0.0 };
        let record = Collapse {
            kept,
            removed,
            kept_before: self.out[ki],
            removed_position: self.out[ri],
            kept_after: new_out,
            error,
        };
        history.push(record, &self.removed_faces, &self.renamed);
        self.out[ki] = new_out;
        self.verts[ki].pos = plan.position;
        self.verts[ki].q = plan.quadric;
        self.verts[ki].boundary |= self.verts[ri].boundary;
        self.vertex_alive[ri] = false;
        self.adj.bump_version(ki);
        self.adj.bump_version(ri);
        self.removed_faces.len()
    }

    /// Queues the edges around `v` afresh (their costs changed with `v`'s quadric and position).
    /// The candidates go to `push`.
    fn requeue_around(&mut self, v: u32, push: impl FnMut(Candidate)) {
        // The distinct neighbours in fan order (of first appearance), deduplicated by marks in
        // the vertex records, which `candidate` reads next anyway, instead of a linear search
        // over the neighbours found so far (re-queueing 0.31 -> 0.27 s on igea-loop-1m).
        // Without a branch on whether a corner was seen before (see `branch_free`).
        self.marks.clear(&mut self.verts);
        let mut fresh = Compact::new(&mut self.neighbours, 3 * self.adj.degree(v as usize));
        for &fi in self.adj.faces_of(v as usize) {
            for &u in &self.faces[fi as usize] {
                fresh.push(u, (u != v) & self.marks.insert(&mut self.verts, u));
            }
        }
        let n = fresh.len();
        self.candidates_to(v, &self.neighbours[..n], push);
    }

    /// Fits the surviving vertices to the input surface (see the `polish` module) and writes
    /// the new positions into their last collapse records; returns how many moved.
    fn polish(&mut self, mesh: &TriMesh, params: &Params, history: &mut History) -> usize {
        if history.is_empty() {
            return 0;
        }
        let n = self.verts.len();
        let frame = self.frame;
        let to_frame = move |p: Vec3| frame.to_frame(p);
        // Backwards through the history: the first record keeping a vertex is its last, and
        // a removed vertex goes where its keeper goes in the end.
        let mut coarse_of: Vec<u32> = (0..n as u32).collect();
        let mut last = vec![u32::MAX; n];
        for (i, c) in history.collapses().iter().enumerate().rev() {
            coarse_of[c.removed as usize] = coarse_of[c.kept as usize];
            if last[c.kept as usize] == u32::MAX {
                last[c.kept as usize] = i as u32;
            }
        }
        let (adj, verts) = (&self.adj, &self.verts);
        let faces_of = |v: usize| adj.faces_of(v);
        let movable = |v: usize| last[v] != u32::MAX && !verts[v].locked && !verts[v].pinned;
        let position = |v: usize| verts[v].pos;
        let input = crate::polish::Input {
            full: mesh.positions(),
            to_frame: &to_frame,
            full_faces: mesh.faces(),
            coarse_of: &coarse_of,
            faces: &self.faces,
            vertex_alive: &self.vertex_alive,
            faces_of: &faces_of,
            movable: &movable,
            position: &position,
            check: FaceCheck {
                cos_max_turn: crate::polish::MAX_TURN_DEG.to_radians().cos(),
                min_quality: params.min_quality,
            },
        };
        let moved = crate::polish::polish(&input);
        for &(v, p) in &moved {
            let (v, pos) = (v as usize, p.map(to_grid));
            let out = self.frame.to_input(pos);
            self.verts[v].pos = pos;
            self.out[v] = out;
            history.set_kept_after(last[v] as usize, out);
        }
        moved.len()
    }

    /// The surviving vertices and faces in increasing full index.
    fn coarse_mesh(&self) -> TriMesh {
        // Surviving faces only name surviving vertices, and every position is finite (input
        // positions, midpoints of them, or checked minimisers mapped back).
        cubist_mesh::history::compact_level(&self.out, &self.vertex_alive, &self.faces, &self.face_alive)
    }
}

/// The distinct neighbours of `v` above `v` (`fan` its faces), into `out`, in fan order (of
/// first appearance); returns how many.
#[inline]
fn neighbours_above(faces: &[[u32; 3]], fan: &[u32], v: u32, out: &mut Vec<u32>) -> usize {
    out.clear();
    for &fi in fan {
        for &u in &faces[fi as usize] {
            // A fan has a handful of neighbours, half of them above `v`: a linear search beats
            // marking them.
            if u > v && !out.contains(&u) {
                out.push(u);
            }
        }
    }
    out.len()
}

/// [`neighbours_above`] for a vertex whose fan is still the closed disk that the set-up
/// analysed, from its mask (see [`Vertex::first_above`]): into the first places of `out`, the
/// same neighbours in the same order, without the search; returns how many. Per face,
/// branch-free: its corners other than `v` in storage order, each kept if its bit is set.
/// The search's tests (`u > v`, seen before) follow the order of the numbering and of the
/// corners, and were mispredicted about half the time: `neighbours_above` took 4 % of the
/// samples on rocker-arm at 1 %.
#[inline]
fn listed_above(faces: &[[u32; 3]], fan: &[u32], v: u32, mask: u32, out: &mut Vec<u32>) -> usize {
    let mut list = Compact::new(out, 2 * fan.len());
    for (i, &fi) in fan.iter().enumerate() {
        let f = faces[fi as usize];
        list.push(select(f[0] != v, f[0], f[1]), mask >> (2 * i) & 1 != 0);
        list.push(select(f[2] != v, f[2], f[1]), mask >> (2 * i + 1) & 1 != 0);
    }
    list.len()
}

/// Prefetching for a sweep over a sequence of vertices (`vertex_at(k)`, the `k`-th, `None`
/// past the end) that reads, at each vertex, its faces and data of their corners: at the
/// `i`-th vertex the faces of the `i + 16`-th are prefetched, and `corner` is called on the
/// corners of the faces of the `i + 8`-th, whose faces were prefetched eight vertices
/// earlier. The lists themselves come in order (the vertices are increasing), which the
/// hardware prefetcher follows; the faces and corners of a scan's vertices are scattered.
#[inline]
fn prefetch_sweep(
    adj: &Adjacency,
    faces: &[[u32; 3]],
    vertex_at: impl Fn(usize) -> Option<usize>,
    i: usize,
    mut corner: impl FnMut(u32),
) {
    const NEAR: usize = 8;
    prefetch_faces_ahead(adj, faces, &vertex_at, i);
    if let Some(v) = vertex_at(i + NEAR) {
        for &fi in adj.faces_of(v) {
            for &c in &faces[fi as usize] {
                corner(c);
            }
        }
    }
}

/// The first stage of [`prefetch_sweep`] alone, for a sweep that reads only the faces: at the
/// `i`-th vertex, prefetches the faces of the `i + 16`-th.
#[inline]
fn prefetch_faces_ahead(
    adj: &Adjacency,
    faces: &[[u32; 3]],
    vertex_at: impl Fn(usize) -> Option<usize>,
    i: usize,
) {
    const FAR: usize = 16;
    if let Some(v) = vertex_at(i + FAR) {
        for &fi in adj.faces_of(v) {
            prefetch(&faces[fi as usize]);
        }
    }
}

/// The `k`-th vertex of a sweep over all `n` in order, for [`prefetch_sweep`].
#[inline]
fn in_order(n: usize) -> impl Fn(usize) -> Option<usize> {
    move |k| (k < n).then_some(k)
}

/// The `k`-th vertex of a sweep over `members`, for [`prefetch_sweep`].
#[inline]
fn in_list(members: &[u32]) -> impl Fn(usize) -> Option<usize> + '_ {
    |k| members.get(k).map(|&v| v as usize)
}

/// The area-weighted plane quadric of a face [GH97, section 6.2]; `None` for a degenerate face.
#[inline]
fn face_quadric([p0, p1, p2]: [Vec3; 3]) -> Option<Quadric> {
    let twice = cross(sub(p1, p0), sub(p2, p0));
    let nrm = normalized(twice)?;
    Some(Quadric::plane(nrm, -dot(nrm, p0), 0.5 * dot(twice, twice).sqrt()))
}

/// Scratch for the analysis of one vertex's fan.
#[derive(Debug, Default)]
struct Fan {
    /// `(neighbour, faces on the edge, first face's position in the fan)`.
    edges: Vec<(u32, u32, u32)>,
    /// Union-find over the fan's faces, joined across shared edges.
    uf: Vec<u32>,
}

impl Fan {
    /// Counts the faces on each edge of `v` (`fan` = its faces) and whether they form one
    /// edge-connected fan (union-find over the faces, joined across shared edges); returns
    /// (manifold: no edge with more than two faces and one fan, boundary: an edge with one
    /// face). The set-up tries [`closed_disk`] first.
    fn analyse(&mut self, v: usize, fan: &[u32], faces: &[[u32; 3]]) -> (bool, bool) {
        self.edges.clear();
        self.uf.clear();
        self.uf.extend(0..fan.len() as u32);
        let mut unions = 0;
        for (li, &fi) in fan.iter().enumerate() {
            for &u in &faces[fi as usize] {
                if u as usize == v {
                    continue;
                }
                match self.edges.iter_mut().find(|e| e.0 == u) {
                    Some(e) => {
                        e.1 += 1;
                        if e.1 == 2 && union(&mut self.uf, e.2, li as u32) {
                            unions += 1;
                        }
                    }
                    None => self.edges.push((u, 1, li as u32)),
                }
            }
        }
        let non_manifold_edge = self.edges.iter().any(|e| e.1 > 2);
        let boundary = self.edges.iter().any(|e| e.1 == 1);
        (fan.is_empty() || (!non_manifold_edge && fan.len() - unions == 1), boundary)
    }
}

/// Whether `fan` (the faces around `v`) is one consistently oriented closed disk: each face
/// `(v, n, p)` (corners after and before `v`) is followed across its edge `(v, p)` by the face
/// whose `n` is `p`, and these steps go once around all the faces. Then every edge of `v` has
/// two faces and the fan is edge-connected, so [`Fan::analyse`] would find it manifold and
/// not on a boundary. It is the common case, and this test skips the edge counting and the
/// union-find: the fan analysis went from 140 to 80 million instructions on igea.ply (every
/// vertex there is interior), about 0.02 s of the set-up on igea-loop-1m.
///
/// For a closed disk, returns the corners that [`neighbours_above`] lists (the mask of
/// [`Vertex::first_above`]): the walk gives each neighbour's two faces, the one before it and
/// the one after it around `v`, and the earlier of the two in the list is where the search
/// would meet it first.
fn closed_disk(v: u32, fan: &[u32], faces: &[[u32; 3]]) -> Option<u32> {
    // Larger fans take the general path.
    const MAX: usize = MASKED_FAN_MAX;
    let k = fan.len();
    if !(3..=MAX).contains(&k) {
        return None;
    }
    let (mut next, mut prev, mut middle) = ([0u32; MAX], [0u32; MAX], [false; MAX]);
    for (i, &fi) in fan.iter().enumerate() {
        let f = faces[fi as usize];
        let (holds_v, after_before) = around(f, v);
        if !holds_v {
            return None;
        }
        (next[i], prev[i]) = after_before;
        middle[i] = f[1] == v;
    }
    // `where_next(x)`: the faces whose `n` is `x`, as a bit mask, all `k` compared at once in
    // two vectors of eight lanes (a search with an early exit per step was most of this
    // test's time: its exit, where `x` sits in the fan, is a guess for the branch predictor).
    const _: () = assert!(MASKED_FAN_MAX == 16);
    let lanes = [0, 8].map(|at| u32x8::new(std::array::from_fn(|i| next[at + i])));
    let faces_mask = (1u32 << k) - 1;
    let where_next = |x: u32| {
        let x = u32x8::splat(x);
        (lanes[0].simd_eq(x).to_bitmask() | lanes[1].simd_eq(x).to_bitmask() << 8) & faces_mask
    };
    // Distinct `n` make the step a function. A walk that first comes back to face 0 after `k`
    // steps then went once around every face, so the `p` are the `n` in another order.
    if (0..k).any(|i| where_next(next[i]) != 1 << i) {
        return None;
    }
    // `after[i]`: the face that follows face `i`, across the edge to `prev[i]`; a face with
    // none (a boundary edge) ends the test. Each is found on its own, so the compares of all
    // `k` overlap; the walk then follows the table, one byte load a step (it found each next
    // face by a compare of the lanes before, a chain of `k` compares, each waiting on the
    // last: the test was 7 % of rocker-arm's time at 1 % for 3 % of its instructions).
    let mut after = [0u8; MAX];
    let mut all_found = true;
    for i in 0..k {
        let found = where_next(prev[i]);
        all_found &= found != 0;
        after[i] = found.trailing_zeros() as u8;
    }
    if !all_found {
        return None;
    }
    let mut at = 0;
    for step in 1..=k {
        at = after[at] as usize;
        if at == 0 {
            return (step == k).then(|| first_above(v, &next[..k], &prev[..k], &middle[..k], &after[..k]));
        }
    }
    None
}

/// The mask of [`Vertex::first_above`] for a closed disk around `v` (see [`closed_disk`]):
/// face `i`'s neighbour `next[i]` is also in the face before it, `prev[i]` in the face after
/// it (`after[i]`); each is listed at face `i` when that other face comes later in the list
/// and the neighbour is above `v`. In storage order the corner after `v` comes first, unless
/// `v` is the face's middle corner.
fn first_above(v: u32, next: &[u32], prev: &[u32], middle: &[bool], after: &[u8]) -> u32 {
    let mut before = [0u8; MASKED_FAN_MAX];
    for (i, &j) in after.iter().enumerate() {
        before[j as usize] = i as u8;
    }
    let mut mask = 0;
    for i in 0..next.len() {
        // Without branches: which neighbour is listed first depends on the face's storage
        // order, which the predictor cannot learn.
        let next_here = (before[i] as usize > i) & (next[i] > v);
        let prev_here = (after[i] as usize > i) & (prev[i] > v);
        let m = middle[i];
        let (first, second) = ((m & prev_here) | (!m & next_here), (m & next_here) | (!m & prev_here));
        mask |= (first as u32) << (2 * i) | (second as u32) << (2 * i + 1);
    }
    mask
}

/// The corners after and before `v` in face `f` (in its orientation), found without a
/// branch on the face's data, and whether `f` holds `v` at all (if not, the pair is
/// meaningless).
#[inline]
fn around(f: [u32; 3], v: u32) -> (bool, (u32, u32)) {
    // `at` is 3 only for a face holding `v` twice, which no face list holds; the tables give
    // what `(at + 1) % 3` and `(at + 2) % 3` would, without the two remainders.
    const NEXT: [usize; 4] = [1, 2, 0, 1];
    const PREV: [usize; 4] = [2, 0, 1, 2];
    let at = corner_of(f, v);
    (f[at.min(2)] == v, (f[NEXT[at]], f[PREV[at]]))
}

/// Union of two local fan faces; whether they were apart.
fn union(parent: &mut [u32], a: u32, b: u32) -> bool {
    let find = |p: &mut [u32], mut x: u32| {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    };
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra == rb {
        return false;
    }
    let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
    parent[hi as usize] = lo;
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use cubist_mesh::shapes;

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

    #[test]
    fn closed_disk_test_agrees_with_the_general_analysis() {
        let mesh = shapes::icosphere(2);
        // Renumbered by a stride coprime with the count, so that the neighbours above a vertex
        // fall anywhere in its fan.
        let n = mesh.n_vertices() as u32;
        assert_eq!(n % 7, 1);
        let all: Vec<[u32; 3]> = mesh.faces().iter().map(|f| f.map(|v| v * 7 % n)).collect();
        // The closed sphere, the sphere with a hole, and with one face turned over.
        let mut holed = all.clone();
        holed.remove(7);
        let mut flipped = all.clone();
        flipped[3].swap(0, 1);
        for faces in [all, holed, flipped] {
            let adj = Adjacency::new(mesh.n_vertices(), &faces, |_| false);
            let mut fan = Fan::default();
            let mut closed = 0;
            let (mut searched, mut listed) = (Vec::new(), Vec::new());
            for v in 0..mesh.n_vertices() {
                let general = fan.analyse(v, adj.faces_of(v), &faces);
                if let Some(mask) = closed_disk(v as u32, adj.faces_of(v), &faces) {
                    assert_eq!(general, (true, false), "vertex {v}");
                    closed += 1;
                    // The mask lists what the search finds, in the same order.
                    let a = neighbours_above(&faces, adj.faces_of(v), v as u32, &mut searched);
                    let b = listed_above(&faces, adj.faces_of(v), v as u32, mask, &mut listed);
                    assert_eq!(&searched[..a], &listed[..b], "vertex {v}");
                }
            }
            assert!(closed > mesh.n_vertices() / 2);
        }
        // Fans of vertex 0 that go around but are not one disk: two disks sharing the vertex
        // (a bowtie), and a disk whose faces repeat a neighbour (`n` = 1 twice, an edge with
        // four faces).
        let bowtie = [[0, 1, 2], [0, 2, 3], [0, 3, 1], [0, 4, 5], [0, 5, 6], [0, 6, 4]];
        let repeated = [[0, 1, 2], [0, 2, 3], [0, 3, 1], [0, 1, 4], [0, 4, 1]];
        let disk = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]];
        for (faces, closed) in [(&bowtie[..], false), (&repeated[..], false), (&disk[..], true)] {
            let fan: Vec<u32> = (0..faces.len() as u32).collect();
            assert_eq!(closed_disk(0, &fan, faces).is_some(), closed, "{faces:?}");
            let (manifold, boundary) = Fan::default().analyse(0, &fan, faces);
            assert_eq!(manifold && !boundary, closed, "{faces:?}");
        }
    }
}
