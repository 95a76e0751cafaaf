//! Anderson acceleration (type II) of the local-global fixed point `x -> G(x)` on the deformed
//! positions (D. G. Anderson, J. ACM 12(4), 1965; the safeguarded use for local-global
//! geometry solvers follows Peng et al., "Anderson acceleration for geometry optimization and
//! physics simulation", SIGGRAPH 2018).
//!
//! With residuals `f_k = G(x_k) - x_k` and the differences `dF`, `dG` of the last `m` residuals
//! and images, the next iterate is `x = G(x_k) - dG theta` with
//! `theta = argmin |f_k - dF theta|^2` (normal equations with a small Tikhonov term). The
//! driver safeguards it: the accelerated iterate is kept only when the energy after its local
//! step does not exceed the energy of the last plain iterate; otherwise the plain `G(x_k)` is
//! used and the history is cleared.

use std::collections::VecDeque;

/// Relative Tikhonov regularisation of the normal equations: keeps nearly collinear
/// residual differences (late in the run) from producing huge coefficients.
const REGULARIZATION: f64 = 1e-10;

/// The history of the last `m` steps.
#[derive(Debug, Clone)]
pub struct Anderson {
    m: usize,
    df: VecDeque<Vec<f64>>,
    dg: VecDeque<Vec<f64>>,
    f_prev: Vec<f64>,
    g_prev: Vec<f64>,
    has_prev: bool,
}

impl Anderson {
    /// An empty history of length `m` for vectors of `dim` entries.
    pub fn new(m: usize, dim: usize) -> Self {
        Self {
            m,
            df: VecDeque::with_capacity(m + 1),
            dg: VecDeque::with_capacity(m + 1),
            f_prev: vec![0.0; dim],
            g_prev: vec![0.0; dim],
            has_prev: false,
        }
    }

    /// Forgets the history (after a rejected step).
    pub fn reset(&mut self) {
        self.df.clear();
        self.dg.clear();
        self.has_prev = false;
    }

    /// Records `x_k` and `g = G(x_k)` and writes the accelerated iterate to `out`; returns
    /// whether it differs from `g` (false while the history is empty).
    pub fn extrapolate(&mut self, x: &[[f64; 3]], g: &[[f64; 3]], out: &mut [[f64; 3]]) -> bool {
        let xs = x.as_flattened();
        let gs = g.as_flattened();
        let f: Vec<f64> = gs.iter().zip(xs).map(|(a, b)| a - b).collect();
        if self.has_prev {
            let mut dfk = if self.df.len() == self.m {
                self.dg.pop_front();
                self.df.pop_front().unwrap_or_default()
            } else {
                Vec::with_capacity(f.len())
            };
            let mut dgk = Vec::with_capacity(f.len());
            dfk.clear();
            dfk.extend(f.iter().zip(&self.f_prev).map(|(a, b)| a - b));
            dgk.extend(gs.iter().zip(&self.g_prev).map(|(a, b)| a - b));
            self.df.push_back(dfk);
            self.dg.push_back(dgk);
        }
        self.f_prev.copy_from_slice(&f);
        self.g_prev.copy_from_slice(gs);
        self.has_prev = true;
        out.copy_from_slice(g);
        let k = self.df.len();
        if k == 0 {
            return false;
        }
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let mut gram = nalgebra::DMatrix::<f64>::zeros(k, k);
        let mut rhs = nalgebra::DVector::<f64>::zeros(k);
        for i in 0..k {
            for j in 0..=i {
                let v = dot(&self.df[i], &self.df[j]);
                gram[(i, j)] = v;
                gram[(j, i)] = v;
            }
            rhs[i] = dot(&self.df[i], &f);
        }
        let trace: f64 = (0..k).map(|i| gram[(i, i)]).sum();
        if !(trace > 0.0 && trace.is_finite()) {
            return false;
        }
        for i in 0..k {
            gram[(i, i)] += REGULARIZATION * trace;
        }
        let Some(chol) = gram.cholesky() else {
            return false;
        };
        let theta = chol.solve(&rhs);
        if !theta.iter().all(|t| t.is_finite()) {
            return false;
        }
        let outs = out.as_flattened_mut();
        for (j, dgj) in self.dg.iter().enumerate() {
            let t = theta[j];
            for (o, d) in outs.iter_mut().zip(dgj) {
                *o -= t * d;
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accelerates_a_linear_contraction() {
        // G(x) = A x + c with a slow contraction: Anderson with m = 3 solves a 3-dimensional
        // affine fixed point in a few steps, where the plain iteration needs hundreds.
        let a = [0.99, 0.95, 0.5];
        let c = [1.0, -2.0, 0.5];
        let fixed: Vec<f64> = (0..3).map(|k| c[k] / (1.0 - a[k])).collect();
        let g = |x: &[[f64; 3]]| vec![[0, 1, 2].map(|k| a[k] * x[0][k] + c[k])];
        let mut acc = Anderson::new(3, 3);
        let mut x = vec![[0.0; 3]];
        for _ in 0..8 {
            let gx = g(&x);
            let mut out = vec![[0.0; 3]];
            acc.extrapolate(&x, &gx, &mut out);
            x = out;
        }
        for k in 0..3 {
            assert!((x[0][k] - fixed[k]).abs() < 1e-6, "{x:?} vs {fixed:?}");
        }
    }
}
