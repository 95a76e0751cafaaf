//! The drivers: [`render`] one mesh, or [`render_side_by_side`] several in one shared frame.
//!
//! `render` reads like the pipeline it runs: camera coordinates -> fit the frame -> rasterise
//! the faces into the supersampled z-buffer -> shade each face -> resolve the samples (lines,
//! averaging in linear light, sRGB encoding) into pixels.

use rayon::prelude::*;

use cubist_mesh::TriMesh;
use cubist_mesh::math::Vec3;

use crate::camera::{Bounds, Frame, camera_coords};
use crate::raster::{NO_FACE, Samples, rasterize};
use crate::shade::{FaceShading, SrgbEncoder, shade_faces, srgb_to_linear};
use crate::{Error, Image, RenderParams};

/// How far towards the line colour a line sample is pulled: 0.85 keeps a hint of the shading
/// under the line, so a crease between two bright faces reads lighter than a silhouette.
const LINE_OPACITY: f32 = 0.85;

/// Renders `mesh` as seen from `params.view`, fitted into the image (see the crate doc).
///
/// An empty mesh, or one whose faces are all degenerate or seen edge-on, gives an image of the
/// background only.
///
/// # Errors
/// [`Error::InvalidSize`] / [`Error::InvalidParam`] for parameters outside their ranges,
/// [`Error::TooManyFaces`] past `u32::MAX - 1` faces.
pub fn render(mesh: &TriMesh, params: &RenderParams) -> Result<Image, Error> {
    render_side_by_side(&[mesh], params)
}

/// Renders each mesh into its own `params.width x params.height` panel, left to right, all in
/// one frame (same centre and scale, fitted to the union of their bounds) so that sizes and
/// positions compare directly: the before/after preview of a stylization.
///
/// # Errors
/// As [`render`]; an empty slice gives an error-free 0-pixel-wide image that cannot be encoded.
pub fn render_side_by_side(meshes: &[&TriMesh], params: &RenderParams) -> Result<Image, Error> {
    params.validate()?;
    for mesh in meshes {
        if mesh.n_faces() >= NO_FACE as usize {
            return Err(Error::TooManyFaces { n_faces: mesh.n_faces() });
        }
    }
    let ss = params.samples_per_axis as usize;
    let (ws, hs) = (params.width as usize * ss, params.height as usize * ss);
    let basis = params.view.basis();
    let coords: Vec<Vec<Vec3>> = meshes.iter().map(|m| camera_coords(m, &basis)).collect();
    let bounds =
        meshes.iter().zip(&coords).filter_map(|(m, c)| Bounds::of_faces(m.faces(), c)).reduce(Bounds::union);
    let frame = Frame::fit(bounds, ws, hs, params.margin);
    let panels: Vec<Image> = meshes
        .iter()
        .zip(&coords)
        .map(|(mesh, coords)| {
            let samples = rasterize(mesh.faces(), coords, &frame, ws, hs);
            let shading = shade_faces(mesh, &basis, params.front_color, params.back_color);
            resolve(&samples, &shading, &frame, params)
        })
        .collect();
    Ok(match <[Image; 1]>::try_from(panels) {
        Ok([single]) => single,
        Err(panels) => Image::side_by_side(&panels, 0, params.background),
    })
}

/// Averages each pixel's samples in linear light with premultiplied alpha, drawing lines where
/// [`is_line`] says so.
fn resolve(samples: &Samples, shading: &FaceShading, frame: &Frame, params: &RenderParams) -> Image {
    let ss = params.samples_per_axis as usize;
    let (width, height) = (params.width as usize, params.height as usize);
    let encoder = SrgbEncoder::new();
    let bg_alpha = f32::from(params.background[3]) / 255.0;
    let bg = [0, 1, 2].map(|k| srgb_to_linear(params.background[k]) * bg_alpha);
    let line = params.lines.map(|l| (l.color.map(srgb_to_linear), l.crease_angle_rad.cos() as f32));
    let inv_n = 1.0 / (ss * ss) as f32;
    let mut rgba = vec![0u8; 4 * width * height];
    rgba.par_chunks_mut(4 * width.max(1)).enumerate().for_each(|(py, row)| {
        for (px, out) in row.chunks_exact_mut(4).enumerate() {
            let mut acc = [0f32; 4];
            for j in 0..ss {
                for i in 0..ss {
                    let (sx, sy) = (px * ss + i, py * ss + j);
                    let fi = samples.face[sy * samples.width + sx];
                    let (c, a) = match shading.color.get(fi as usize) {
                        None => (bg, bg_alpha),
                        Some(&c) => match line {
                            Some((lc, cos_crease))
                                if is_line(samples, shading, frame, cos_crease, sx, sy) =>
                            {
                                ([0, 1, 2].map(|k| c[k] + (lc[k] - c[k]) * LINE_OPACITY), 1.0)
                            }
                            _ => (c, 1.0),
                        },
                    };
                    for k in 0..3 {
                        acc[k] += c[k];
                    }
                    acc[3] += a;
                }
            }
            let alpha = acc[3] * inv_n;
            for k in 0..3 {
                // A fully transparent pixel has no colour of its own; keep the background's.
                out[k] = if acc[3] > 0.0 { encoder.encode(acc[k] / acc[3]) } else { params.background[k] };
            }
            out[3] = (alpha * 255.0).round().clamp(0.0, 255.0) as u8;
        }
    });
    // `rgba` has exactly 4 * width * height bytes by construction.
    Image::from_rgba(params.width, params.height, rgba)
        .unwrap_or_else(|| Image::filled(params.width, params.height, params.background))
}

/// Whether the covered sample `(sx, sy)` lies on a silhouette or crease: one of its four
/// neighbours is background, lies more than the frame's depth gap behind it, or belongs to a
/// face at about the same depth whose normal differs by more than the crease angle. Silhouettes
/// mark only the nearer side (half a pixel at 2x2), creases both sides (one pixel).
fn is_line(
    samples: &Samples,
    shading: &FaceShading,
    frame: &Frame,
    cos_crease: f32,
    sx: usize,
    sy: usize,
) -> bool {
    let (w, h) = (samples.width, samples.height);
    let i = sy * w + sx;
    let fi = samples.face[i];
    let z = samples.depth[i];
    let n = shading.normal[fi as usize];
    let gap = frame.depth_gap as f32;
    let neighbours = [
        (sx > 0).then(|| i - 1),
        (sx + 1 < w).then(|| i + 1),
        (sy > 0).then(|| i - w),
        (sy + 1 < h).then(|| i + w),
    ];
    for j in neighbours.into_iter().flatten() {
        let fj = samples.face[j];
        if fj == fi {
            continue;
        }
        let Some(m) = shading.normal.get(fj as usize) else {
            return true;
        };
        let dz = samples.depth[j] - z;
        if dz > gap {
            return true;
        }
        if dz >= -gap && n[0] * m[0] + n[1] * m[1] + n[2] * m[2] < cos_crease {
            return true;
        }
    }
    false
}
