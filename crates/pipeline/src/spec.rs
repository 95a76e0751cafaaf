//! [`Spec`]: the TOML pipeline description, section by section, with every default.
//!
//! Every struct rejects unknown keys (`deny_unknown_fields`), so a misspelt key is an error
//! naming the key and its line, never a silently ignored setting. `configs/reference.toml`
//! lists every field with its default; a test keeps the two in step.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// A whole pipeline: where the scan comes from, where the result goes, and each stage's
/// parameters. Only `[input] path` is required.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// The scan to process.
    pub input: InputSpec,
    /// Where the result goes.
    #[serde(default)]
    pub output: OutputSpec,
    /// Where stage outputs are cached.
    #[serde(default)]
    pub cache: CacheSpec,
    /// Cleaning (welding, degenerate and duplicate faces, unreferenced vertices).
    #[serde(default)]
    pub clean: CleanSpec,
    /// Decimation: the parameters of `cubist_decimate`, as its own [`cubist_decimate::Params`].
    /// When no target is given the pipeline aims for [`DEFAULT_TARGET_FACES`].
    #[serde(default)]
    pub decimate: cubist_decimate::Params,
    /// Cubic stylization of the coarse mesh: the parameters of `cubist_stylize`, as its own
    /// [`cubist_stylize::Params`] (`lambda`, tolerances, axis weights, regions, handles...),
    /// except that `acceleration` and `nonnegative_weights` default to
    /// [`DEFAULT_ACCELERATION`] and [`DEFAULT_NONNEGATIVE_WEIGHTS`] when the config leaves them
    /// out ([`crate::Config`] applies them; a `Spec` deserialised directly keeps the crate's
    /// defaults, the reference's).
    #[serde(default)]
    pub stylize: cubist_stylize::Params,
    /// Upsampling of the stylized coarse mesh back to the full scan.
    #[serde(default)]
    pub upsample: UpsampleSpec,
    /// The run report.
    #[serde(default)]
    pub report: ReportSpec,
    /// What a suspect result does to the run: warn, or stop.
    #[serde(default)]
    pub checks: ChecksSpec,
}

/// `[checks]`: what the run does with a suspect result. Neither field changes what a stage
/// computes, so neither is part of a cache key.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChecksSpec {
    /// Fail the run at the first stage that warns (stylization not converged, local steps not
    /// converged, a missed decimation target, lambda above the useful range). Default `false`:
    /// warn on standard error and in the report's `warnings`. `cubist run --strict` sets it.
    pub strict: bool,
    /// When decimation stops above [`MISSED_TARGET_FACTOR`] times its target (a triangle soup,
    /// locked non-manifold parts): `"stop"` (default) ends the run before the stylization, the
    /// expensive stage, with what to do; `"continue"` stylizes the mesh anyway.
    pub missed_target: MissedTarget,
}

/// How far above its target a decimation may stop before [`MissedTarget::Stop`] ends the
/// run: the stylization then costs at least this many times what the config asked for.
pub const MISSED_TARGET_FACTOR: f64 = 2.0;

/// [`ChecksSpec::missed_target`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissedTarget {
    /// End the run before the stylization.
    #[default]
    Stop,
    /// Warn and stylize anyway.
    Continue,
}

/// The face count decimation aims for when the config sets none of `target_faces`,
/// `target_ratio`, `max_error_rel`: 20,000 faces is where cubic stylization of a scan stays
/// interactive while keeping the shape's large features.
pub const DEFAULT_TARGET_FACES: usize = 20_000;

/// The pipeline's `stylize.acceleration` when the config sets none: Anderson acceleration
/// with `m = 5`, where `cubist_stylize` and `cubist stylize` default to the reference's plain
/// iteration: on the coarse meshes the pipeline stylizes it takes several times fewer outer
/// iterations to about the same energy (docs/stylization.md). `acceleration = "none"` gives the
/// reference's iteration.
pub const DEFAULT_ACCELERATION: cubist_stylize::Acceleration =
    cubist_stylize::Acceleration::Anderson { m: 5 };

/// The pipeline's `stylize.nonnegative_weights` when the config sets none: `true`, where
/// `cubist_stylize` defaults to the reference's signed cotangent weights. Decimated meshes
/// have many obtuse triangles, whose negative weights make the ARAP energy unbounded below:
/// the bunny decimated to 2,000 faces ends at ARAP energy -0.032 with signed weights, +0.022
/// clamped (docs/decisions.md).
pub const DEFAULT_NONNEGATIVE_WEIGHTS: bool = true;

/// `[input]`: one scan (`path`, for `cubist run`) or many (`paths`, `glob` and `[[input.scan]]`
/// entries, for `cubist batch`; see [`crate::batch`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputSpec {
    /// The mesh file (`.obj`, `.ply`, `.stl`), relative to the config's directory. Required
    /// unless the config names many inputs.
    #[serde(default)]
    pub path: PathBuf,
    /// A batch's scans, each relative to the config's directory; each at most once.
    #[serde(default)]
    pub paths: Vec<PathBuf>,
    /// A batch's scans by pattern (`scans/**/*.ply`: `*`, `?`, `[a-z]`, `**` for any depth),
    /// relative to the config's directory; matches in sorted order, hidden files left out.
    #[serde(default)]
    pub glob: Option<String>,
    /// Per-scan overrides: each entry a `path` (a scan of `paths` or `glob`, or one more scan)
    /// and dotted keys of the other tables (`stylize.lambda = 0.3`) that apply to it alone.
    #[serde(default)]
    pub scan: Vec<toml::Table>,
}

impl InputSpec {
    /// Whether the config names its inputs as a batch (`paths`, `glob` or `[[input.scan]]`).
    pub fn is_batch(&self) -> bool {
        !self.paths.is_empty() || self.glob.is_some() || !self.scan.is_empty()
    }
}

/// `[output]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// The result file, relative to the config's directory; its extension picks the format.
    /// Default: `dir/name`, that is `out/<input stem>-cubic.ply`. Missing directories are
    /// created.
    pub path: Option<PathBuf>,
    /// The folder of the results when `path` is not given (a batch's outputs), relative to
    /// the config's directory. Default `out`.
    pub dir: Option<PathBuf>,
    /// The file name of each result in `dir`: a template where `{stem}` is the input's file
    /// name without extension and `{parent}` the name of the folder holding it. Default
    /// [`DEFAULT_OUTPUT_NAME`]; its extension picks the format.
    pub name: Option<String>,
    /// `"binary"` (default: little-endian PLY, binary STL) or `"ascii"`. OBJ is always text.
    pub encoding: Encoding,
}

/// [`OutputSpec::name`] when the config gives none.
pub const DEFAULT_OUTPUT_NAME: &str = "{stem}-cubic.ply";

/// How an output file is encoded.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Encoding {
    /// Binary (little-endian PLY, binary STL).
    #[default]
    Binary,
    /// Text.
    Ascii,
}

/// `[cache]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CacheSpec {
    /// The cache directory, relative to the config's directory. Default: `.cubist-cache`
    /// beside the config.
    pub dir: Option<PathBuf>,
    /// Read and write the cache. Default `true`; `false` recomputes every stage and stores
    /// nothing.
    pub enabled: bool,
}

impl Default for CacheSpec {
    fn default() -> Self {
        Self { dir: None, enabled: true }
    }
}

/// `[clean]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CleanSpec {
    /// Vertex welding: `"off"` (default: a scan's vertices are already shared), `"exact"`
    /// (bit-identical positions, for STL soups) or `"relative"` (closer than
    /// `weld_tolerance`).
    pub weld: WeldMode,
    /// With `weld = "relative"`: the distance below which vertices merge, as a fraction of
    /// the bounding-box diagonal, in `[0, 0.1]`. Default `1e-6` (far below any scan's
    /// sampling, far above `f64` rounding).
    pub weld_tolerance: f64,
}

impl Default for CleanSpec {
    fn default() -> Self {
        Self { weld: WeldMode::Off, weld_tolerance: 1e-6 }
    }
}

/// Welding mode of [`CleanSpec`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WeldMode {
    /// No welding.
    #[default]
    Off,
    /// Merge bit-identical positions.
    Exact,
    /// Merge positions within `weld_tolerance` of the diagonal.
    Relative,
}

impl CleanSpec {
    /// The mesh crate's parameters.
    pub fn params(&self) -> cubist_mesh::CleanParams {
        let weld = match self.weld {
            WeldMode::Off => cubist_mesh::Weld::Off,
            WeldMode::Exact => cubist_mesh::Weld::Exact,
            WeldMode::Relative => cubist_mesh::Weld::Relative(self.weld_tolerance),
        };
        cubist_mesh::CleanParams { weld }
    }
}

/// `[upsample]`: the options of `cubist_upsample`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UpsampleSpec {
    /// Relative conditioning threshold `tau` of each split's affine fit, in `[0, 1]`; default
    /// `1e-3` (see `cubist_upsample::Params::regularization`).
    pub regularization: f64,
    /// `"kept"` (default: a vertex keeps the map its split gave it, which keeps creases sharp)
    /// or `"refit"` (the optional refinement: neighbours refit after each split, smoother and
    /// about eight times the fits).
    pub transform: Transform,
    /// Full-resolution refinement: this many stylization iterations on the full mesh,
    /// warm-started from the upsampled positions, with the `[stylize]` parameters. `0`
    /// (default) turns it off: on a million-face scan each iteration costs about as much as
    /// the whole coarse stylization, and factoring the full Laplacian dominates the run.
    pub refine_iterations: usize,
    /// The refinement stops earlier once `reldV` falls below this: finite and > 0, default
    /// `1e-4`, tighter than `[stylize] reldv_tolerance` because a warm start's `reldV` is small
    /// from its first step (see `cubist_upsample::Params::refine_tolerance`).
    pub refine_tolerance: f64,
}

impl Default for UpsampleSpec {
    fn default() -> Self {
        let p = cubist_upsample::Params::default();
        Self {
            refine_iterations: p.refine_iterations,
            refine_tolerance: p.refine_tolerance,
            regularization: p.regularization,
            transform: match p.transform {
                cubist_upsample::TransformUpdate::Kept => Transform::Kept,
                cubist_upsample::TransformUpdate::Refit => Transform::Refit,
            },
        }
    }
}

/// Transform update rule of [`UpsampleSpec`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Transform {
    /// `cubist_upsample::TransformUpdate::Kept`.
    #[default]
    Kept,
    /// `cubist_upsample::TransformUpdate::Refit`.
    Refit,
}

impl UpsampleSpec {
    /// The upsampler's parameters; the refinement uses the `[stylize]` parameters.
    pub fn params(&self, stylize: &cubist_stylize::Params) -> cubist_upsample::Params {
        cubist_upsample::Params {
            refine_iterations: self.refine_iterations,
            refine_tolerance: self.refine_tolerance,
            refine_stylize: stylize.clone(),
            regularization: self.regularization,
            transform: match self.transform {
                Transform::Kept => cubist_upsample::TransformUpdate::Kept,
                Transform::Refit => cubist_upsample::TransformUpdate::Refit,
            },
        }
    }
}

/// `[report]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportSpec {
    /// Write the JSON run report here (relative to the config's directory); default none.
    /// `cubist run --report FILE` takes precedence.
    pub path: Option<PathBuf>,
    /// Write a before/after preview here when the write stage runs (relative to the config's
    /// directory): one PNG with the cleaned input on the left and the result on the right,
    /// shaded by `cubist render`'s renderer with the same camera; default none.
    pub preview: Option<PathBuf>,
    /// The preview's camera: `front`, `back`, `left`, `right`, `top`, `bottom` or `iso`
    /// (default, three faces of a cube at once).
    pub preview_view: String,
}

impl Default for ReportSpec {
    fn default() -> Self {
        Self { path: None, preview: None, preview_view: "iso".to_owned() }
    }
}
