//! [`Spec`]: the TOML pipeline description, section by section, with every default.
//!
//! Every struct rejects unknown keys (`deny_unknown_fields`), so a misspelt key is an error
//! naming the key and its line, never a silently ignored setting. `configs/reference.toml`
//! lists every field with its default; a test keeps the two in step.

use std::path::PathBuf;

use crate::Stage;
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
    /// except that the keys the config leaves out take their values from
    /// [`cubist_stylize::Params::for_decimated`] (Anderson acceleration, non-negative weights)
    /// instead of the crate's defaults, the reference's ([`crate::Config`] applies them; a
    /// `Spec` deserialised directly keeps the crate's defaults).
    #[serde(default)]
    pub stylize: cubist_stylize::Params,
    /// Upsampling of the stylized coarse mesh back to the full scan.
    #[serde(default)]
    pub upsample: UpsampleSpec,
    /// The optional full-resolution refinement of the upsampled result.
    #[serde(default)]
    pub refine: RefineSpec,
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
}

impl Default for UpsampleSpec {
    fn default() -> Self {
        let p = cubist_upsample::Params::default();
        Self {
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
    /// The upsampler's parameters.
    pub fn params(&self) -> cubist_upsample::Params {
        cubist_upsample::Params {
            regularization: self.regularization,
            transform: match self.transform {
                Transform::Kept => cubist_upsample::TransformUpdate::Kept,
                Transform::Refit => cubist_upsample::TransformUpdate::Refit,
            },
        }
    }
}

/// `[refine]`: a few stylization iterations on the full mesh, warm-started from the upsampled
/// positions, with the `[stylize]` parameters, to add what the coarse level could not express
/// (\[MS11\]'s local re-solve while refining plays this role). Off by default: on a
/// million-face scan each iteration costs about as much as the whole coarse stylization, and
/// factoring the full Laplacian dominates the run (`docs/upsampling.md` measures what it buys).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RefineSpec {
    /// At most this many iterations; `0` (default) turns the stage off.
    pub iterations: usize,
    /// Stop earlier once `reldV` (the step's largest move relative to the largest displacement
    /// from the rest shape) falls below this: finite and > 0, default [`DEFAULT_REFINE_TOLERANCE`].
    /// Tighter than the stylization's own `1e-3` because a warm start begins with the whole
    /// displacement already made, so its `reldV` is small from the first step: at `1e-3` the
    /// refinement of rocker-arm.obj upsampled from 20k faces stopped before it had moved the
    /// result, at `1e-4` it took 29 iterations and moved it most of the way to the converged
    /// direct stylization (`docs/upsampling.md`).
    pub tolerance: f64,
}

/// Default [`RefineSpec::tolerance`].
pub const DEFAULT_REFINE_TOLERANCE: f64 = 1e-4;

impl Default for RefineSpec {
    fn default() -> Self {
        Self { iterations: 0, tolerance: DEFAULT_REFINE_TOLERANCE }
    }
}

impl RefineSpec {
    /// The stylization the refinement runs: `stylize` capped at [`Self::iterations`] and
    /// stopped at [`Self::tolerance`].
    pub fn params(&self, stylize: &cubist_stylize::Params) -> cubist_stylize::Params {
        cubist_stylize::Params {
            max_iterations: self.iterations,
            reldv_tolerance: self.tolerance,
            ..stylize.clone()
        }
    }
}

impl Spec {
    /// Whether `stage` does anything under this spec: the refine stage runs only with
    /// `[refine] iterations > 0`; a stage that does not run is neither computed nor cached.
    pub fn runs(&self, stage: Stage) -> bool {
        stage != Stage::Refine || self.refine.iterations > 0
    }

    /// The stages whose outputs `stage` reads under this spec: [`Stage::deps`], where a stage
    /// that does not run stands aside for its own first input (without a refinement, the
    /// write stage reads the upsampled mesh).
    pub fn deps(&self, stage: Stage) -> Vec<Stage> {
        stage.deps().iter().map(|&d| if self.runs(d) { d } else { self.deps(d)[0] }).collect()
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
