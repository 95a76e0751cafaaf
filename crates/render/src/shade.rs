//! Flat per-face shading: one colour per face from its normal, a headlight and a key light.
//!
//! Lighting is Lambertian in linear light, in camera space so that every view is lit alike:
//! `I = AMBIENT + HEADLIGHT * max(0, n . toward) + KEY * max(0, n . key)`, clamped to 1. The
//! headlight alone would give every face seen head-on the same brightness whatever its tilt
//! around the view axis; the key light from the upper left breaks that tie, so in the iso view the
//! top, front and right faces of a cube come out bright, medium and dark (about 0.78, 0.48 and
//! 0.33 before the sRGB encoding). The weights sum to 1 so that a face lit by both lights at once
//! (they are 60 degrees apart) stays just below white instead of saturating. Faces seen from behind take the back colour, lit through their
//! flipped normal, so holes and flipped faces stand out without looking black.

use rayon::prelude::*;

use cubist_mesh::TriMesh;
use cubist_mesh::math::{Vec3, cross, dot, normalized, sub};

use crate::camera::Basis;

/// Light reaching faces no light points at, so the darkest facets keep their colour.
const AMBIENT: f64 = 0.1;
/// Weight of the light at the camera.
const HEADLIGHT: f64 = 0.4;
/// Weight of the key light.
const KEY: f64 = 0.5;
/// Key light direction in camera coordinates (right, up, toward): from the upper left, in front.
const KEY_CAMERA: Vec3 = [-0.45, 0.75, 0.5];

/// Per-face linear RGB colour and unit normal (the normal for crease lines).
pub(crate) struct FaceShading {
    pub color: Vec<[f32; 3]>,
    pub normal: Vec<[f32; 3]>,
}

/// The sRGB electro-optical transfer function, 8-bit sRGB to linear `[0, 1]`.
pub(crate) fn srgb_to_linear(c: u8) -> f32 {
    let c = f64::from(c) / 255.0;
    (if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }) as f32
}

/// Entries of the linear-to-sRGB table: 4096 steps keep the darkest step below one 8-bit level.
const ENCODE_STEPS: usize = 4096;

/// A lookup table from quantised linear intensity to 8-bit sRGB.
pub(crate) struct SrgbEncoder {
    table: Vec<u8>,
}

impl SrgbEncoder {
    pub fn new() -> Self {
        let table = (0..ENCODE_STEPS)
            .map(|i| {
                let l = i as f64 / (ENCODE_STEPS - 1) as f64;
                let s = if l <= 0.003_130_8 { 12.92 * l } else { 1.055 * l.powf(1.0 / 2.4) - 0.055 };
                (s * 255.0).round().clamp(0.0, 255.0) as u8
            })
            .collect();
        Self { table }
    }

    /// Encodes linear `l` (clamped to `[0, 1]`; NaN maps to 0).
    #[inline]
    pub fn encode(&self, l: f32) -> u8 {
        let i = (l.clamp(0.0, 1.0) * (ENCODE_STEPS - 1) as f32 + 0.5) as usize;
        self.table.get(i).copied().unwrap_or(255)
    }
}

/// Shades every face of `mesh` seen through `basis`.
pub(crate) fn shade_faces(mesh: &TriMesh, basis: &Basis, front: [u8; 3], back: [u8; 3]) -> FaceShading {
    let to_world = |v: Vec3| -> Vec3 {
        [0, 1, 2].map(|k| v[0] * basis.right[k] + v[1] * basis.up[k] + v[2] * basis.toward[k])
    };
    let key = normalized(to_world(KEY_CAMERA)).unwrap_or(basis.toward);
    let front = front.map(srgb_to_linear);
    let back = back.map(srgb_to_linear);
    let (color, normal) = (0..mesh.n_faces())
        .into_par_iter()
        .map(|fi| {
            let [p0, p1, p2] = mesh.face_positions(fi);
            // A zero-area face covers no sample; give it the view direction to stay finite.
            let n = normalized(cross(sub(p1, p0), sub(p2, p0))).unwrap_or(basis.toward);
            let facing = dot(n, basis.toward);
            let (albedo, lit) = if facing >= 0.0 { (front, n) } else { (back, n.map(|c| -c)) };
            let intensity =
                (AMBIENT + HEADLIGHT * dot(lit, basis.toward).max(0.0) + KEY * dot(lit, key).max(0.0))
                    .min(1.0);
            (albedo.map(|c| c * intensity as f32), n.map(|c| c as f32))
        })
        .unzip();
    FaceShading { color, normal }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::View;

    #[test]
    fn iso_cube_faces_get_three_distinct_levels() {
        let cube = cubist_mesh::shapes::cube(1);
        let s = shade_faces(&cube, &View::Iso.basis(), [255; 3], [255, 0, 0]);
        let level = |axis: usize, sign: f32| {
            let fi = s.normal.iter().position(|n| (n[axis] - sign).abs() < 1e-6).unwrap();
            s.color[fi][0]
        };
        let (top, front, right) = (level(1, 1.0), level(2, 1.0), level(0, 1.0));
        assert!(top > front && front > right && right > 0.3, "{top} {front} {right}");
        // The hidden -X face points away from the camera: back colour (pure red here).
        let fi = s.normal.iter().position(|n| (n[0] + 1.0).abs() < 1e-6).unwrap();
        assert!(s.color[fi][0] > 0.3 && s.color[fi][1] == 0.0);
    }

    #[test]
    fn encoder_round_trips_8_bit_values() {
        let e = SrgbEncoder::new();
        for c in [0u8, 1, 10, 128, 200, 254, 255] {
            assert_eq!(e.encode(srgb_to_linear(c)), c);
        }
        assert_eq!(e.encode(f32::NAN), 0);
    }
}
