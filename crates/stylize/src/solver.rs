//! The driver: precomputation ([`Stylizer::new`]) and the local-global iteration
//! ([`Stylizer::run`]), \[LJ19\] Algorithm 1.

use std::ops::ControlFlow;
use std::time::Instant;

use cubist_mesh::math::{add, scale, sub};
use cubist_mesh::{Components, Normalization, TriMesh, geometry};

use crate::anderson::Anderson;
use crate::energy;
use crate::global_step::{self, GlobalSolver};
use crate::local_step::{Admm, LocalProblem, VertexState, initial_states, local_step};
use crate::params::{ANDERSON_TIGHTENING, Acceleration, AdmmStart, Gauge, Handle, Params};
use crate::regions;
use crate::report::{IterationInfo, Report, Timings};
use crate::rigid;
use crate::stencil::Stencil;
use crate::target::{AnyTarget, Target};
use crate::{Error, Stylized};

/// Below this `max|U - U_prev|` (normalised frame, where coordinates are of order 1) an
/// update is round-off, about 1e4 ulps: the run has converged even when `reldV` is a ratio of
/// two round-off quantities (with `lambda = 0` the deformation itself is zero).
const ROUNDOFF_FLOOR: f64 = 1e-12;

/// Marks, in [`Stylizer`]'s `free_of`, a vertex of a component that has a handle (the
/// rotation momentum's marker for a vertex that does not turn, so `free_of` serves it as is).
const HELD: u32 = rigid::FIXED;

/// A connected component without a handle: one of its vertices is pinned only to fix its
/// translation (see [`Gauge`]).
#[derive(Debug, Clone, Copy)]
struct FreeComponent {
    /// The pinned vertex (internal index).
    pin: u32,
    /// `sum a_i` over the component's vertices (rest barycentric areas, normalised frame).
    area: f64,
    /// `sum a_i v_i / sum a_i`: the rest mean that [`Gauge::Centroid`] restores.
    rest_mean: [f64; 3],
}

/// A mesh prepared for stylization: normalised rest geometry, spokes-and-rims operators,
/// per-vertex weights and the factored pinned Laplacian. Build once, [`run`](Self::run) as often
/// as needed (for example warm-started from an upsampled result).
#[derive(Debug)]
pub struct Stylizer {
    normalization: Normalization,
    rest_mesh: TriMesh,
    normals: Vec<[f64; 3]>,
    kappa: Vec<f64>,
    target: AnyTarget,
    stencil: Stencil,
    global: GlobalSolver,
    pinned: Vec<u32>,
    /// The input positions of the vertices that end exactly at rest, written back bit for bit:
    /// the handles, and with [`Gauge::PinnedVertex`] the free components' pins.
    pinned_input: Vec<(u32, [f64; 3])>,
    /// The components without a handle, and for each internal vertex its index there (or
    /// [`HELD`]).
    free: Vec<FreeComponent>,
    free_of: Vec<u32>,
    /// Rest barycentric areas `a_i` (the weights of [`Gauge::Centroid`]'s mean).
    areas: Vec<f64>,
    gauge: Gauge,
    /// The input vertex at each internal position (see `new`).
    order: Vec<u32>,
    admm: Admm,
    rho0: f64,
    max_iterations: usize,
    reldv_tolerance: f64,
    acceleration: Acceleration,
    admm_start: AdmmStart,
    precompute_seconds: f64,
}

impl Stylizer {
    /// Precomputes everything that depends only on the rest mesh and the parameters.
    ///
    /// # Errors
    /// Invalid parameters, a mesh without faces, unreferenced vertices or degenerate faces
    /// (run `cubist_mesh::clean` first), handles out of range, a Laplacian that cannot be
    /// factored, or non-finite rest quantities.
    pub fn new(mesh: &TriMesh, params: &Params) -> Result<Self, Error> {
        let start = Instant::now();
        params.validate()?;
        let n = mesh.n_vertices();
        if mesh.n_faces() == 0 {
            return Err(Error::EmptyMesh);
        }
        check_referenced(mesh)?;
        check_nondegenerate(mesh)?;
        if let Some(map) = &params.lambda_map
            && map.len() != n
        {
            return Err(Error::LengthMismatch { what: "lambda_map", expected: n, got: map.len() });
        }

        let normalization = Normalization::reference(mesh.positions());
        // Internally the vertices are renumbered along a space-filling curve, so that the
        // one-ring gathers of the local step, the right-hand side and the energy read nearby
        // memory whatever the file's numbering (bumpy.obj's puts neighbours thousands apart):
        // 70.5-70.8 against 73.5-75.7 ms per iteration on igea.ply, within the noise on
        // bumpy.obj. Everything per vertex below is in this internal order; `run` converts on
        // the way in and out, and reported vertex indices are the input's.
        let order = geometry::spatial_order(mesh.positions());
        let mut internal_of = vec![0u32; n];
        for (k, &v) in order.iter().enumerate() {
            internal_of[v as usize] = k as u32;
        }
        let rest: Vec<[f64; 3]> =
            order.iter().map(|&v| normalization.apply(mesh.positions()[v as usize])).collect();
        let faces: Vec<[u32; 3]> = mesh.faces().iter().map(|f| f.map(|v| internal_of[v as usize])).collect();
        let rest_mesh =
            TriMesh::new(rest, faces).map_err(|_| Error::NonFinite { stage: "rest geometry", vertex: 0 })?;
        let normals = geometry::vertex_normals(&rest_mesh);
        let areas = geometry::barycentric_areas(&rest_mesh);

        if let Some(labels) = &params.labels
            && labels.len() != n
        {
            return Err(Error::LengthMismatch { what: "labels", expected: n, got: labels.len() });
        }

        // Per-vertex lambda and frame (the painted map or the global values, then the regions),
        // and the target polyhedron in those frames.
        let controls = regions::vertex_controls(mesh, params);
        let kappa: Vec<f64> =
            order.iter().zip(&areas).map(|(&v, a)| controls.lambda[v as usize] * a).collect();
        let target = AnyTarget::new(&params.target, controls.frames.permuted(&order), params.axis_weights)?;

        let stencil = Stencil::new(&rest_mesh, params.nonnegative_weights, params.global_system);
        if let Some(e) = stencil.p.iter().chain(&stencil.g).position(|v| !v.iter().all(|x| x.is_finite())) {
            return Err(Error::NonFinite {
                stage: "rest geometry",
                vertex: order[stencil.cols[e % stencil.cols.len()] as usize] as usize,
            });
        }

        let pins = resolve_pins(mesh, &params.handles)?;
        let (free, free_of) = free_components(&pins, &order, &internal_of, rest_mesh.positions(), &areas);
        let pinned = pins.pinned;
        let at_rest: Vec<u32> = match params.gauge {
            Gauge::PinnedVertex => pinned.clone(),
            Gauge::Centroid => pinned
                .iter()
                .copied()
                .filter(|p| free_of[internal_of[*p as usize] as usize] == HELD)
                .collect(),
        };
        let mut pinned_internal: Vec<u32> = pinned.iter().map(|&p| internal_of[p as usize]).collect();
        pinned_internal.sort_unstable();
        let global = GlobalSolver::new(&stencil, rest_mesh.positions(), &pinned_internal)?;

        let tightening = match params.acceleration {
            Acceleration::None => 1.0,
            Acceleration::Anderson { .. } => ANDERSON_TIGHTENING,
        };
        let admm = Admm {
            abstol: params.abstol / tightening,
            reltol: params.reltol / tightening,
            mu: params.mu,
            tau: params.tau,
            max_iterations: params.max_admm_iterations,
            monotone: params.monotone,
        };
        let precompute_seconds = start.elapsed().as_secs_f64();
        log::debug!(
            "stylize precompute: {n} vertices, {} pinned, factor {} nonzeros, {precompute_seconds:.3} s",
            pinned.len(),
            global.factor_len()
        );
        Ok(Self {
            normalization,
            rest_mesh,
            normals,
            kappa,
            target,
            stencil,
            global,
            pinned_input: at_rest.iter().map(|&p| (p, mesh.positions()[p as usize])).collect(),
            pinned,
            free,
            free_of,
            areas,
            gauge: params.gauge,
            order,
            admm,
            rho0: params.rho0,
            max_iterations: params.max_iterations,
            reldv_tolerance: params.reldv_tolerance,
            acceleration: params.acceleration,
            admm_start: params.admm_start,
            precompute_seconds,
        })
    }

    /// Number of vertices.
    pub fn n_vertices(&self) -> usize {
        self.rest_mesh.n_vertices()
    }

    /// The pinned vertices, sorted: the handles and one vertex per component without one.
    pub fn pinned(&self) -> &[u32] {
        &self.pinned
    }

    /// The reference normalisation used on the way in (and inverted on the way out).
    pub fn normalization(&self) -> Normalization {
        self.normalization
    }

    /// The rest mesh in the normalised frame.
    pub fn rest_mesh(&self) -> &TriMesh {
        &self.rest_mesh
    }

    /// Runs the local-global iteration from `initial` (positions in the input's frame, e.g. an
    /// upsampled result) or from the rest shape. `observer` sees every outer iteration and may
    /// stop the run by returning `ControlFlow::Break(())`; the result so far is returned.
    ///
    /// # Errors
    /// A wrong-length or non-finite `initial`, or a non-finite value during the iteration.
    pub fn run(
        &self,
        initial: Option<&[[f64; 3]]>,
        observer: &mut dyn FnMut(&IterationInfo) -> ControlFlow<()>,
    ) -> Result<Stylized, Error> {
        // One dispatch per run: each arm is the local-global loop monomorphised for its
        // target, so the cube's inner loop has no branch on the target.
        match &self.target {
            AnyTarget::Cube(t) => self.iterate(t, initial, observer),
            AnyTarget::Tight4(t) => self.iterate(t, initial, observer),
            AnyTarget::Tight6(t) => self.iterate(t, initial, observer),
            AnyTarget::Tight10(t) => self.iterate(t, initial, observer),
            AnyTarget::General(t) => self.iterate(t, initial, observer),
        }
    }

    /// [`Stylizer::run`] for one concrete target (\[LJ19\] Algorithm 1).
    /// The local-global iteration [LJ19, section 4]: each outer iteration is one [`Self::step`];
    /// with acceleration an [`Accelerator`] extrapolates between steps and takes an
    /// extrapolation back when it raised the energy; [`Self::converged`] is the stopping rule.
    fn iterate<T: Target>(
        &self,
        target: &T,
        initial: Option<&[[f64; 3]]>,
        observer: &mut dyn FnMut(&IterationInfo) -> ControlFlow<()>,
    ) -> Result<Stylized, Error> {
        let start = Instant::now();
        let n = self.n_vertices();
        let mut u = self.start_positions(initial)?;
        let problem = LocalProblem {
            stencil: &self.stencil,
            normals: &self.normals,
            kappa: &self.kappa,
            target,
            admm: self.admm,
        };
        let mut it = Iterate {
            states: initial_states(&problem, self.rho0, self.admm_start, &self.order),
            rotations: vec![crate::rotation::IDENTITY; n],
            b: vec![[0.0; 3]; n],
            u_prev: u.clone(),
            scratch: self.global.scratch(),
            timings: Timings { precompute: self.precompute_seconds, ..Timings::default() },
        };
        let mut accelerator = match self.acceleration {
            Acceleration::None => None,
            Acceleration::Anderson { m } => Some(Accelerator::new(m, &u, &it.states)),
        };
        let mut report = Report {
            iterations: 0,
            reldv: f64::INFINITY,
            energy: f64::NAN,
            energy_arap: f64::NAN,
            energy_cubeness: f64::NAN,
            admm_iterations_mean: 0.0,
            admm_not_converged: 0,
            converged: false,
            stopped: false,
            accelerated_steps: 0,
            rejected_steps: 0,
            vertices: n,
            faces: self.rest_mesh.n_faces(),
            pinned: self.pinned.len(),
            seconds: Timings::default(),
        };
        let mut admm_total = 0u64;
        let mut last_energy = f64::INFINITY;
        for iteration in 1..=self.max_iterations {
            let step =
                self.step(&problem, &mut it, &mut u, &mut accelerator, last_energy, &mut report, iteration)?;
            let info = step.info;
            admm_total += step.admm_iterations;
            last_energy = info.energy;
            report.iterations = iteration;
            report.reldv = info.reldv;
            report.energy = info.energy;
            report.energy_arap = info.energy_arap;
            report.energy_cubeness = info.energy_cubeness;
            report.converged = self.converged(&step);
            if observer(&info).is_break() {
                report.stopped = !report.converged;
                break;
            }
            if report.converged {
                break;
            }
            if let Some(acc) = accelerator.as_mut() {
                let t = Instant::now();
                acc.extrapolate(&self.free_of, self.free.iter().map(|c| c.pin), &it.u_prev, &mut u);
                it.timings.global += t.elapsed().as_secs_f64();
            }
        }
        report.admm_iterations_mean = admm_total as f64 / (n as f64 * report.iterations.max(1) as f64);
        report.admm_not_converged = it.states.iter().filter(|s| !s.converged).count();
        it.timings.total = it.timings.precompute + start.elapsed().as_secs_f64();
        report.seconds = it.timings;
        Ok(Stylized { positions: self.output_positions(u), report })
    }

    /// The iteration's start in the solver's frame: the rest shape, or `initial` (input order)
    /// normalised, each free component moved so its pin is at rest.
    fn start_positions(&self, initial: Option<&[[f64; 3]]>) -> Result<Vec<[f64; 3]>, Error> {
        let n = self.n_vertices();
        let rest = self.rest_mesh.positions();
        let Some(p) = initial else { return Ok(rest.to_vec()) };
        if p.len() != n {
            return Err(Error::LengthMismatch { what: "initial positions", expected: n, got: p.len() });
        }
        if let Some(vi) = p.iter().position(|q| !q.iter().all(|x| x.is_finite())) {
            return Err(Error::NonFinite { stage: "initial positions", vertex: vi });
        }
        let mut u: Vec<[f64; 3]> =
            self.order.iter().map(|&v| self.normalization.apply(p[v as usize])).collect();
        // The energy ignores a free component's translation and the global step puts its
        // pin back at rest, so start there: the first `reldV` then measures a change of
        // shape, not the start's gauge (a centroid-gauge result warm-starts as itself).
        let to_rest: Vec<[f64; 3]> =
            self.free.iter().map(|c| sub(rest[c.pin as usize], u[c.pin as usize])).collect();
        self.translate_free(&mut u, &to_rest);
        Ok(u)
    }

    /// One outer iteration from `u`: the local step (rotations fitted to `u`), the
    /// accelerator's safeguard on an extrapolated `u`, and the global step, leaving the new
    /// positions in `u` and the old in `it.u_prev`.
    #[allow(clippy::too_many_arguments)]
    fn step<T: Target>(
        &self,
        problem: &LocalProblem<'_, T>,
        it: &mut Iterate<T::Split>,
        u: &mut Vec<[f64; 3]>,
        accelerator: &mut Option<Accelerator<T::Split>>,
        last_energy: f64,
        report: &mut Report,
        iteration: usize,
    ) -> Result<Step, Error> {
        let t = Instant::now();
        if let Some(acc) = accelerator.as_mut() {
            acc.backup.copy_from_slice(&it.states);
        }
        let mut sums = local_step(problem, u, &mut it.states, &mut it.rotations);
        it.timings.local += t.elapsed().as_secs_f64();

        let t = Instant::now();
        global_step::rhs(&self.stencil, &it.rotations, &mut it.b);
        if let Some(acc) = accelerator.as_mut().filter(|a| a.extrapolated) {
            // Safeguard: keep the extrapolated iterate only if its energy (with the rotations
            // just fitted to it) is not above the last plain energy.
            let trial = energy::arap_energy(&self.stencil, u, &it.rotations) + sums.cubeness;
            if trial <= last_energy {
                report.accelerated_steps += 1;
            } else {
                report.rejected_steps += 1;
                acc.reject(u, &mut it.states);
                it.timings.global += t.elapsed().as_secs_f64();
                let t = Instant::now();
                sums = local_step(problem, u, &mut it.states, &mut it.rotations);
                it.timings.local += t.elapsed().as_secs_f64();
                global_step::rhs(&self.stencil, &it.rotations, &mut it.b);
            }
        }
        std::mem::swap(u, &mut it.u_prev);
        self.global.solve(&it.b, &mut it.scratch, u);
        let energy_arap = if self.stencil.consistent {
            energy::arap_energy_solved(&self.stencil, u, &it.b, self.global.pinned_rows())
        } else {
            energy::arap_energy(&self.stencil, u, &it.rotations)
        };
        it.timings.global += t.elapsed().as_secs_f64();
        let energy = energy_arap + sums.cubeness;
        if !energy.is_finite() {
            return Err(Error::NonFinite { stage: "global step", vertex: 0 });
        }
        // A non-finite vertex is named in the input's numbering.
        let (reldv, max_change) =
            relative_change(u, &it.u_prev, self.rest_mesh.positions()).map_err(|e| match e {
                Error::NonFinite { stage, vertex } => {
                    Error::NonFinite { stage, vertex: self.order[vertex] as usize }
                }
                e => e,
            })?;
        let info = IterationInfo {
            iteration,
            reldv,
            energy,
            energy_arap,
            energy_cubeness: sums.cubeness,
            admm_iterations_mean: sums.admm_iterations as f64 / self.n_vertices() as f64,
        };
        Ok(Step { info, admm_iterations: sums.admm_iterations, max_change })
    }

    /// The stopping rule: `reldV` below the tolerance, or a step too small to be told from
    /// round-off.
    fn converged(&self, step: &Step) -> bool {
        step.info.reldv < self.reldv_tolerance || step.max_change <= ROUNDOFF_FLOOR
    }

    /// The result in the input's frame and order: the centroid gauge applied, the solver's
    /// normalisation undone, pinned input vertices put back.
    fn output_positions(&self, mut u: Vec<[f64; 3]>) -> Vec<[f64; 3]> {
        if self.gauge == Gauge::Centroid {
            let to_mean: Vec<[f64; 3]> =
                self.free_means(&u).iter().zip(&self.free).map(|(m, c)| sub(c.rest_mean, *m)).collect();
            self.translate_free(&mut u, &to_mean);
        }
        let mut positions = vec![[0.0; 3]; self.n_vertices()];
        for (&v, &q) in self.order.iter().zip(&u) {
            positions[v as usize] = self.normalization.invert(q);
        }
        for &(p, pos) in &self.pinned_input {
            positions[p as usize] = pos;
        }
        positions
    }
}

impl Stylizer {
    /// Adds `offsets[c]` to every vertex of free component `c` (internal order).
    fn translate_free(&self, u: &mut [[f64; 3]], offsets: &[[f64; 3]]) {
        for (q, &c) in u.iter_mut().zip(&self.free_of) {
            if c != HELD {
                *q = add(*q, offsets[c as usize]);
            }
        }
    }

    /// `sum a_i u_i / sum a_i` over each free component, summed in internal vertex order (so
    /// the same bits at any thread count).
    fn free_means(&self, u: &[[f64; 3]]) -> Vec<[f64; 3]> {
        let mut sums = vec![[0.0; 3]; self.free.len()];
        for ((q, &c), &a) in u.iter().zip(&self.free_of).zip(&self.areas) {
            if c != HELD {
                sums[c as usize] = add(sums[c as usize], scale(*q, a));
            }
        }
        sums.iter().zip(&self.free).map(|(s, c)| s.map(|x| x / c.area)).collect()
    }
}

/// The free components of `pins` with their rest means, and for each internal vertex its
/// index among them or [`HELD`].
fn free_components(
    pins: &Pins,
    order: &[u32],
    internal_of: &[u32],
    rest: &[[f64; 3]],
    areas: &[f64],
) -> (Vec<FreeComponent>, Vec<u32>) {
    let mut index_of = vec![HELD; pins.components.count];
    let mut free: Vec<FreeComponent> = pins
        .free
        .iter()
        .enumerate()
        .map(|(fi, &(c, p))| {
            index_of[c as usize] = fi as u32;
            FreeComponent { pin: internal_of[p as usize], area: 0.0, rest_mean: [0.0; 3] }
        })
        .collect();
    let free_of: Vec<u32> = order
        .iter()
        .map(|&v| pins.components.vertex_component[v as usize].map_or(HELD, |c| index_of[c as usize]))
        .collect();
    for ((&c, p), &a) in free_of.iter().zip(rest).zip(areas) {
        if c != HELD {
            let f = &mut free[c as usize];
            f.area += a;
            f.rest_mean = add(f.rest_mean, scale(*p, a));
        }
    }
    for f in &mut free {
        // Faces are non-degenerate (checked), so every component has a positive area.
        f.rest_mean = f.rest_mean.map(|x| x / f.area);
    }
    (free, free_of)
}

/// `(max|U - U_prev| / max|U - V|, max|U - U_prev|)`, infinity norms over all coordinates;
/// errors on a non-finite coordinate.
fn relative_change(u: &[[f64; 3]], u_prev: &[[f64; 3]], rest: &[[f64; 3]]) -> Result<(f64, f64), Error> {
    let mut num = 0.0f64;
    let mut den = 0.0f64;
    for (vi, ((a, b), v)) in u.iter().zip(u_prev).zip(rest).enumerate() {
        for k in 0..3 {
            if !a[k].is_finite() {
                return Err(Error::NonFinite { stage: "global step", vertex: vi });
            }
            num = num.max((a[k] - b[k]).abs());
            den = den.max((a[k] - v[k]).abs());
        }
    }
    let rel = if den > 0.0 {
        num / den
    } else if num == 0.0 {
        0.0
    } else {
        f64::INFINITY
    };
    Ok((rel, num))
}

fn check_referenced(mesh: &TriMesh) -> Result<(), Error> {
    let mut used = vec![false; mesh.n_vertices()];
    for f in mesh.faces() {
        for &v in f {
            used[v as usize] = true;
        }
    }
    let count = used.iter().filter(|&&u| !u).count();
    match used.iter().position(|&u| !u) {
        Some(vertex) => Err(Error::UnreferencedVertex { vertex, count }),
        None => Ok(()),
    }
}

fn check_nondegenerate(mesh: &TriMesh) -> Result<(), Error> {
    let bad: Vec<usize> = (0..mesh.n_faces()).filter(|&fi| geometry::is_degenerate(mesh, fi)).collect();
    match bad.first() {
        Some(&face) => Err(Error::DegenerateFace { face, count: bad.len() }),
        None => Ok(()),
    }
}

/// What [`resolve_pins`] found.
struct Pins {
    /// Every pinned vertex (input indices), sorted.
    pinned: Vec<u32>,
    /// `(component, pinned vertex)` for each component without a handle.
    free: Vec<(u32, u32)>,
    components: Components,
}

/// The user's handles as vertex indices, plus, for every connected component without a
/// handle, the first corner of its first face (the reference pins the first corner of face 0,
/// which is component 0's choice here).
fn resolve_pins(mesh: &TriMesh, handles: &[Handle]) -> Result<Pins, Error> {
    let n = mesh.n_vertices();
    let mut pinned = Vec::with_capacity(handles.len() + 1);
    for (hi, h) in handles.iter().enumerate() {
        let vi = match *h {
            Handle::Vertex(vi) => {
                if vi >= n {
                    return Err(Error::HandleOutOfRange { handle: hi, vertex: vi, n_vertices: n });
                }
                vi
            }
            Handle::Nearest { nearest } => {
                if !nearest.iter().all(|x| x.is_finite()) {
                    return Err(Error::InvalidParam {
                        name: "handles.nearest",
                        reason: format!("must be finite, got {nearest:?}"),
                    });
                }
                let d2 = |p: &[f64; 3]| (0..3).map(|k| (p[k] - nearest[k]).powi(2)).sum::<f64>();
                let mut best = 0;
                for (vi, p) in mesh.positions().iter().enumerate() {
                    if d2(p) < d2(&mesh.positions()[best]) {
                        best = vi;
                    }
                }
                best
            }
        };
        pinned.push(vi as u32);
    }
    let comps = Components::new(mesh);
    let mut has_pin = vec![false; comps.count];
    for &p in &pinned {
        if let Some(c) = comps.vertex_component[p as usize] {
            has_pin[c as usize] = true;
        }
    }
    let mut free = Vec::new();
    for (fi, f) in mesh.faces().iter().enumerate() {
        let c = comps.face_component[fi] as usize;
        if !has_pin[c] {
            has_pin[c] = true;
            pinned.push(f[0]);
            free.push((c as u32, f[0]));
        }
    }
    pinned.sort_unstable();
    pinned.dedup();
    Ok(Pins { pinned, free, components: comps })
}

/// What one outer iteration did.
struct Step {
    info: IterationInfo,
    /// ADMM iterations summed over the vertices.
    admm_iterations: u64,
    /// The largest move of a vertex.
    max_change: f64,
}

/// The iteration's working buffers.
struct Iterate<Z> {
    states: Vec<VertexState<Z>>,
    rotations: Vec<crate::rotation::Mat3>,
    /// The global step's right-hand side.
    b: Vec<[f64; 3]>,
    /// The positions before the last global step.
    u_prev: Vec<[f64; 3]>,
    scratch: global_step::GlobalScratch,
    timings: Timings,
}

/// Anderson acceleration with its safeguard: the plain image `G(x_k)` of the last iteration
/// and the ADMM states before the local step, to fall back to when an extrapolated iterate
/// raises the energy.
struct Accelerator<Z> {
    anderson: Anderson,
    plain: Vec<[f64; 3]>,
    backup: Vec<VertexState<Z>>,
    /// Whether the current iterate is extrapolated (and so on trial in the next step).
    extrapolated: bool,
}

impl<Z: Copy> Accelerator<Z> {
    fn new(m: usize, u: &[[f64; 3]], states: &[VertexState<Z>]) -> Self {
        Self {
            anderson: Anderson::new(m, 3 * u.len()),
            plain: u.to_vec(),
            backup: states.to_vec(),
            extrapolated: false,
        }
    }

    /// Replaces `u = G(x_k)` by the extrapolated iterate (`x_k` is `u_prev`); the free
    /// components also turn about their pins as in the last step (see `rigid`).
    fn extrapolate(
        &mut self,
        free_of: &[u32],
        pins: impl Iterator<Item = u32>,
        u_prev: &[[f64; 3]],
        u: &mut [[f64; 3]],
    ) {
        self.plain.copy_from_slice(u);
        self.extrapolated = self.anderson.extrapolate(u_prev, &self.plain, u);
        self.extrapolated |= rigid::turn_like_last_step(free_of, pins, u_prev, &self.plain, u);
    }

    /// Takes the extrapolation back: the plain iterate and the ADMM states it started from.
    fn reject(&mut self, u: &mut [[f64; 3]], states: &mut [VertexState<Z>]) {
        u.copy_from_slice(&self.plain);
        states.copy_from_slice(&self.backup);
        self.anderson.reset();
        self.extrapolated = false;
    }
}
