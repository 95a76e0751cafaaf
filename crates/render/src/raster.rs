//! Z-buffered rasterisation of every face into a grid of samples, each holding the depth and id
//! of the nearest face covering its centre.
//!
//! Vertices are snapped to fixed point with [`SUBSAMPLE_BITS`] fractional bits, and coverage is
//! decided by exact integer edge functions with the top-left fill rule, so two faces sharing an
//! edge never both cover, nor both miss, a sample centre on it: no cracks and no double hits.
//!
//! Determinism: the grid is cut into bands of [`BAND_ROWS`] rows; each band receives the faces
//! overlapping it in increasing face order and a face replaces a sample only when strictly
//! nearer. A sample's final value therefore depends only on the ordered list of faces covering
//! it, never on which thread ran which band, so the result is identical at any thread count.

use rayon::prelude::*;

use cubist_mesh::math::Vec3;

use crate::camera::Frame;

/// Face id of a sample no face covers.
pub(crate) const NO_FACE: u32 = u32::MAX;

/// Fractional bits of the fixed-point sample coordinates: 1/256 of a sample, the usual GPU
/// precision, far below what the eye sees at 2x2 supersampling.
pub(crate) const SUBSAMPLE_BITS: u32 = 8;
const ONE: i64 = 1 << SUBSAMPLE_BITS;
const HALF: i64 = ONE / 2;

/// Fixed-point coordinates are clamped to +-2^30 so that edge-function products stay below 2^62.
/// Only reached for non-finite or absurd inputs: the frame puts every vertex inside the image.
const COORD_LIMIT: i64 = 1 << 30;

/// Rows per band: small enough that 2-16 threads get an even share, large enough that a face
/// usually falls into one band (a face of a million-face scan covers a few samples).
const BAND_ROWS: usize = 16;

/// The rasterised samples.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Samples {
    pub width: usize,
    pub height: usize,
    /// Camera depth per sample, `f32::INFINITY` where `face` is [`NO_FACE`].
    pub depth: Vec<f32>,
    /// Nearest face per sample, row-major.
    pub face: Vec<u32>,
}

/// A vertex on the sample grid: fixed-point x and y (y down) and its camera depth.
#[derive(Debug, Clone, Copy, PartialEq)]
struct GridVertex {
    x: i64,
    y: i64,
    depth: f64,
}

fn to_fixed(v: f64) -> i64 {
    // `as` saturates and maps NaN to 0, so this cannot panic or wrap; the clamp bounds products.
    ((v * ONE as f64).round() as i64).clamp(-COORD_LIMIT, COORD_LIMIT)
}

fn grid_vertices(coords: &[Vec3], frame: &Frame, width: usize, height: usize) -> Vec<GridVertex> {
    let (cx, cy) = (0.5 * width as f64, 0.5 * height as f64);
    coords
        .par_iter()
        .map(|c| GridVertex {
            x: to_fixed(cx + (c[0] - frame.center[0]) * frame.scale),
            y: to_fixed(cy - (c[1] - frame.center[1]) * frame.scale),
            depth: c[2] - frame.center[2],
        })
        .collect()
}

/// Twice the signed area of `(a, b, c)` on the grid (positive when clockwise on screen).
#[inline]
fn orient(a: &GridVertex, b: &GridVertex, c: &GridVertex) -> i64 {
    (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x)
}

/// The sample indices whose centres `s * ONE + HALF` lie in `[lo, hi]`, clipped to `0..n`.
#[inline]
fn sample_span(lo: i64, hi: i64, n: usize) -> Option<(usize, usize)> {
    let first = -(HALF - lo).div_euclid(ONE); // ceil((lo - HALF) / ONE)
    let last = (hi - HALF).div_euclid(ONE);
    let first = first.max(0);
    let last = last.min(n as i64 - 1);
    (first <= last).then_some((first as usize, last as usize))
}

/// An edge function `E(p) = dx (p.y - a.y) - dy (p.x - a.x)`, positive inside a positively
/// oriented face, with the fill-rule bias folded in: `bias` is 0 on top and left edges and -1
/// elsewhere, so a sample exactly on an edge belongs to the face on its right/bottom side only.
#[derive(Debug, Clone, Copy)]
struct Edge {
    step_x: i64,
    step_y: i64,
    bias: i64,
}

impl Edge {
    /// The edge from `a` to `b` and its biased value at sample centre `(sx, sy)`.
    fn new(a: &GridVertex, b: &GridVertex, sx: usize, sy: usize) -> (Self, i64) {
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        // With y down and positive orientation, a top edge runs in +x and a left edge runs up.
        let top_left = dy < 0 || (dy == 0 && dx > 0);
        let bias = if top_left { 0 } else { -1 };
        let (px, py) = (sx as i64 * ONE + HALF, sy as i64 * ONE + HALF);
        let value = dx * (py - a.y) - dy * (px - a.x) + bias;
        (Self { step_x: -dy * ONE, step_y: dx * ONE, bias }, value)
    }
}

/// Rasterises `faces` into a `width x height` sample grid.
pub(crate) fn rasterize(
    faces: &[[u32; 3]],
    coords: &[Vec3],
    frame: &Frame,
    width: usize,
    height: usize,
) -> Samples {
    let verts = grid_vertices(coords, frame, width, height);
    let bins = bin_faces(faces, &verts, width, height);
    let mut depth = vec![f32::INFINITY; width * height];
    let mut face = vec![NO_FACE; width * height];
    depth
        .par_chunks_mut(BAND_ROWS * width)
        .zip(face.par_chunks_mut(BAND_ROWS * width))
        .zip(bins.par_iter())
        .enumerate()
        .for_each(|(band, ((depth, face), bin))| {
            let rows = (band * BAND_ROWS, depth.len() / width);
            for &fi in bin {
                draw_face(faces[fi as usize], fi, &verts, rows, width, height, depth, face);
            }
        });
    Samples { width, height, depth, face }
}

/// For each band, the faces with non-zero area whose sample rows overlap it, in face order.
fn bin_faces(faces: &[[u32; 3]], verts: &[GridVertex], width: usize, height: usize) -> Vec<Vec<u32>> {
    let mut bins = vec![Vec::new(); height.div_ceil(BAND_ROWS)];
    for (fi, f) in faces.iter().enumerate() {
        let [a, b, c] = f.map(|vi| verts[vi as usize]);
        if orient(&a, &b, &c) == 0 {
            continue;
        }
        let (Some(_), Some((r0, r1))) = (
            sample_span(a.x.min(b.x).min(c.x), a.x.max(b.x).max(c.x), width),
            sample_span(a.y.min(b.y).min(c.y), a.y.max(b.y).max(c.y), height),
        ) else {
            continue;
        };
        for bin in &mut bins[r0 / BAND_ROWS..=r1 / BAND_ROWS] {
            bin.push(fi as u32);
        }
    }
    bins
}

/// Draws face `fi` into the band starting at row `rows.0` with `rows.1` rows.
#[allow(clippy::too_many_arguments)]
#[inline]
fn draw_face(
    f: [u32; 3],
    fi: u32,
    verts: &[GridVertex],
    rows: (usize, usize),
    width: usize,
    height: usize,
    depth: &mut [f32],
    face: &mut [u32],
) {
    let [a, mut b, mut c] = f.map(|vi| verts[vi as usize]);
    let mut area = orient(&a, &b, &c);
    if area < 0 {
        // Seen from behind: same coverage with the winding flipped; shading tells the sides apart.
        std::mem::swap(&mut b, &mut c);
        area = -area;
    }
    if area == 0 {
        return;
    }
    let Some((x0, x1)) = sample_span(a.x.min(b.x).min(c.x), a.x.max(b.x).max(c.x), width) else {
        return;
    };
    let Some((y0, y1)) = sample_span(a.y.min(b.y).min(c.y), a.y.max(b.y).max(c.y), height) else {
        return;
    };
    let (y0, y1) = (y0.max(rows.0), y1.min(rows.0 + rows.1 - 1));
    if y0 > y1 {
        return;
    }
    // w0 weighs a (edge b->c), w1 weighs b (edge c->a), w2 weighs c (edge a->b).
    let (e0, mut r0) = Edge::new(&b, &c, x0, y0);
    let (e1, mut r1) = Edge::new(&c, &a, x0, y0);
    let (e2, mut r2) = Edge::new(&a, &b, x0, y0);
    let inv_area = 1.0 / area as f64;
    let dz1 = (b.depth - a.depth) * inv_area;
    let dz2 = (c.depth - a.depth) * inv_area;
    for sy in y0..=y1 {
        let (mut w0, mut w1, mut w2) = (r0, r1, r2);
        let row = (sy - rows.0) * width;
        for sx in x0..=x1 {
            if (w0 | w1 | w2) >= 0 {
                let z = (a.depth + (w1 - e1.bias) as f64 * dz1 + (w2 - e2.bias) as f64 * dz2) as f32;
                let i = row + sx;
                if z < depth[i] {
                    depth[i] = z;
                    face[i] = fi;
                }
            }
            w0 += e0.step_x;
            w1 += e1.step_x;
            w2 += e2.step_x;
        }
        r0 += e0.step_y;
        r1 += e1.step_y;
        r2 += e2.step_y;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> Frame {
        Frame { center: [0.0; 3], scale: 1.0, depth_gap: 1.0 }
    }

    /// Camera coordinates for a grid where sample-space equals camera space shifted to the
    /// centre: camera x = sx - w/2, y = h/2 - sy.
    fn at(sx: f64, sy: f64, w: usize, h: usize) -> Vec3 {
        [sx - 0.5 * w as f64, 0.5 * h as f64 - sy, 0.0]
    }

    #[test]
    fn shared_edges_cover_each_sample_exactly_once() {
        // A fan of triangles around an off-grid centre tiling a square, with vertices exactly on
        // sample centres and edges through many of them: every sample inside is covered once.
        let (w, h) = (32, 32);
        let mut coords = vec![at(16.5, 16.5, w, h)];
        let ring = [
            (2.5, 2.5),
            (16.5, 2.5),
            (30.5, 2.5),
            (30.5, 16.5),
            (30.5, 30.5),
            (16.5, 30.5),
            (2.5, 30.5),
            (2.5, 16.5),
        ];
        coords.extend(ring.iter().map(|&(x, y)| at(x, y, w, h)));
        let faces: Vec<[u32; 3]> = (0..8).map(|k| [0, 1 + k as u32, 1 + ((k + 1) % 8) as u32]).collect();
        // Count hits per sample by rasterising each face alone.
        let mut hits = vec![0u32; w * h];
        for f in &faces {
            let s = rasterize(&[*f], &coords, &frame(), w, h);
            for (hit, &id) in hits.iter_mut().zip(&s.face) {
                *hit += u32::from(id != NO_FACE);
            }
        }
        for sy in 0..h {
            for sx in 0..w {
                let inside = (2..=30).contains(&sx) && (2..=30).contains(&sy);
                // Top-left rule on the square's own border: left and top edges in, right/bottom out.
                let expected = u32::from(inside && sx < 30 && sy < 30);
                assert_eq!(hits[sy * w + sx], expected, "sample ({sx}, {sy})");
            }
        }
    }

    #[test]
    fn degenerate_and_offscreen_faces_draw_nothing() {
        let coords = vec![
            [0.0; 3],
            [1.0, 1.0, 0.0],
            [2.0, 2.0, 0.0],
            [1e9, 1e9, 0.0],
            [2e9, 1e9, 0.0],
            [1e9, 2e9, 0.0],
        ];
        let s = rasterize(&[[0, 1, 2], [0, 0, 1], [3, 4, 5]], &coords, &frame(), 8, 8);
        assert!(s.face.iter().all(|&id| id == NO_FACE));
    }
}
