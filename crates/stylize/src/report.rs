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
