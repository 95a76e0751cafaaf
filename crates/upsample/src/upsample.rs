//! The driver: validate, set up the coarsest level, undo the collapses last to first as vertex
//! splits placed by fitted affine maps (algorithms.md section 3).

use cubist_mesh::geometry::Aabb;
use cubist_mesh::{History, TriMesh};

use crate::adjacency::FaceLists;
use crate::fit::{Conditioning, Fit, FitKind, IDENTITY, Mat3, Point, fit_affine};
use crate::{Error, Params, TransformUpdate};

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

/// How many records ahead [`Replay::prefetch`] touches: far enough for the misses to land
/// before the split needs them, near enough that the lines are still cached (on igea-loop-1m
/// it cut the CPU time by about 45 %; 1 and 4 did less).
const PREFETCH_AHEAD: usize = 2;

/// The progress callback is called every this many splits (and once at the end).
const PROGRESS_EVERY: usize = 1 << 14;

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
    /// Affine fits solved (coarse setup, splits and, with [`TransformUpdate::Refit`], refits).
    pub n_fits: usize,
    /// Fits in which at least one thin direction was regularised towards the prior.
    pub n_regularized: usize,
    /// Fits whose stencil was a point (to [`FLOOR_REL`]): the prior's linear part was used.
    pub n_degenerate: usize,
    /// Full-resolution stylization iterations run by the refinement.
    pub refine_iterations: usize,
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
/// total)` is called every few thousand splits.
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
    history.validate()?;
    let mut replay = Replay::coarsest(history, coarse_rest, coarse_deformed, params)?;
    replay.fit_coarse_maps();
    let total = history.len();
    for (done, i) in (0..total).rev().enumerate() {
        if i >= PREFETCH_AHEAD {
            replay.prefetch(i - PREFETCH_AHEAD);
        }
        replay.split(i)?;
        if done % PROGRESS_EVERY == 0 {
            progress(done, total);
        }
    }
    progress(total, total);
    replay.report.n_splits = total;
    let mut positions: Vec<[f64; 3]> = replay.points.iter().map(|p| p.deformed).collect();
    let mut report = replay.report;
    if params.refine_iterations > 0 {
        let rest: Vec<[f64; 3]> = replay.points.iter().map(|p| p.rest).collect();
        // Rest positions come from the records and the validated coarse mesh, faces from the
        // validated history, so the full rest mesh is valid; a corrupt record is still reported.
        let full_rest = TriMesh::new(rest, replay.faces.clone())
            .map_err(|_| Error::Inconsistent { collapse: 0, what: "the full rest mesh is invalid" })?;
        let stylize = cubist_stylize::Params {
            max_iterations: params.refine_iterations,
            ..params.refine_stylize.clone()
        };
        let refined = cubist_stylize::Stylizer::new(&full_rest, &stylize)?
            .run(Some(&positions), &mut |_| std::ops::ControlFlow::Continue(()))?;
        report.refine_iterations = refined.report.iterations;
        positions = refined.positions;
    }
    Ok(Upsampled { positions, faces: replay.faces, report })
}

/// One level of the replay in full numbering, with everything the splits update in place.
struct Replay<'h> {
    history: &'h History,
    transform: TransformUpdate,
    cond: Conditioning,
    /// Rest positions `P` and deformed positions `Q` at the current level (stale for vertices
    /// not yet split off).
    points: Vec<Point>,
    faces: Vec<[u32; 3]>,
    alive: Vec<bool>,
    lists: FaceLists,
    /// Each vertex's linear map `A_v`, the prior of the next fit centred on it.
    linear: Vec<Mat3>,
    /// Visit stamps for collecting stencils without a set: `mark[v] == epoch` means visited.
    mark: Vec<u32>,
    epoch: u32,
    /// Scratch: the current stencil, centre first.
    stencil: Vec<u32>,
    /// Scratch: the vertices to refit after a split.
    ring: Vec<u32>,
    coarse_vertices: Vec<u32>,
    report: Report,
}

impl<'h> Replay<'h> {
    /// The coarsest level: inputs checked and scattered into full numbering.
    fn coarsest(
        history: &'h History,
        coarse_rest: &TriMesh,
        coarse_deformed: &[[f64; 3]],
        params: &Params,
    ) -> Result<Self, Error> {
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
        let (nv, nf) = (history.n_full_vertices(), history.n_full_faces());
        let mut points = vec![Point::default(); nv];
        let mut alive = vec![false; nv];
        for (ci, &v) in cv.iter().enumerate() {
            points[v as usize] = Point { rest: coarse_rest.positions()[ci], deformed: coarse_deformed[ci] };
            alive[v as usize] = true;
        }
        let mut faces = vec![[0u32; 3]; nf];
        for (ci, &f) in cf.iter().enumerate() {
            faces[f as usize] = coarse_rest.faces()[ci].map(|c| cv[c as usize]);
        }
        let coarse_faces: Vec<[u32; 3]> = cf.iter().map(|&f| faces[f as usize]).collect();
        let mut lists = FaceLists::for_replay(history, &coarse_faces)?;
        for &f in &cf {
            for c in faces[f as usize] {
                // The dry run counted exactly these corners.
                let pushed = lists.push(c as usize, f);
                debug_assert!(pushed, "coarse face fits its dry-run capacity");
            }
        }
        let diagonal = Aabb::of(coarse_rest.positions()).map_or(0.0, |b| b.diagonal());
        let floor = (FLOOR_REL * diagonal).powi(2).max(f64::MIN_POSITIVE);
        // Points, maps, visit stamps, alive flags and the output positions per vertex; faces.
        let working_bytes = nv * (48 + 72 + 4 + 1 + 24) + nf * 12 + lists.heap_bytes();
        let report = Report { working_bytes, ..Report::default() };
        Ok(Self {
            history,
            transform: params.transform,
            cond: Conditioning { tau: params.regularization, floor },
            points,
            faces,
            alive,
            lists,
            linear: vec![IDENTITY; nv],
            mark: vec![0; nv],
            epoch: 0,
            stencil: Vec::with_capacity(64),
            ring: Vec::with_capacity(64),
            coarse_vertices: cv,
            report,
        })
    }

    /// The priors of the coarse vertices. Each coarse vertex's map is its one-ring fit,
    /// regularised towards the fit of the smallest k-ring (k = 2..=[`MAX_PRIOR_RING`]) that
    /// spans all three directions, or, if none does, towards the whole coarse mesh's fit
    /// (itself regularised towards the identity only if the mesh is planar). Every one of
    /// these fits is exact for an affine deformation, and a k-ring inside a rigid piece gives
    /// that piece's motion exactly.
    fn fit_coarse_maps(&mut self) {
        let global_cond = Conditioning { tau: GLOBAL_TAU, floor: self.cond.floor };
        let global = fit_affine(&self.points, &self.coarse_vertices, &IDENTITY, &global_cond);
        self.count(&global);
        for ci in 0..self.coarse_vertices.len() {
            let v = self.coarse_vertices[ci] as usize;
            let prior = self.wide_prior(v, &global.linear);
            self.gather_stencil(v);
            let fit = fit_affine(&self.points, &self.stencil, &prior, &self.cond);
            self.count(&fit);
            self.linear[v] = fit.linear;
        }
    }

    /// The fit of the smallest k-ring around `v` (2 <= k <= [`MAX_PRIOR_RING`]) whose stencil
    /// is well-conditioned, else of the widest, regularised towards `global`.
    fn wide_prior(&mut self, v: usize, global: &Mat3) -> Mat3 {
        self.gather_stencil(v);
        self.next_epoch();
        for &u in &self.stencil {
            self.mark[u as usize] = self.epoch;
        }
        let mut layer = 1..self.stencil.len();
        let mut prior = *global;
        for _k in 2..=MAX_PRIOR_RING {
            let before = self.stencil.len();
            for j in layer.clone() {
                let u = self.stencil[j] as usize;
                for &f in self.lists.faces_of(u) {
                    for c in self.faces[f as usize] {
                        if self.mark[c as usize] != self.epoch {
                            self.mark[c as usize] = self.epoch;
                            self.stencil.push(c);
                        }
                    }
                }
            }
            layer = before..self.stencil.len();
            let fit = fit_affine(&self.points, &self.stencil, global, &self.cond);
            prior = fit.linear;
            if fit.kind == FitKind::Determined || layer.is_empty() {
                break;
            }
        }
        prior
    }

    /// Undoes collapse `i`: fit on `s`'s coarser stencil, restore the connectivity, place `s`
    /// and `t` at their finer rest positions.
    fn split(&mut self, i: usize) -> Result<(), Error> {
        let history = self.history;
        let c = history.collapse(i);
        let (s, t) = (c.kept as usize, c.removed as usize);
        if !self.alive[s] || self.alive[t] {
            return Err(Error::Inconsistent {
                collapse: i,
                what: "kept vertex missing or removed vertex present",
            });
        }
        self.gather_stencil(s);
        let fit = fit_affine(&self.points, &self.stencil, &self.linear[s], &self.cond);
        self.count(&fit);

        let inconsistent = |what| Error::Inconsistent { collapse: i, what };
        for &corner in history.renamed_corners(i) {
            let (f, k) = (corner as usize / 3, corner as usize % 3);
            if self.faces[f][k] as usize != s || !self.lists.remove(s, f as u32) {
                return Err(inconsistent("a renamed corner does not hold the kept vertex"));
            }
            self.faces[f][k] = t as u32;
            if !self.lists.push(t, f as u32) {
                return Err(inconsistent("more faces at the removed vertex than the record allows"));
            }
        }
        self.alive[t] = true;
        for r in history.removed_faces(i) {
            if !r.corners.contains(&c.kept) || !r.corners.contains(&c.removed) {
                return Err(inconsistent("a removed face does not contain the collapsed edge"));
            }
            self.faces[r.face as usize] = r.corners;
            for &v in &r.corners {
                if !self.alive[v as usize] || !self.lists.push(v as usize, r.face) {
                    return Err(inconsistent("a removed face names a vertex absent at this level"));
                }
            }
        }
        self.points[s] = Point { rest: c.kept_before, deformed: fit.apply(c.kept_before) };
        self.points[t] = Point { rest: c.removed_position, deformed: fit.apply(c.removed_position) };
        self.linear[s] = fit.linear;
        self.linear[t] = fit.linear;
        if self.transform == TransformUpdate::Refit {
            self.refit_neighbours(s, t);
        }
        Ok(())
    }

    /// [`TransformUpdate::Refit`]: every vertex of the new one-rings of `s` and `t` refits its
    /// map on its own stencil (in the order collected, each seeing the ones before it) and is
    /// re-placed with it.
    fn refit_neighbours(&mut self, s: usize, t: usize) {
        self.next_epoch();
        self.ring.clear();
        self.mark[s] = self.epoch;
        self.mark[t] = self.epoch;
        for centre in [s, t] {
            for &f in self.lists.faces_of(centre) {
                for v in self.faces[f as usize] {
                    if self.mark[v as usize] != self.epoch {
                        self.mark[v as usize] = self.epoch;
                        self.ring.push(v);
                    }
                }
            }
        }
        for j in 0..self.ring.len() {
            let v = self.ring[j] as usize;
            self.gather_stencil(v);
            let fit = fit_affine(&self.points, &self.stencil, &self.linear[v], &self.cond);
            self.count(&fit);
            self.linear[v] = fit.linear;
            self.points[v].deformed = fit.apply(self.points[v].rest);
        }
    }

    /// Touches what the split of record `i` will read first (its kept vertex's face list, map
    /// and point, the faces it renames), so that those cache misses overlap the current split's
    /// arithmetic instead of following it. Reads only; the values are discarded.
    #[inline]
    fn prefetch(&self, i: usize) {
        let c = self.history.collapse(i);
        let s = c.kept as usize;
        let mut sink = self.linear[s][0][0] + self.points[s].rest[0];
        if let Some(&f) = self.lists.faces_of(s).first() {
            sink += f as f64;
        }
        for &corner in self.history.renamed_corners(i) {
            sink += self.faces[corner as usize / 3][0] as f64;
        }
        for r in self.history.removed_faces(i) {
            for v in r.corners {
                sink += self.points[v as usize].deformed[0];
            }
        }
        std::hint::black_box(sink);
    }

    /// `stencil` <- `v` and its one-ring at the current level, `v` first. Duplicates are found
    /// by a scan of the stencil itself: a one-ring holds a handful of vertices, and the scan
    /// saves a random access to a full-size visit array per corner.
    fn gather_stencil(&mut self, v: usize) {
        self.stencil.clear();
        self.stencil.push(v as u32);
        for &f in self.lists.faces_of(v) {
            for c in self.faces[f as usize] {
                if !self.stencil.contains(&c) {
                    self.stencil.push(c);
                }
            }
        }
    }

    fn next_epoch(&mut self) {
        if self.epoch == u32::MAX {
            self.mark.fill(0);
            self.epoch = 0;
        }
        self.epoch += 1;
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
