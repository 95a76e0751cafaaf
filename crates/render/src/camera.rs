//! The orthographic camera: a [`View`]'s orthonormal basis and the [`Frame`] that fits a set of
//! meshes into the sample grid.
//!
//! Camera coordinates of a point `p` are `[p . right, p . up, -(p . toward)]`: x to the right,
//! y up, and depth growing away from the camera, so the z-buffer keeps the smallest depth.

use cubist_mesh::TriMesh;
use cubist_mesh::math::{Vec3, cross, dot};

use crate::View;

/// A right-handed camera basis: `toward = right x up` points from the scene to the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Basis {
    pub right: Vec3,
    pub up: Vec3,
    pub toward: Vec3,
}

impl View {
    /// The camera basis of this view (see the variants' docs).
    pub(crate) fn basis(self) -> Basis {
        let s2 = std::f64::consts::FRAC_1_SQRT_2;
        let s6 = 1.0 / 6f64.sqrt();
        let (right, up) = match self {
            View::Front => ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            View::Back => ([-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
            View::Left => ([0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
            View::Right => ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0]),
            View::Top => ([1.0, 0.0, 0.0], [0.0, 0.0, -1.0]),
            View::Bottom => ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            // right = normalize(Y x (1,1,1)) = (1, 0, -1)/sqrt 2, up = toward x right.
            View::Iso => ([s2, 0.0, -s2], [-s6, 2.0 * s6, -s6]),
        };
        Basis { right, up, toward: cross(right, up) }
    }
}

/// Camera coordinates of every vertex (see the module doc).
pub(crate) fn camera_coords(mesh: &TriMesh, basis: &Basis) -> Vec<Vec3> {
    use rayon::prelude::*;
    mesh.positions()
        .par_iter()
        .map(|&p| [dot(p, basis.right), dot(p, basis.up), -dot(p, basis.toward)])
        .collect()
}

/// Componentwise bounds of camera coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Bounds {
    pub min: Vec3,
    pub max: Vec3,
}

impl Bounds {
    /// The bounds of the vertices some face uses (unreferenced vertices do not widen the frame),
    /// or `None` for a mesh without faces.
    pub fn of_faces(faces: &[[u32; 3]], coords: &[Vec3]) -> Option<Self> {
        let first = coords[faces.first()?[0] as usize];
        let mut b = Self { min: first, max: first };
        for f in faces {
            for &vi in f {
                let p = coords[vi as usize];
                for k in 0..3 {
                    b.min[k] = b.min[k].min(p[k]);
                    b.max[k] = b.max[k].max(p[k]);
                }
            }
        }
        Some(b)
    }

    /// The smallest bounds holding both.
    pub fn union(self, other: Self) -> Self {
        Self {
            min: [0, 1, 2].map(|k| self.min[k].min(other.min[k])),
            max: [0, 1, 2].map(|k| self.max[k].max(other.max[k])),
        }
    }
}

/// Where camera coordinates land on the sample grid: sample-space `x = width/2 + (cx - center[0])
/// * scale`, `y = height/2 - (cy - center[1]) * scale` (image rows grow downwards).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Frame {
    pub center: Vec3,
    /// Samples per world unit.
    pub scale: f64,
    /// Depth difference (world units) above which two neighbouring samples are on different
    /// sheets of the surface, for silhouette lines.
    pub depth_gap: f64,
}

/// Fraction of the bounding box diagonal that counts as a depth discontinuity. A continuous
/// surface at 87 degrees to the view steps about 1.3% of the diagonal per sample at 800 pixels
/// (2x2), so 2% only separates genuinely different sheets.
const DEPTH_GAP_REL: f64 = 0.02;

impl Frame {
    /// Fits `bounds` (or nothing) into a `width x height` sample grid with `margin` (a fraction of
    /// the smaller side) free on every border. A zero extent along one image axis is fitted by the
    /// other; a single point gets scale 1. Never NaN for finite bounds.
    pub fn fit(bounds: Option<Bounds>, width: usize, height: usize, margin: f64) -> Self {
        let Some(b) = bounds else {
            return Self { center: [0.0; 3], scale: 1.0, depth_gap: f64::INFINITY };
        };
        let margin_samples = margin * width.min(height) as f64;
        let avail = [width as f64 - 2.0 * margin_samples, height as f64 - 2.0 * margin_samples];
        let mut scale = f64::INFINITY;
        for k in 0..2 {
            let extent = b.max[k] - b.min[k];
            if extent > 0.0 {
                scale = scale.min(avail[k].max(1.0) / extent);
            }
        }
        if !(scale.is_finite() && scale > 0.0) {
            scale = 1.0;
        }
        let center = [0, 1, 2].map(|k| 0.5 * (b.min[k] + b.max[k]));
        let diagonal = (0..3).map(|k| (b.max[k] - b.min[k]).powi(2)).sum::<f64>().sqrt();
        let depth_gap =
            if diagonal > 0.0 && diagonal.is_finite() { DEPTH_GAP_REL * diagonal } else { f64::INFINITY };
        Self { center, scale, depth_gap }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cubist_mesh::math::norm;

    #[test]
    fn bases_are_right_handed_and_orthonormal() {
        for v in View::ALL {
            let b = v.basis();
            for (a, c) in [(b.right, b.up), (b.up, b.toward), (b.toward, b.right)] {
                assert!(dot(a, c).abs() < 1e-15);
                assert!((norm(a) - 1.0).abs() < 1e-15);
            }
        }
        assert_eq!(View::Front.basis().toward, [0.0, 0.0, 1.0]);
        assert_eq!(View::Top.basis().toward, [0.0, 1.0, 0.0]);
        assert_eq!(View::Right.basis().toward, [1.0, 0.0, 0.0]);
        let iso = View::Iso.basis().toward;
        assert!(iso.iter().all(|&c| (c - 1.0 / 3f64.sqrt()).abs() < 1e-15));
    }

    #[test]
    fn flat_bounds_fit_by_the_other_axis() {
        let b = Bounds { min: [0.0, -1.0, 0.0], max: [0.0, 1.0, 0.0] };
        let f = Frame::fit(Some(b), 100, 100, 0.1);
        assert_eq!(f.scale, 40.0);
        let point = Bounds { min: [1.0; 3], max: [1.0; 3] };
        let f = Frame::fit(Some(point), 100, 100, 0.1);
        assert_eq!(f.scale, 1.0);
        assert!(f.depth_gap.is_infinite());
    }
}
