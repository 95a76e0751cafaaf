//! The reference implementation's normalisation and its inverse.
//!
//! \[LJ19\]'s program translates by the per-axis minimum, divides by the largest bounding-box side
//! and subtracts the vertex mean; its `lambda`, `rho` and `ABSTOL` are tuned for that frame. The
//! three steps compose to one similarity `q = (p - center) / scale`, stored here so the inverse
//! brings a result back to the input's own frame.

use crate::geometry::Aabb;

/// A similarity `q = (p - center) / scale`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normalization {
    /// The point that maps to the origin: `min + scale * mean((p - min) / scale)`.
    pub center: [f64; 3],
    /// The largest bounding-box side.
    pub scale: f64,
}

impl Normalization {
    /// The reference normalisation of `positions`. An empty or single-point set gets scale 1.
    pub fn reference(positions: &[[f64; 3]]) -> Self {
        let Some(bb) = Aabb::of(positions) else {
            return Self { center: [0.0; 3], scale: 1.0 };
        };
        let e = bb.extent();
        let side = e[0].max(e[1]).max(e[2]);
        let scale = if side > 0.0 { side } else { 1.0 };
        let mut mean = [0.0; 3];
        for p in positions {
            for k in 0..3 {
                mean[k] += (p[k] - bb.min[k]) / scale;
            }
        }
        let n = positions.len() as f64;
        let center = [0, 1, 2].map(|k| bb.min[k] + scale * (mean[k] / n));
        Self { center, scale }
    }

    /// Maps a point into the normalised frame.
    #[inline]
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|k| (p[k] - self.center[k]) / self.scale)
    }

    /// Maps a point back to the original frame.
    #[inline]
    pub fn invert(&self, q: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|k| q[k] * self.scale + self.center[k])
    }

    /// Scale factor for areas: an area in the normalised frame times this is the original area.
    pub fn area_factor(&self) -> f64 {
        self.scale * self.scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalised_frame_has_unit_largest_side_and_zero_mean() {
        let pts = vec![[1.0, 2.0, 3.0], [5.0, 2.5, 3.0], [2.0, 4.0, 4.0], [3.0, 3.0, 7.0]];
        let nrm = Normalization::reference(&pts);
        let q: Vec<_> = pts.iter().map(|&p| nrm.apply(p)).collect();
        let bb = Aabb::of(&q).unwrap();
        let e = bb.extent();
        assert!((e[0].max(e[1]).max(e[2]) - 1.0).abs() < 1e-15);
        for k in 0..3 {
            assert!(q.iter().map(|p| p[k]).sum::<f64>().abs() < 1e-14);
        }
        for (p, qq) in pts.iter().zip(&q) {
            let back = nrm.invert(*qq);
            for k in 0..3 {
                assert!((back[k] - p[k]).abs() < 1e-14);
            }
        }
    }
}
