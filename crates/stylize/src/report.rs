//! What a run reports: per iteration to the observer ([`IterationInfo`]) and at the end
//! ([`Report`], serialisable to JSON).

use serde::Serialize;

/// The state after one outer iteration, handed to the observer of [`crate::Stylizer::run`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IterationInfo {
    /// Outer iteration, from 1.
    pub iteration: usize,
    /// `max|U - U_prev| / max|U - V|` after this iteration's global step.
    pub reldv: f64,
    /// Total energy `E(U, R)` (normalised frame).
    pub energy: f64,
    /// Its ARAP part.
    pub energy_arap: f64,
    /// Its cubeness part.
    pub energy_cubeness: f64,
    /// Mean ADMM iterations per vertex in this local step.
    pub admm_iterations_mean: f64,
}

/// Wall-clock seconds by phase.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Timings {
    /// Building the operators and factoring the Laplacian ([`crate::Stylizer::new`]).
    pub precompute: f64,
    /// All local steps.
    pub local: f64,
    /// All global steps (right-hand side, solve, energy and convergence test).
    pub global: f64,
    /// The whole run including the precomputation.
    pub total: f64,
}

/// The outcome of a stylization. Energies are in the reference's normalised frame (largest
/// bounding-box side 1, mean at the origin), comparable with `shared/meshes/README.md`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Outer iterations run.
    pub iterations: usize,
    /// The last `reldV`.
    pub reldv: f64,
    /// Final energy `E(U, R)`.
    pub energy: f64,
    /// Its ARAP part.
    pub energy_arap: f64,
    /// Its cubeness part.
    pub energy_cubeness: f64,
    /// Mean ADMM iterations per vertex per local step, over the whole run.
    pub admm_iterations_mean: f64,
    /// Vertices whose ADMM hit the cap in the last local step.
    pub admm_not_converged: usize,
    /// Whether `reldV` fell below the tolerance (false: iteration cap or observer stop).
    pub converged: bool,
    /// Whether the observer asked to stop.
    pub stopped: bool,
    /// Outer iterations whose accelerated step was accepted (0 without acceleration).
    pub accelerated_steps: usize,
    /// Accelerated iterates that the safeguard rejected; each cost one extra local step.
    pub rejected_steps: usize,
    /// Vertices, faces and pinned vertices of the problem.
    pub vertices: usize,
    /// Faces.
    pub faces: usize,
    /// Pinned vertices (one per component without a handle, plus the handles).
    pub pinned: usize,
    /// Seconds by phase.
    pub seconds: Timings,
}

impl Report {
    /// What makes this result suspect, one sentence each; empty when nothing does. A run
    /// that hit `max_iterations` before `reldV` fell below its tolerance is not at its
    /// minimum, and a vertex whose last local step (ADMM) hit its cap kept its previous
    /// rotation, so its neighbourhood may be folded. A stop asked for by the observer is the
    /// caller's choice and is not reported.
    pub fn warnings(&self, params: &crate::Params) -> Vec<String> {
        let mut out = Vec::new();
        if !self.converged && !self.stopped {
            out.push(format!(
                "stylization did not converge: it stopped at max_iterations = {} with reldV {:.2e}, \
                 above reldv_tolerance = {:.1e}; raise max_iterations or use \
                 acceleration = {{ anderson = {{ m = 5 }} }}",
                self.iterations, self.reldv, params.reldv_tolerance
            ));
        }
        if self.admm_not_converged > 0 {
            out.push(format!(
                "{} of {} vertices' local steps did not converge in the last iteration \
                 (max_admm_iterations = {}); the result may be folded there",
                self.admm_not_converged, self.vertices, params.max_admm_iterations
            ));
        }
        out
    }
}
