//! `cubist render MESH OUT.png [--view VIEW] [--size WxH]`: a flat-shaded preview image.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use cubist_mesh::TriMesh;
use cubist_render::{RenderParams, View};

use crate::progress::Context;

/// Arguments of `cubist render`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The mesh to draw (OBJ, PLY or STL).
    pub mesh: PathBuf,
    /// The PNG to write (replaced atomically; missing folders are created).
    pub out: PathBuf,
    /// Camera direction, +Y up: front (from +Z), back, left (from -X), right (from +X), top, bottom,
    /// or iso (from the +X+Y+Z diagonal).
    #[arg(long, default_value_t = View::Iso)]
    pub view: View,
    /// Image size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "800x800", value_parser = parse_size, value_name = "WxH")]
    pub size: Size,
}

/// An image size from `--size`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Size {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

/// Parses `WIDTHxHEIGHT` (`800x600`; `X` also accepted).
fn parse_size(s: &str) -> Result<Size, String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("expected WIDTHxHEIGHT, got `{s}`"))?;
    let side = |v: &str| -> Result<u32, String> {
        let n: u32 = v.trim().parse().map_err(|_| format!("`{v}` is not a whole number of pixels"))?;
        if n == 0 || n > cubist_render::MAX_SIDE {
            return Err(format!("{n} pixels is outside 1..={}", cubist_render::MAX_SIDE));
        }
        Ok(n)
    };
    Ok(Size { width: side(w)?, height: side(h)? })
}

/// Runs `cubist render`.
pub fn run(args: Args, ctx: &Context) -> anyhow::Result<()> {
    if !args.out.extension().is_some_and(|e| e.eq_ignore_ascii_case("png")) {
        anyhow::bail!("{}: render writes PNG images only; name the output .png", args.out.display());
    }
    cubist_io::FilePlan::new().reads("mesh", &args.mesh).writes("image", &args.out).prepare()?;
    let mesh = super::read_surface(&args.mesh, "draw")?;
    let params = RenderParams {
        width: args.size.width,
        height: args.size.height,
        view: args.view,
        ..RenderParams::default()
    };
    let start = std::time::Instant::now();
    render_to_file(&mesh, &params, &args.out)
        .with_context(|| format!("rendering {} to {}", args.mesh.display(), args.out.display()))?;
    if !ctx.quiet {
        eprintln!(
            "wrote {} ({}x{}, {} view, {} faces) in {:.0} ms",
            args.out.display(),
            params.width,
            params.height,
            params.view,
            mesh.n_faces(),
            start.elapsed().as_secs_f64() * 1e3
        );
    }
    Ok(())
}

/// Renders `mesh` and writes the PNG to `out` atomically (the old file stays on any error).
pub fn render_to_file(mesh: &TriMesh, params: &RenderParams, out: &Path) -> anyhow::Result<()> {
    let image = cubist_render::render(mesh, params)?;
    let mut png = Vec::new();
    image.write_png(&mut png)?;
    cubist_io::write_atomically(out, |w| w.write_all(&png))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[test]
    fn sizes_parse_and_bad_ones_are_explained() {
        assert_eq!(parse_size("640x480"), Ok(Size { width: 640, height: 480 }));
        assert_eq!(parse_size("32X32"), Ok(Size { width: 32, height: 32 }));
        assert!(parse_size("640").unwrap_err().contains("WIDTHxHEIGHT"));
        assert!(parse_size("0x10").unwrap_err().contains("outside"));
        assert!(parse_size("ax10").unwrap_err().contains("`a`"));
    }

    #[test]
    fn command_line_parses_view_and_size() {
        let cli = crate::Cli::try_parse_from([
            "cubist", "render", "a.ply", "b.png", "--view", "top", "--size", "64x32",
        ])
        .unwrap();
        let crate::Command::Render(args) = cli.command else { panic!("not the render command") };
        assert_eq!(args.view, View::Top);
        assert_eq!(args.size, Size { width: 64, height: 32 });
        let cli = crate::Cli::try_parse_from(["cubist", "render", "a.ply", "b.png"]).unwrap();
        let crate::Command::Render(args) = cli.command else { panic!("not the render command") };
        assert_eq!((args.view, args.size), (View::Iso, Size { width: 800, height: 800 }));
        assert!(crate::Cli::try_parse_from(["cubist", "render", "a.ply", "b.png", "--view", "up"]).is_err());
    }

    #[test]
    fn renders_a_mesh_file_to_a_decodable_png() {
        let dir = std::env::temp_dir().join(format!("cubist-render-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mesh_path = dir.join("cube.obj");
        let png_path = dir.join("cube.png");
        cubist_io::write_mesh(&mesh_path, &cubist_mesh::shapes::cube(2), &cubist_io::WriteOptions::default())
            .unwrap();
        let args = Args {
            mesh: mesh_path.clone(),
            out: png_path.clone(),
            view: View::Front,
            size: Size { width: 40, height: 30 },
        };
        run(args, &Context { quiet: true }).unwrap();
        let bytes = std::fs::read(&png_path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        // IHDR holds width and height as big-endian u32 at bytes 16..24.
        assert_eq!(&bytes[16..24], &[0, 0, 0, 40, 0, 0, 0, 30]);

        let missing = dir.join("missing.ply");
        let args = Args { mesh: missing, out: png_path, view: View::Iso, size: Size { width: 8, height: 8 } };
        let err = format!("{:#}", run(args, &Context { quiet: true }).unwrap_err());
        assert!(err.contains("missing.ply"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
