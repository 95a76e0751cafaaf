//! Pixel-level properties of the renderer through its public API.

// Helpers outside `#[test]` functions build fixtures that cannot fail; clippy.toml only exempts
// the test functions themselves.
#![allow(clippy::unwrap_used)]

use cubist_mesh::{TriMesh, shapes};
use cubist_render::{Image, Lines, RenderParams, View, render, render_side_by_side};

fn params(view: View, size: u32) -> RenderParams {
    RenderParams { width: size, height: size, view, margin: 0.1, ..Default::default() }
}

fn distinct_colors(image: &Image, xs: std::ops::Range<u32>, ys: std::ops::Range<u32>) -> Vec<[u8; 4]> {
    let mut seen = Vec::new();
    for y in ys {
        for x in xs.clone() {
            let p = image.pixel(x, y).unwrap();
            if !seen.contains(&p) {
                seen.push(p);
            }
        }
    }
    seen
}

#[test]
fn front_cube_fills_the_centre_square_with_one_colour() {
    // The cube [-1, 1]^3 in a 100 px image with a 10 px margin covers pixels 10..90 on both axes.
    let p = params(View::Front, 100);
    let image = render(&shapes::cube(2), &p).unwrap();
    let inside = distinct_colors(&image, 12..88, 12..88);
    assert_eq!(inside.len(), 1, "{inside:?}");
    assert_ne!(inside[0], p.background);
    assert_eq!(inside[0][3], 255);
    for (xs, ys) in [(0..100, 0..9), (0..100, 91..100), (0..9, 0..100), (91..100, 0..100)] {
        assert_eq!(distinct_colors(&image, xs, ys), vec![p.background]);
    }
    // The border pixels carry the silhouette line: darker than the face.
    let edge = image.pixel(10, 50).unwrap();
    assert!(edge[0] < inside[0][0]);
}

#[test]
fn every_view_of_a_cube_shows_its_silhouette_square() {
    for view in [View::Front, View::Back, View::Left, View::Right, View::Top, View::Bottom] {
        let image = render(&shapes::cube(3), &params(view, 60)).unwrap();
        assert_eq!(distinct_colors(&image, 8..52, 8..52).len(), 1, "{view}");
    }
}

/// Two unit squares facing the camera at depths 0 and -1 (front view); the farther one is wound
/// clockwise so it shades in the back colour and the two can be told apart.
fn two_squares(near_first: bool) -> TriMesh {
    let near = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]];
    let far = [[-0.5, -0.5, -1.0], [1.5, -0.5, -1.0], [1.5, 1.5, -1.0], [-0.5, 1.5, -1.0]];
    let ccw = |o: u32| [[o, o + 1, o + 2], [o, o + 2, o + 3]];
    let cw = |o: u32| [[o, o + 2, o + 1], [o, o + 3, o + 2]];
    let (positions, faces) = if near_first {
        ([near, far].concat(), [ccw(0), cw(4)].concat())
    } else {
        ([far, near].concat(), [cw(0), ccw(4)].concat())
    };
    TriMesh::new(positions, faces).unwrap()
}

#[test]
fn nearer_face_occludes_the_farther_one_in_either_order() {
    let p = RenderParams { lines: None, ..params(View::Front, 100) };
    let a = render(&two_squares(true), &p).unwrap();
    let b = render(&two_squares(false), &p).unwrap();
    assert_eq!(a, b);
    // Frame: x and y in [-1, 1.5], 80 px for 2.5 units = 32 px per unit, centre 0.25.
    let to_px = |x: f64, y: f64| ((50.0 + (x - 0.25) * 32.0) as u32, (50.0 - (y - 0.25) * 32.0) as u32);
    let (ox, oy) = to_px(0.25, 0.25); // inside both squares
    let (nx, ny) = to_px(-0.75, -0.75); // near square only
    let (fx, fy) = to_px(1.25, 1.25); // far square only
    let overlap = a.pixel(ox, oy).unwrap();
    assert_eq!(overlap, a.pixel(nx, ny).unwrap());
    let far = a.pixel(fx, fy).unwrap();
    assert_ne!(far, overlap);
    // The far square is seen from behind: red dominates.
    assert!(far[0] > far[1] + 40, "{far:?}");
}

#[test]
fn empty_and_degenerate_meshes_render_the_background() {
    let p = RenderParams { width: 31, height: 17, background: [10, 20, 30, 0], ..Default::default() };
    let empty = TriMesh::new(vec![], vec![]).unwrap();
    let expected = Image::filled(31, 17, p.background);
    assert_eq!(render(&empty, &p).unwrap(), expected);
    // Repeated vertices, collinear corners, a single point.
    let degenerate =
        TriMesh::new(vec![[0.0; 3], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]], vec![[0, 0, 1], [0, 1, 2], [2, 2, 2]])
            .unwrap();
    for view in View::ALL {
        assert_eq!(render(&degenerate, &RenderParams { view, ..p.clone() }).unwrap(), expected);
    }
}

#[test]
fn a_flat_mesh_renders_without_nan_from_every_side() {
    // Zero extent along z: seen from the front it fills the frame, edge-on it vanishes.
    let grid = shapes::grid(4, 4, 0.25);
    let front = render(&grid, &params(View::Front, 40)).unwrap();
    assert_eq!(distinct_colors(&front, 6..34, 6..34).len(), 1);
    let side = render(&grid, &params(View::Left, 40)).unwrap();
    assert_eq!(side, Image::filled(40, 40, RenderParams::default().background));
    let iso = render(&grid, &params(View::Iso, 40)).unwrap();
    assert!(distinct_colors(&iso, 0..40, 0..40).len() > 1);
}

#[test]
fn png_decodes_back_to_the_same_pixels() {
    let p = RenderParams { width: 48, height: 30, ..Default::default() };
    let image = render(&shapes::pebble(2), &p).unwrap();
    let mut bytes = Vec::new();
    image.write_png(&mut bytes).unwrap();
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (48, 30));
    assert_eq!(info.color_type, png::ColorType::Rgba);
    assert_eq!(&buf[..info.buffer_size()], image.rgba());
}

#[test]
fn output_is_identical_at_any_thread_count() {
    let mesh = shapes::pebble(4);
    let p = RenderParams { width: 200, height: 150, ..Default::default() };
    let encode = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut bytes = Vec::new();
            render(&mesh, &p).unwrap().write_png(&mut bytes).unwrap();
            bytes
        })
    };
    let one = encode(1);
    assert_eq!(one, encode(2));
    assert_eq!(one, encode(5));
    assert_eq!(one, encode(1));
}

#[test]
fn side_by_side_shares_one_frame() {
    let small = shapes::cube(1);
    let big =
        TriMesh::new(small.positions().iter().map(|p| p.map(|c| 2.0 * c)).collect(), small.faces().to_vec())
            .unwrap();
    let p = RenderParams { lines: None, ..params(View::Front, 50) };
    let both = render_side_by_side(&[&small, &big], &p).unwrap();
    assert_eq!((both.width(), both.height()), (100, 50));
    // The big cube fills 5..45 of its panel, the small one half that: 15..35.
    let bg = p.background;
    assert_eq!(both.pixel(10, 25), Some(bg));
    assert_ne!(both.pixel(20, 25), Some(bg));
    assert_ne!(both.pixel(50 + 10, 25), Some(bg));
}

#[test]
fn crease_lines_mark_cube_edges_in_the_iso_view() {
    let cube = shapes::cube(2);
    let with = render(&cube, &params(View::Iso, 80)).unwrap();
    let without = render(&cube, &RenderParams { lines: None, ..params(View::Iso, 80) }).unwrap();
    let silhouettes_only = render(
        &cube,
        &RenderParams {
            lines: Some(Lines { crease_angle_rad: std::f64::consts::PI, ..Lines::default() }),
            ..params(View::Iso, 80)
        },
    )
    .unwrap();
    // The image centre is the cube's corner facing the camera, where three creases meet.
    // Just right of the vertical crease running down from the corner: half the samples on it.
    let dark = |im: &Image| im.pixel(40, 50).unwrap()[0];
    assert!(dark(&with) + 20 < dark(&without));
    assert_eq!(silhouettes_only.pixel(40, 40), without.pixel(40, 40));
}

#[test]
fn bad_params_are_errors() {
    let cube = shapes::cube(1);
    assert!(render(&cube, &RenderParams { width: 0, ..Default::default() }).is_err());
    assert!(
        render(&cube, &RenderParams { height: cubist_render::MAX_SIDE + 1, ..Default::default() }).is_err()
    );
    assert!(render(&cube, &RenderParams { margin: f64::NAN, ..Default::default() }).is_err());
}

/// A unit square at the origin plus a small one at `offset`: the frame fits both, so the small
/// square marks where `offset`'s direction lands in the image.
fn square_and_marker(offset: [f64; 3], normal_axis: usize) -> TriMesh {
    let (u, v) = ((normal_axis + 1) % 3, (normal_axis + 2) % 3);
    let mut positions = Vec::new();
    for (centre, half) in [([0.0; 3], 1.0), (offset, 0.25)] {
        for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let mut p: [f64; 3] = centre;
            p[u] += a * half;
            p[v] += b * half;
            positions.push(p);
        }
    }
    let faces = vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]];
    TriMesh::new(positions, faces).unwrap()
}

#[test]
fn views_are_not_mirrored_or_upside_down() {
    // (view, world direction expected at the image's upper right, plane normal axis)
    let cases = [
        (View::Front, [1.5, 1.5, 0.0], 2),
        (View::Back, [-1.5, 1.5, 0.0], 2),
        (View::Left, [0.0, 1.5, 1.5], 0),
        (View::Right, [0.0, 1.5, -1.5], 0),
        (View::Top, [1.5, 0.0, -1.5], 1),
        (View::Bottom, [1.5, 0.0, 1.5], 1),
    ];
    let p = RenderParams { lines: None, ..params(View::Front, 80) };
    for (view, offset, axis) in cases {
        let image = render(&square_and_marker(offset, axis), &RenderParams { view, ..p.clone() }).unwrap();
        let bg = Some(p.background);
        // The marker's centre sits at the upper right, the mirrored corners are empty.
        assert_ne!(image.pixel(68, 11), bg, "{view}: marker missing at the upper right");
        assert_eq!(image.pixel(68, 68), bg, "{view}: something at the lower right");
        assert_eq!(image.pixel(11, 11), bg, "{view}: something at the upper left");
    }
}
