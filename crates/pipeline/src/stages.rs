//! What each stage computes, its canonical parameters, and how its output is cached.

use std::ops::ControlFlow;
use std::path::Path;

use cubist_mesh::{History, TriMesh};

use crate::codec::{Reader, Writer};
use crate::report::Counts;
use crate::spec::{DEFAULT_TARGET_FACES, Spec};
use crate::{Error, Stage};

/// A stage's output, held in memory during a run.
#[derive(Debug, Clone)]
pub enum Artifact {
    /// The mesh as read.
    Loaded(TriMesh),
    /// The cleaned mesh and the cleaning report.
    Cleaned {
        /// The mesh.
        mesh: TriMesh,
        /// `cubist_mesh::CleanReport` as JSON.
        report: serde_json::Value,
    },
    /// The decimated mesh, its history and the decimation report.
    Decimated {
        /// The coarse mesh.
        coarse: TriMesh,
        /// The collapse history.
        history: History,
        /// `cubist_decimate::Report` as JSON.
        report: serde_json::Value,
    },
    /// The stylized coarse positions and the stylization report.
    Stylized {
        /// Positions of the coarse mesh's vertices.
        positions: Vec<[f64; 3]>,
        /// `cubist_stylize::Report` as JSON.
        report: serde_json::Value,
    },
    /// The full-resolution result.
    Upsampled {
        /// The full mesh with upsampled positions.
        mesh: TriMesh,
        /// Upsampling counts as JSON.
        report: serde_json::Value,
    },
    /// The refined full-resolution result.
    Refined {
        /// The full mesh with refined positions.
        mesh: TriMesh,
        /// `cubist_stylize::Report` of the refinement as JSON.
        report: serde_json::Value,
    },
    /// The file was written.
    Written {
        /// Faces written.
        faces: usize,
        /// Vertices written.
        vertices: usize,
    },
}

/// The decimation parameters a spec stands for: its `[decimate]` table, with
/// [`DEFAULT_TARGET_FACES`] when it sets no target.
pub fn decimate_params(spec: &Spec) -> cubist_decimate::Params {
    let mut p = spec.decimate.clone();
    if p.target_faces.is_none() && p.target_ratio.is_none() && p.max_error_rel.is_none() {
        p.target_faces = Some(DEFAULT_TARGET_FACES);
    }
    p
}

/// The canonical parameter bytes of a stage (see [`crate::key`]). Only what changes the
/// stage's output is included: paths are not (the input enters keys by its content hash).
pub fn params_bytes(stage: Stage, spec: &Spec) -> Vec<u8> {
    match stage {
        Stage::Load => Vec::new(),
        Stage::Clean => crate::key::canonical_bytes(&spec.clean),
        Stage::Decimate => crate::key::canonical_bytes(&decimate_params(spec)),
        // `cubist_stylize::Params` is only `Deserialize`. Its `Debug` text is canonical enough:
        // derived field by field in declaration order, with every default filled in, and a
        // float's `Debug` is its shortest round-trip decimal, so two floats with different bits
        // print differently (as `to_bits` would distinguish them).
        Stage::Stylize => format!("{:?}", spec.stylize).into_bytes(),
        Stage::Upsample => crate::key::canonical_bytes(&spec.upsample),
        // The refinement runs the stylizer with the `[stylize]` parameters, capped.
        Stage::Refine => format!("{:?}", spec.refine.params(&spec.stylize)).into_bytes(),
        Stage::Write => crate::key::canonical_bytes(&spec.output.encoding),
    }
}

/// Encodes a cacheable artifact. `inputs` are the artifacts of [`Stage::decode_deps`] of
/// its stage, in order; what they already hold is not stored again (see there).
pub fn encode(a: &Artifact, counts: &Counts, inputs: &[&Artifact]) -> Vec<u8> {
    let mut w = Writer::default();
    w.json(counts);
    // The mesh every later stage's rest shape or faces come from.
    let cleaned = match inputs.first() {
        Some(Artifact::Cleaned { mesh, .. }) => Some(mesh),
        _ => None,
    };
    match a {
        Artifact::Loaded(m) => w.mesh(m),
        Artifact::Cleaned { mesh, report } => {
            let same = matches!(inputs.first(), Some(Artifact::Loaded(input)) if input == mesh);
            w.u64(u64::from(!same));
            if !same {
                w.mesh(mesh);
            }
            w.json(report);
        }
        Artifact::Decimated { coarse, history, report } => {
            w.mesh(coarse);
            w.history(history, cleaned, coarse);
            w.json(report);
        }
        Artifact::Stylized { positions, report } => {
            w.positions(positions);
            w.json(report);
        }
        Artifact::Upsampled { mesh, report } | Artifact::Refined { mesh, report } => {
            let same_faces = cleaned.is_some_and(|c| c.faces() == mesh.faces());
            w.u64(u64::from(!same_faces));
            if same_faces {
                w.positions(mesh.positions());
            } else {
                w.mesh(mesh);
            }
            w.json(report);
        }
        Artifact::Written { .. } => {}
    }
    w.buf
}

/// Decodes `stage`'s payload against the artifacts of its [`Stage::decode_deps`].
///
/// # Errors
/// What is inconsistent, as text (the caller treats it as a corrupt entry).
pub fn decode(stage: Stage, payload: &[u8], inputs: &[&Artifact]) -> Result<(Artifact, Counts), String> {
    let mut r = Reader::new(payload);
    let counts: Counts = serde_json::from_value(r.json()?).map_err(|e| format!("invalid counts: {e}"))?;
    let cleaned = match inputs.first() {
        Some(Artifact::Cleaned { mesh, .. }) => Some(mesh),
        _ => None,
    };
    let needs_cleaned =
        || cleaned.ok_or_else(|| format!("internal: the {stage} entry needs the cleaned mesh"));
    // A full-resolution mesh: its positions, on the cleaned mesh's faces unless it stores its own.
    let full_mesh = |r: &mut Reader| -> Result<TriMesh, String> {
        if r.u64()? == 1 {
            return r.mesh();
        }
        let positions = r.positions()?;
        TriMesh::new(positions, needs_cleaned()?.faces().to_vec()).map_err(|e| format!("invalid mesh: {e}"))
    };
    let a = match stage {
        Stage::Load => Artifact::Loaded(r.mesh()?),
        Stage::Clean => {
            let mesh = if r.u64()? == 1 {
                r.mesh()?
            } else {
                match inputs.first() {
                    Some(Artifact::Loaded(m)) => m.clone(),
                    _ => return Err("internal: the clean entry needs the loaded mesh".into()),
                }
            };
            Artifact::Cleaned { mesh, report: r.json()? }
        }
        Stage::Decimate => {
            let coarse = r.mesh()?;
            let history = r.history(needs_cleaned()?, &coarse)?;
            if history.n_coarse_faces() != coarse.n_faces()
                || history.n_coarse_vertices() != coarse.n_vertices()
            {
                return Err("history and coarse mesh disagree".into());
            }
            Artifact::Decimated { coarse, history, report: r.json()? }
        }
        Stage::Stylize => Artifact::Stylized { positions: r.positions()?, report: r.json()? },
        Stage::Upsample => Artifact::Upsampled { mesh: full_mesh(&mut r)?, report: r.json()? },
        Stage::Refine => Artifact::Refined { mesh: full_mesh(&mut r)?, report: r.json()? },
        Stage::Write => return Err("the write stage is not cached".into()),
    };
    r.finish()?;
    Ok((a, counts))
}

/// The counts of a stage's output, given its inputs.
pub fn counts(a: &Artifact, faces_in: Option<usize>) -> Counts {
    let mut c = Counts { faces_in, ..Counts::default() };
    match a {
        Artifact::Loaded(m) => {
            c.faces_out = Some(m.n_faces());
            c.vertices_out = Some(m.n_vertices());
        }
        Artifact::Cleaned { mesh, .. } => {
            c.faces_out = Some(mesh.n_faces());
            c.vertices_out = Some(mesh.n_vertices());
        }
        Artifact::Decimated { coarse, history, .. } => {
            c.faces_out = Some(coarse.n_faces());
            c.vertices_out = Some(coarse.n_vertices());
            c.iterations = Some(history.len());
        }
        Artifact::Stylized { positions, report } => {
            c.faces_out = faces_in;
            c.vertices_out = Some(positions.len());
            c.iterations = report["iterations"].as_u64().map(|n| n as usize);
            c.energy = report["energy"].as_f64();
        }
        Artifact::Upsampled { mesh, report } => {
            c.faces_out = Some(mesh.n_faces());
            c.vertices_out = Some(mesh.n_vertices());
            c.iterations = report["splits"].as_u64().map(|n| n as usize);
        }
        Artifact::Refined { mesh, report } => {
            c.faces_out = Some(mesh.n_faces());
            c.vertices_out = Some(mesh.n_vertices());
            c.iterations = report["iterations"].as_u64().map(|n| n as usize);
            c.energy = report["energy"].as_f64();
        }
        Artifact::Written { faces, vertices } => {
            c.faces_out = Some(*faces);
            c.vertices_out = Some(*vertices);
        }
    }
    c
}

/// Faces of an artifact's mesh, where it has one.
pub fn faces_of(a: &Artifact) -> Option<usize> {
    match a {
        Artifact::Loaded(m) | Artifact::Cleaned { mesh: m, .. } => Some(m.n_faces()),
        Artifact::Decimated { coarse, .. } => Some(coarse.n_faces()),
        Artifact::Stylized { .. } => None,
        Artifact::Upsampled { mesh, .. } | Artifact::Refined { mesh, .. } => Some(mesh.n_faces()),
        Artifact::Written { faces, .. } => Some(*faces),
    }
}

/// The stage's detail report (JSON), for the run report.
pub fn detail(a: &Artifact) -> serde_json::Value {
    match a {
        Artifact::Cleaned { report, .. }
        | Artifact::Decimated { report, .. }
        | Artifact::Stylized { report, .. }
        | Artifact::Upsampled { report, .. }
        | Artifact::Refined { report, .. } => report.clone(),
        _ => serde_json::Value::Null,
    }
}

/// Reads and parses the input (the load stage).
///
/// # Errors
/// The reader's error, naming the file and place.
pub fn load(path: &Path) -> Result<Artifact, Error> {
    let mesh = cubist_io::read_mesh(path)?;
    // Refused here, before anything is cached: no later stage can use a mesh without faces.
    cubist_io::require_faces(&mesh, path, "stylize")?;
    Ok(Artifact::Loaded(mesh))
}

/// The clean stage. An unwelded input (a soup, or a surface split along seams) gets a warning
/// with the fix, since the decimator cannot collapse across its open edges.
pub fn clean(spec: &Spec, loaded: &Artifact) -> Result<Artifact, Error> {
    let Artifact::Loaded(mesh) = loaded else { return Err(wrong(Stage::Clean)) };
    let c = cubist_mesh::clean(mesh, &spec.clean.params());
    let mut report = to_json(&c.report);
    if spec.clean.weld == crate::spec::WeldMode::Off
        && let Some(seams) = cubist_mesh::Seams::find(&c.mesh).filter(cubist_mesh::Seams::should_weld)
    {
        report["warnings"] = serde_json::json!([format!("the input {}", seams.advice())]);
    }
    Ok(Artifact::Cleaned { mesh: c.mesh, report })
}

/// The `warnings` a stage recorded in its detail report.
pub fn warnings(detail: &serde_json::Value) -> Vec<String> {
    detail["warnings"]
        .as_array()
        .map(|a| a.iter().filter_map(|w| w.as_str().map(str::to_owned)).collect())
        .unwrap_or_default()
}

/// Replaces the `warnings` of a computed stage's detail by `inherited` (its inputs') followed
/// by its own, each named by the stage that raised it, without repeats.
pub fn settle_warnings(a: &mut Artifact, stage: Stage, inherited: Vec<String>) {
    let report = match a {
        Artifact::Cleaned { report, .. }
        | Artifact::Decimated { report, .. }
        | Artifact::Stylized { report, .. }
        | Artifact::Upsampled { report, .. }
        | Artifact::Refined { report, .. } => report,
        Artifact::Loaded(_) | Artifact::Written { .. } => return,
    };
    let mut all = inherited;
    for w in warnings(report) {
        let w = format!("{stage} stage: {w}");
        if !all.contains(&w) {
            all.push(w);
        }
    }
    if let Some(map) = report.as_object_mut() {
        if all.is_empty() {
            map.remove("warnings");
        } else {
            map.insert("warnings".into(), serde_json::json!(all));
        }
    }
}

/// Why the stylization should not run on this decimation: it stopped above
/// [`crate::spec::MISSED_TARGET_FACTOR`] times its target. `None` when it is close enough.
pub fn far_above_target(decimated: &Artifact) -> Option<String> {
    let Artifact::Decimated { report, .. } = decimated else { return None };
    let faces = report["faces"].as_f64()?;
    let target = report["target_faces"].as_f64().filter(|&t| t > 0.0)?;
    (faces > crate::spec::MISSED_TARGET_FACTOR * target).then(|| {
        format!(
            "stopped at {faces} faces, more than {}x its target of {target}, so the stylization would cost \
             that much more than asked; fix the input (see the warning above), or set \
             [checks] missed_target = \"continue\" (--set checks.missed_target=continue) to stylize it anyway",
            crate::spec::MISSED_TARGET_FACTOR
        )
    })
}

/// The decimate stage.
pub fn decimate(
    spec: &Spec,
    cleaned: &Artifact,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Artifact, Error> {
    let Artifact::Cleaned { mesh, .. } = cleaned else { return Err(wrong(Stage::Decimate)) };
    let d = cubist_decimate::decimate(mesh, &decimate_params(spec), progress)
        .map_err(|e| Error::Stage { stage: Stage::Decimate, message: e.to_string() })?;
    let mut report = to_json(&d.report);
    if let Some(shortfall) = d.report.shortfall_on(mesh) {
        report["warnings"] = serde_json::json!([shortfall]);
    }
    if d.report.kept_input() {
        report["note"] = serde_json::json!(format!(
            "the input's {} faces are at or below the target of {}: kept as they are",
            d.report.input_faces, d.report.target_faces
        ));
    }
    Ok(Artifact::Decimated { coarse: d.coarse, history: d.history, report })
}

/// The stylize stage, on the coarse mesh.
pub fn stylize(
    spec: &Spec,
    decimated: &Artifact,
    progress: &mut dyn FnMut(&cubist_stylize::IterationInfo) -> ControlFlow<()>,
) -> Result<Artifact, Error> {
    let Artifact::Decimated { coarse, .. } = decimated else { return Err(wrong(Stage::Stylize)) };
    let err = |e: cubist_stylize::Error| Error::Stage { stage: Stage::Stylize, message: e.to_string() };
    let s = cubist_stylize::Stylizer::new(coarse, &spec.stylize).map_err(err)?;
    let mut stopped = false;
    let out = s.run(None, &mut watch(progress, &mut stopped)).map_err(err)?;
    if stopped {
        return Err(Error::Interrupted { stage: Stage::Stylize });
    }
    let mut report = to_json(&out.report);
    let mut warnings = spec.stylize.warnings();
    warnings.extend(out.report.warnings(&spec.stylize));
    if !warnings.is_empty() {
        report["warnings"] = serde_json::json!(warnings);
    }
    Ok(Artifact::Stylized { positions: out.positions, report })
}

/// The upsample stage.
pub fn upsample(
    spec: &Spec,
    decimated: &Artifact,
    stylized: &Artifact,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Artifact, Error> {
    let (Artifact::Decimated { coarse, history, .. }, Artifact::Stylized { positions, .. }) =
        (decimated, stylized)
    else {
        return Err(wrong(Stage::Upsample));
    };
    let err = |e: String| Error::Stage { stage: Stage::Upsample, message: e };
    let up = cubist_upsample::upsample(history, coarse, positions, &spec.upsample.params(), progress)
        .map_err(|e| err(e.to_string()))?;
    let r = &up.report;
    let report = serde_json::json!({
        "splits": r.n_splits,
        "fits": r.n_fits,
        "regularized": r.n_regularized,
        "degenerate": r.n_degenerate,
        "working_bytes": r.working_bytes,
    });
    let mesh = up.into_mesh().map_err(|e| err(e.to_string()))?;
    Ok(Artifact::Upsampled { mesh, report })
}

/// The refine stage: [`refine`] from the upsampled positions on the cleaned input.
pub fn refine_stage(
    spec: &Spec,
    upsampled: &Artifact,
    cleaned: &Artifact,
    progress: &mut dyn FnMut(&cubist_stylize::IterationInfo) -> ControlFlow<()>,
) -> Result<Artifact, Error> {
    let (Artifact::Upsampled { mesh: start, .. }, Artifact::Cleaned { mesh: rest, .. }) =
        (upsampled, cleaned)
    else {
        return Err(wrong(Stage::Refine));
    };
    let params = spec.refine.params(&spec.stylize);
    let mut stopped = false;
    let out = refine(rest, start.positions(), &params, &mut watch(progress, &mut stopped))
        .map_err(|e| Error::Stage { stage: Stage::Refine, message: e.to_string() })?;
    if stopped {
        return Err(Error::Interrupted { stage: Stage::Refine });
    }
    let mut report = to_json(&out.report);
    // Stopping at the iteration cap is the point of a short refinement, not a suspect result;
    // what else the stylizer flags (unconverged local steps) still warns.
    let warnings = cubist_stylize::Report { converged: true, ..out.report.clone() }.warnings(&params);
    if !warnings.is_empty() {
        report["warnings"] = serde_json::json!(warnings);
    }
    let mesh = start
        .with_positions(out.positions)
        .map_err(|e| Error::Stage { stage: Stage::Refine, message: e.to_string() })?;
    Ok(Artifact::Refined { mesh, report })
}

/// The full-resolution refinement: `params` (a stylization capped by [`RefineSpec::params`])
/// run on the full `rest` mesh, warm-started from `start` (its upsampled positions, in the
/// same vertex order). `cubist upsample --refine` runs this too.
///
/// [`RefineSpec::params`]: crate::spec::RefineSpec::params
///
/// # Errors
/// The stylizer's: a Laplacian that cannot be factored, a wrong count of start positions.
pub fn refine(
    rest: &TriMesh,
    start: &[[f64; 3]],
    params: &cubist_stylize::Params,
    progress: &mut dyn FnMut(&cubist_stylize::IterationInfo) -> ControlFlow<()>,
) -> Result<cubist_stylize::Stylized, cubist_stylize::Error> {
    cubist_stylize::Stylizer::new(rest, params)?.run(Some(start), progress)
}

/// `progress`, noting in `stopped` whether it stopped the run.
fn watch<'a>(
    progress: &'a mut dyn FnMut(&cubist_stylize::IterationInfo) -> ControlFlow<()>,
    stopped: &'a mut bool,
) -> impl FnMut(&cubist_stylize::IterationInfo) -> ControlFlow<()> + 'a {
    move |info| {
        let flow = progress(info);
        *stopped |= flow.is_break();
        flow
    }
}

/// The mesh the write stage writes, from the last computing stage's artifact.
pub fn result_mesh(last: &Artifact) -> Result<&TriMesh, Error> {
    match last {
        Artifact::Upsampled { mesh, .. } | Artifact::Refined { mesh, .. } => Ok(mesh),
        _ => Err(wrong(Stage::Write)),
    }
}

/// Creates the missing directories above a file the write stage is about to write.
fn create_parent_dir(path: &Path, action: &'static str) -> Result<(), Error> {
    match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(dir) => std::fs::create_dir_all(dir).map_err(|source| Error::Io {
            path: dir.to_path_buf(),
            action,
            source,
        }),
        None => Ok(()),
    }
}

/// The write stage: creates missing directories and writes atomically.
pub fn write(spec: &Spec, path: &Path, mesh: &TriMesh) -> Result<Artifact, Error> {
    create_parent_dir(path, "create the output directory")?;
    let opts = match spec.output.encoding {
        crate::spec::Encoding::Binary => cubist_io::WriteOptions::default(),
        crate::spec::Encoding::Ascii => cubist_io::WriteOptions {
            ply_encoding: cubist_io::PlyEncoding::Ascii,
            stl_encoding: cubist_io::StlEncoding::Ascii,
        },
    };
    cubist_io::write_mesh(path, mesh, &opts)?;
    Ok(Artifact::Written { faces: mesh.n_faces(), vertices: mesh.n_vertices() })
}

/// The before/after preview of the write stage: `before` and `after` side by side in one PNG,
/// one camera fitted to both so their sizes compare, written atomically.
pub fn preview(spec: &Spec, path: &Path, before: &TriMesh, after: &TriMesh) -> Result<(), Error> {
    let stage_error = |message: String| Error::Stage { stage: Stage::Write, message };
    let view = spec
        .report
        .preview_view
        .parse::<cubist_render::View>()
        .map_err(|e| stage_error(format!("report.preview_view: {e}")))?;
    let params = cubist_render::RenderParams { view, ..Default::default() };
    let image = cubist_render::render_side_by_side(&[before, after], &params)
        .map_err(|e| stage_error(format!("rendering the preview {}: {e}", path.display())))?;
    let mut png = Vec::new();
    image.write_png(&mut png).map_err(|e| stage_error(format!("encoding the preview: {e}")))?;
    create_parent_dir(path, "create the preview's directory")?;
    cubist_io::write_atomically(path, |w| std::io::Write::write_all(w, &png))?;
    Ok(())
}

fn wrong(stage: Stage) -> Error {
    // The executor hands each stage its dependencies' artifacts; a mismatch is a bug.
    Error::Stage { stage, message: "internal error: unexpected input artifact".into() }
}

fn to_json<T: serde::Serialize>(v: &T) -> serde_json::Value {
    serde_json::to_value(v).unwrap_or(serde_json::Value::Null)
}
