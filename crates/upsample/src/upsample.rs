//! The driver: validate, set up the coarsest level, undo the collapses last to first as vertex
//! splits placed by fitted affine maps (algorithms.md section 3). The connectivity half of the
//! replay is `stencils.rs`; the numeric half, `Placement`, and the scheduling of the two
//! (side by side or alternating) are here.

use std::sync::atomic::{AtomicUsize, Ordering};

use cubist_mesh::geometry::Aabb;
use cubist_mesh::{History, TriMesh};

use crate::fit::{Conditioning, Fit, FitKind, IDENTITY, Mat3, Point, fit_affine};
use crate::stencils::{Connectivity, NO_RECORD, StencilForm, Tasks, unique_into};
use crate::{Error, Params};

/// Stencils whose points agree to about eight significant digits of the mesh's size carry no
/// usable shape: below `(FLOOR_REL * diagonal)^2` an eigenvalue of the stencil covariance is
/// treated as zero whatever `tau` says.
const FLOOR_REL: f64 = 1e-8;

/// The whole coarse mesh's affine fit is the prior of the coarse one-ring fits. It has
/// thousands of points, so it is only regularised (towards the identity) when the coarse mesh
/// is planar to rounding.
const GLOBAL_TAU: f64 = 1e-12;

/// The widest ring searched for a well-conditioned prior of a coarse vertex: a 4-ring of a
/// 5k-face scan spans a few percent of it, wide enough to bend out of any flat patch yet local.
const MAX_PRIOR_RING: usize = 4;

/// How many fits ahead [`Placement::prefetch`] touches the positions a stencil will read.
const PREFETCH_AHEAD: usize = 2;

/// What [`upsample`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Upsampled {
    /// Deformed positions of every full-mesh vertex, in the full mesh's vertex order.
    pub positions: Vec<[f64; 3]>,
    /// The full mesh's faces, exactly as the decimator received them.
    pub faces: Vec<[u32; 3]>,
    /// Counts of what happened.
    pub report: Report,
}

impl Upsampled {
    /// The result as a mesh.
    ///
    /// # Errors
    /// [`cubist_mesh::Error`] if a position is not finite (only possible for inputs near the
    /// `f64` range).
    pub fn into_mesh(self) -> Result<TriMesh, cubist_mesh::Error> {
        TriMesh::new(self.positions, self.faces)
    }
}

/// Counts of what [`upsample`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Report {
    /// Vertex splits performed (the history's length).
    pub n_splits: usize,
    /// Affine fits solved (coarse setup, splits and, with [`crate::TransformUpdate::Refit`], refits).
    pub n_fits: usize,
    /// Fits in which at least one thin direction was regularised towards the prior.
    pub n_regularized: usize,
    /// Fits whose stencil was a point (to `FLOOR_REL`): the prior's linear part was used.
    pub n_degenerate: usize,
    /// Bytes held by the upsampler's own buffers at their peak (positions, faces, adjacency,
    /// per-vertex maps), excluding the history and the inputs.
    pub working_bytes: usize,
}

/// Carries a deformation of the coarse mesh back to the full mesh of `history`
/// [MS11, section 4]: undoes the collapses from last to first; each split of `s` into
/// `(s, t)` fits the affine map `(A, b)` sending the stencil (`s` and its one-ring at the
/// coarser level) from rest to deformed positions, and places `Q[s] = A p_s + b` and
/// `Q[t] = A p_t + b` with the finer level's rest positions. See [`Params`] for the
/// regularisation and what a vertex's map is afterwards.
///
/// `coarse_rest` is the coarse mesh as the history left it (vertices and faces in the order of
/// [`History::coarse_vertices`] and [`History::coarse_faces`], i.e. `history.coarse_mesh(full)`)
/// and `coarse_deformed` its deformed positions in the same vertex order. `progress(done,
/// total)` is called every few thousand splits with `total` the number of splits.
///
/// # Errors
/// [`Error::History`] for an inconsistent history, [`Error::CountMismatch`] when the coarse
/// counts differ from the history's, [`Error::NonFiniteDeformed`] for a NaN or infinite
/// deformed coordinate, [`Error::Inconsistent`] when the coarse faces are not the ones the
/// history produced, [`Error::InvalidParam`] for parameters out of range.
pub fn upsample(
    history: &History,
    coarse_rest: &TriMesh,
    coarse_deformed: &[[f64; 3]],
    params: &Params,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Upsampled, Error> {
    params.validate()?;
    let (mut placement, mut connectivity) = prepare(history, coarse_rest, coarse_deformed, params)?;
    replay(&mut placement, &mut connectivity, progress)?;
    placement.report.working_bytes += connectivity.heap_bytes();
    let faces = connectivity.into_faces();
    let report = placement.report;
    // The deformed positions are compacted in place, in the points' own buffer (then shrunk to
    // its first half), rather than copied to a new buffer whose pages the kernel would have to
    // provide.
    let mut positions: Vec<[f64; 3]> = placement.points.into_iter().map(|[_, q]| q).collect();
    positions.shrink_to_fit();
    Ok(Upsampled { positions, faces, report })
}

/// The coarsest level with the maps of its vertices, once the history and the inputs are
/// checked (the history first: its error is reported even when the inputs are wrong too).
///
/// With two or more threads in the current rayon pool the history's check, which the replay
/// needs to be unable to fail or panic, runs on a scoped thread beside the set-up: the set-up
/// reads only the coarse vertex and face lists from the history, which stay in range whatever
/// it holds, and its result is used only once the check has passed. The check is about half of
/// the set-up's time on igea-loop-1m, and the set-up is serial, on the critical path.
fn prepare<'h>(
    history: &'h History,
    coarse_rest: &TriMesh,
    coarse_deformed: &[[f64; 3]],
    params: &Params,
) -> Result<(Placement<'h>, Connectivity<'h>), Error> {
    let set_up = || {
        let (mut placement, mut connectivity) = coarsest(history, coarse_rest, coarse_deformed, params)?;
        placement.fit_coarse_maps(&mut connectivity);
        Ok((placement, connectivity))
    };
    if rayon::current_num_threads() < 2 {
        history.validate()?;
        return set_up();
    }
    let (checked, level) = std::thread::scope(|scope| {
        let check = scope.spawn(|| history.validate());
        let level = set_up();
        (check.join(), level)
    });
    checked.unwrap_or_else(|panic| std::panic::resume_unwind(panic))?;
    level
}

/// The coarsest level: inputs checked and scattered into full numbering. Never panics, even
/// on a history that does not validate.
fn coarsest<'h>(
    history: &'h History,
    coarse_rest: &TriMesh,
    coarse_deformed: &[[f64; 3]],
    params: &Params,
) -> Result<(Placement<'h>, Connectivity<'h>), Error> {
    let cv = history.coarse_vertices();
    let cf = history.coarse_faces();
    let counts = [
        ("coarse rest vertex count", cv.len(), coarse_rest.n_vertices()),
        ("coarse rest face count", cf.len(), coarse_rest.n_faces()),
        ("coarse deformed vertex count", cv.len(), coarse_deformed.len()),
    ];
    for (what, expected, got) in counts {
        if expected != got {
            return Err(Error::CountMismatch { what, expected, got });
        }
    }
    for (vertex, p) in coarse_deformed.iter().enumerate() {
        if let Some(axis) = p.iter().position(|x| !x.is_finite()) {
            return Err(Error::NonFiniteDeformed { vertex, axis, value: p[axis] });
        }
    }
    let nv = history.n_full_vertices();
    // Zeros: every point is written (here or by the split that creates it) before a fit reads
    // it; see `Point` for why zeros and not a placeholder.
    let mut points: Vec<Point> = vec![[[0.0; 3]; 2]; nv];
    for (ci, &v) in cv.iter().enumerate() {
        points[v as usize] = [coarse_rest.positions()[ci], coarse_deformed[ci]];
    }
    let corners: Vec<[u32; 3]> = coarse_rest.faces().iter().map(|f| f.map(|c| cv[c as usize])).collect();
    let connectivity = Connectivity::coarsest(history, params.transform, &cv, &cf, &corners);
    // Zeros, not a placeholder map: a vertex's map is set (by `fit_coarse_maps` or by the split
    // that creates it) before any fit reads it, and a zeroed buffer costs the set-up nothing.
    let linear = vec![[[0.0; 3]; 3]; nv];
    let diagonal = Aabb::of(coarse_rest.positions()).map_or(0.0, |b| b.diagonal());
    let floor = (FLOOR_REL * diagonal).powi(2).max(f64::MIN_POSITIVE);
    // Points, maps and the output positions per vertex; the chunks in flight (about 14 ids per
    // split). The connectivity is added after the replay, when its overflow pool is largest.
    let working_bytes = nv * (std::mem::size_of::<Point>() + std::mem::size_of::<Mat3>() + 24)
        + (CHUNKS_IN_FLIGHT + 2) * CHUNK_SPLITS * 4 * 16;
    let placement = Placement {
        history,
        cond: Conditioning { tau: params.regularization, floor },
        points,
        linear,
        stencil: Vec::with_capacity(64),
        coarse_vertices: cv,
        report: Report { working_bytes, ..Report::default() },
    };
    Ok((placement, connectivity))
}

/// Splits per chunk handed from the symbolic to the numeric half: large enough that handing
/// over costs nothing measurable, small enough (a few hundred kB with the stencils) to stay in
/// cache between the two threads.
const CHUNK_SPLITS: usize = 1 << 12;

/// Chunks the symbolic half may run ahead of the numeric half.
const CHUNKS_IN_FLIGHT: usize = 4;

/// Undoes every collapse: [`Connectivity`] replays the connectivity and lists each fit's
/// stencil, [`Placement`] performs the fits in that order. With two or more threads in the
/// current rayon pool the two halves run side by side (the symbolic one on a scoped thread);
/// with one they alternate chunk by chunk. The fits and their order are the same either way, so
/// the output is too.
fn replay(
    placement: &mut Placement,
    connectivity: &mut Connectivity,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(), Error> {
    let total = placement.history.len();
    if rayon::current_num_threads() < 2 || total <= CHUNK_SPLITS {
        return alternate(placement, connectivity, progress);
    }
    let (full_tx, full_rx) = std::sync::mpsc::sync_channel::<Tasks>(CHUNKS_IN_FLIGHT);
    let (empty_tx, empty_rx) = std::sync::mpsc::channel::<Tasks>();
    // Chunks made and not yet taken up by the numeric half.
    let waiting = AtomicUsize::new(0);
    let waiting = &waiting;
    std::thread::scope(|scope| {
        let symbolic = scope.spawn(move || {
            loop {
                // The numeric half returns every chunk it is done with; a new one is made only
                // while the pipeline fills up.
                let mut tasks = empty_rx.try_recv().unwrap_or_default();
                // The half that is ahead removes the stencils' repeats: this one when a chunk
                // is already waiting, else the numeric half. Removing them is about a fifth of
                // either half's time on igea-loop-1m, and which half is the slower one depends
                // on who does it (and on the mesh and the machine), so it is decided chunk by
                // chunk. Both forms give the same stencils, so the output does not depend on
                // the choice.
                let form = if waiting.load(Ordering::Relaxed) > 0 {
                    StencilForm::Unique
                } else {
                    StencilForm::Corners
                };
                let more = connectivity.fill(&mut tasks, CHUNK_SPLITS, form)?;
                waiting.fetch_add(1, Ordering::Relaxed);
                if full_tx.send(tasks).is_err() || !more {
                    return Ok::<(), Error>(());
                }
            }
        });
        for tasks in full_rx {
            waiting.fetch_sub(1, Ordering::Relaxed);
            placement.perform(&tasks);
            progress(placement.report.n_splits, total);
            // The symbolic half may have finished and dropped its receiver; the chunk is then
            // simply freed.
            let _ = empty_tx.send(tasks);
        }
        symbolic.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    })
}

/// [`replay`] on one thread: the two halves take turns, a chunk at a time.
fn alternate(
    placement: &mut Placement,
    connectivity: &mut Connectivity,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(), Error> {
    let total = placement.history.len();
    let mut tasks = Tasks::default();
    loop {
        let more = connectivity.fill(&mut tasks, CHUNK_SPLITS, StencilForm::Unique)?;
        placement.perform(&tasks);
        progress(placement.report.n_splits, total);
        if !more {
            return Ok(());
        }
    }
}

/// The numeric half of the replay: rest and deformed positions and each vertex's map, updated
/// by the fits the symbolic half lists.
struct Placement<'h> {
    history: &'h History,
    cond: Conditioning,
    /// Rest positions `P` and deformed positions `Q` at the current level (stale for vertices
    /// not yet split off).
    points: Vec<Point>,
    /// Each vertex's linear map `A_v`, the prior of the next fit centred on it.
    linear: Vec<Mat3>,
    /// Scratch: the rings of a coarse vertex; the de-duplicated stencil of a task.
    stencil: Vec<u32>,
    coarse_vertices: Vec<u32>,
    report: Report,
}

impl Placement<'_> {
    /// The priors of the coarse vertices. Each coarse vertex's map is its one-ring fit,
    /// regularised towards the fit of the smallest k-ring (k = 2..=[`MAX_PRIOR_RING`]) that
    /// spans all three directions, or, if none does, towards the whole coarse mesh's fit
    /// (itself regularised towards the identity only if the mesh is planar). Every one of
    /// these fits is exact for an affine deformation, and a k-ring inside a rigid piece gives
    /// that piece's motion exactly.
    fn fit_coarse_maps(&mut self, connectivity: &mut Connectivity) {
        let global_cond = Conditioning { tau: GLOBAL_TAU, floor: self.cond.floor };
        let global = fit_affine(&self.points, &self.coarse_vertices, &IDENTITY, &global_cond);
        self.count(&global);
        for ci in 0..self.coarse_vertices.len() {
            let v = self.coarse_vertices[ci] as usize;
            let prior = self.wide_prior(connectivity, v, &global.linear);
            self.stencil.clear();
            connectivity.stencil_into(v, &mut self.stencil);
            let fit = fit_affine(&self.points, &self.stencil, &prior, &self.cond);
            self.count(&fit);
            self.linear[v] = fit.linear;
        }
    }

    /// The fit of the smallest k-ring around `v` (2 <= k <= [`MAX_PRIOR_RING`]) whose stencil
    /// is well-conditioned, else of the widest, regularised towards `global`.
    fn wide_prior(&mut self, connectivity: &mut Connectivity, v: usize, global: &Mat3) -> Mat3 {
        self.stencil.clear();
        connectivity.stencil_into(v, &mut self.stencil);
        connectivity.mark_visited(&self.stencil);
        let mut layer = 1..self.stencil.len();
        let mut prior = *global;
        for _k in 2..=MAX_PRIOR_RING {
            layer = connectivity.grow_ring(&mut self.stencil, layer);
            let fit = fit_affine(&self.points, &self.stencil, global, &self.cond);
            prior = fit.linear;
            if fit.kind == FitKind::Determined || layer.is_empty() {
                break;
            }
        }
        prior
    }

    /// Performs the fits of `tasks` in order. A split's fit places `s` and `t` at their finer
    /// rest positions, `Q = A (p - p̄) + q̄`, and gives both its map; a refit re-places its
    /// centre at its own rest position.
    fn perform(&mut self, tasks: &Tasks) {
        let mut unique = std::mem::take(&mut self.stencil);
        for k in 0..tasks.len() {
            if k + PREFETCH_AHEAD < tasks.len() {
                self.prefetch(tasks.get(k + PREFETCH_AHEAD).1);
            }
            let (record, ids) = tasks.get(k);
            let stencil: &[u32] = match tasks.form() {
                StencilForm::Unique => ids,
                StencilForm::Corners => {
                    unique_into(ids, &mut unique);
                    &unique
                }
            };
            let centre = stencil[0] as usize;
            let fit = fit_affine(&self.points, stencil, &self.linear[centre], &self.cond);
            self.count(&fit);
            if record == NO_RECORD {
                self.linear[centre] = fit.linear;
                let [p, _] = self.points[centre];
                self.points[centre] = [p, fit.apply(p)];
            } else {
                let c = self.history.collapse(record as usize);
                let (s, t) = (c.kept as usize, c.removed as usize);
                self.points[s] = [c.kept_before, fit.apply(c.kept_before)];
                self.points[t] = [c.removed_position, fit.apply(c.removed_position)];
                self.linear[s] = fit.linear;
                self.linear[t] = fit.linear;
                self.report.n_splits += 1;
            }
        }
        self.stencil = unique;
    }

    /// Touches the points and the prior a coming fit will read, so that those cache misses
    /// overlap the current fit's arithmetic instead of following it. Reads only; the values are
    /// discarded.
    #[inline]
    fn prefetch(&self, stencil: &[u32]) {
        let mut sink = self.linear[stencil[0] as usize][0][0];
        for &v in stencil {
            sink += self.points[v as usize][0][0];
        }
        std::hint::black_box(sink);
    }

    fn count(&mut self, fit: &Fit) {
        self.report.n_fits += 1;
        match fit.kind {
            FitKind::Determined => {}
            FitKind::Regularized => self.report.n_regularized += 1,
            FitKind::Degenerate => self.report.n_degenerate += 1,
        }
    }
}
