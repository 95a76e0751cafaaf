//! A deterministic CPU software renderer for cubist's previews: it turns a
//! [`cubist_mesh::TriMesh`] into a shaded RGBA image ([`Image`]) and a PNG, so that a
//! stylization can be judged by looking at it.
//!
//! # What it draws, and why
//! - **Orthographic projection** along a named [`View`] (`+Y` up): parallel lines stay parallel
//!   and an axis-aligned plane seen head-on stays one flat polygon, which is what "is it cubic?"
//!   is about. The mesh's projected bounding box is fitted into the image with a margin.
//! - **Flat shading per face** (Lambert in linear light from a headlight and an upper-left key
//!   light, plus a little ambient; see [Lighting](#lighting)): smooth shading would blend
//!   the facets a stylization creates, flat shading shows each plane as one colour and each
//!   crease as a step.
//! - **Back faces in a distinct colour** ([`RenderParams::back_color`], red by default): holes,
//!   open boundaries and flipped faces are visible at a glance.
//! - **Thin dark lines** on silhouettes and creases sharper than [`Lines::crease_angle_rad`].
//! - **2x2 supersampling** (configurable) averaged in linear light for anti-aliasing.
//!
//! Every face goes through a z-buffer with exact fixed-point edge functions and the top-left fill
//! rule (no cracks or double hits along shared edges). The image is a function of the mesh and
//! the parameters only: byte-identical at any thread count. Rasterisation runs over bands of
//! rows in parallel with rayon; 1.3 million faces at 800x800 cost about 0.4 s of CPU time.
//!
//! # Lighting
//! Intensity `0.1 + 0.4 max(0, n.v) + 0.5 max(0, n.k)` with `v` towards the camera and `k` from
//! the upper left and front of the camera, so the top, front and right faces of a cube in the iso
//! view read bright, medium and dark.
//!
//! # Where it sits
//! Beside the pipeline: `cubist render MESH OUT.png` and the run report's before/after previews
//! ([`render_side_by_side`]) call it; it depends on `cubist-mesh` only.
//!
//! # Example
//! ```
//! use cubist_render::{RenderParams, View, render};
//!
//! let cube = cubist_mesh::shapes::cube(2);
//! let params = RenderParams { width: 64, height: 64, view: View::Front, ..Default::default() };
//! let image = render(&cube, &params)?;
//! assert_eq!((image.width(), image.height()), (64, 64));
//! // The front face fills the centre; the corners stay background.
//! assert_ne!(image.pixel(32, 32), Some(params.background));
//! assert_eq!(image.pixel(0, 0), Some(params.background));
//!
//! let mut png = Vec::new();
//! image.write_png(&mut png)?;
//! assert_eq!(&png[1..4], b"PNG");
//! # Ok::<(), cubist_render::Error>(())
//! ```

mod camera;
mod draw;
mod error;
mod image;
mod params;
mod raster;
mod shade;

pub use draw::{render, render_side_by_side};
pub use error::Error;
pub use image::Image;
pub use params::{Lines, MAX_SIDE, RenderParams, View};
