//! Checks of every value before any work starts, gathered rather than stopping at the first,
//! each naming its field. Ranges are the ones documented on each stage crate's `Params`.

use crate::config::Config;
use crate::error::Problem;

/// What is known about the input without running the pipeline (from the cache or a parse).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InputInfo {
    /// Vertices of the input file.
    pub n_vertices: usize,
    /// Faces of the input file.
    pub n_faces: usize,
}

fn range(problems: &mut Vec<Problem>, field: &str, value: f64, ok: bool, expected: &str) {
    if !ok {
        problems.push(Problem::field(field, format!("{value} is out of range (expected {expected})")));
    }
}

/// Every problem visible from the config alone (and the input's existence).
pub fn static_problems(c: &Config) -> Vec<Problem> {
    let mut p = Vec::new();
    let s = &c.spec;

    let input = c.input_path();
    if let Err(e) = cubist_io::Format::from_path(&input) {
        p.push(Problem::field("input.path", e.to_string()));
    } else {
        match std::fs::metadata(&input) {
            Ok(m) if m.is_file() => {}
            Ok(_) => p.push(Problem::field("input.path", format!("{} is not a file", input.display()))),
            Err(e) => p.push(Problem::field("input.path", format!("cannot read {}: {e}", input.display()))),
        }
    }
    let output = c.output_path();
    if let Err(e) = cubist_io::Format::from_path(&output) {
        p.push(Problem::field("output.path", e.to_string()));
    }
    // No file the run writes may be one it reads or another it writes, by any name.
    for e in c.file_plan().conflicts() {
        let field = match &e {
            cubist_io::Error::Clobber { path, .. } | cubist_io::Error::Io { path, .. } => c.field_of(path),
            _ => "output.path",
        };
        p.push(Problem::field(field, e.to_string()));
    }
    if s.cache.dir.as_ref().is_some_and(|d| d.as_os_str().is_empty()) {
        p.push(Problem::field("cache.dir", "is empty; leave it out for .cubist-cache beside the config"));
    } else if s.cache.enabled
        && let Ok(m) = std::fs::metadata(c.cache_dir())
        && !m.is_dir()
    {
        p.push(Problem::field(
            "cache.dir",
            format!("{} is a file, not a directory", c.cache_dir().display()),
        ));
    }

    if s.report.preview_view.parse::<cubist_render::View>().is_err() {
        p.push(Problem::field(
            "report.preview_view",
            format!(
                "unknown view {:?} (expected front, back, left, right, top, bottom or iso)",
                s.report.preview_view
            ),
        ));
    }
    if let Some(preview) = &s.report.preview
        && preview.extension().is_none_or(|e| !e.eq_ignore_ascii_case("png"))
    {
        p.push(Problem::field("report.preview", format!("{} is not a .png file", preview.display())));
    }

    let t = s.clean.weld_tolerance;
    range(&mut p, "clean.weld_tolerance", t, (0.0..=0.1).contains(&t), "[0, 0.1]");

    let d = &s.decimate;
    if let Some(r) = d.target_ratio {
        range(&mut p, "decimate.target_ratio", r, r > 0.0 && r <= 1.0, "(0, 1]");
    }
    if let Some(e) = d.max_error_rel {
        range(&mut p, "decimate.max_error_rel", e, e > 0.0 && e.is_finite(), "a finite number > 0");
    }
    if d.target_faces == Some(0) {
        p.push(Problem::field("decimate.target_faces", "0 is out of range (expected >= 1)"));
    }
    let w = d.boundary_weight;
    range(&mut p, "decimate.boundary_weight", w, w >= 0.0 && w.is_finite(), "a finite number >= 0");
    let a = d.max_normal_turn_deg;
    range(&mut p, "decimate.max_normal_turn_deg", a, a > 0.0 && a <= 180.0, "(0, 180]");
    let q = d.min_quality;
    range(&mut p, "decimate.min_quality", q, (0.0..1.0).contains(&q), "[0, 1)");
    if p.iter().all(|x| !x.at.starts_with("decimate.")) {
        // Anything the crate checks that the list above misses.
        if let Err(e) = crate::stages::decimate_params(s).validate() {
            p.push(Problem::field("decimate", e.to_string()));
        }
    }

    let st = &s.stylize;
    let before = p.len();
    let nonneg = |x: f64| x.is_finite() && x >= 0.0;
    let pos = |x: f64| x.is_finite() && x > 0.0;
    range(&mut p, "stylize.lambda", st.lambda, nonneg(st.lambda), "a finite number >= 0");
    range(&mut p, "stylize.rho0", st.rho0, pos(st.rho0), "a finite number > 0");
    range(&mut p, "stylize.abstol", st.abstol, pos(st.abstol), "a finite number > 0");
    range(&mut p, "stylize.reltol", st.reltol, pos(st.reltol), "a finite number > 0");
    range(&mut p, "stylize.mu", st.mu, st.mu.is_finite() && st.mu > 1.0, "a finite number > 1");
    range(&mut p, "stylize.tau", st.tau, st.tau.is_finite() && st.tau > 1.0, "a finite number > 1");
    range(
        &mut p,
        "stylize.reldv_tolerance",
        st.reldv_tolerance,
        pos(st.reldv_tolerance),
        "a finite number > 0",
    );
    if st.max_iterations == 0 {
        p.push(Problem::field("stylize.max_iterations", "0 is out of range (expected >= 1)"));
    }
    if st.max_admm_iterations == 0 {
        p.push(Problem::field("stylize.max_admm_iterations", "0 is out of range (expected >= 1)"));
    }
    if p.len() == before
        && let Err(e) = st.validate()
    {
        p.push(Problem::field("stylize", e.to_string()));
    }

    let r = s.upsample.regularization;
    range(&mut p, "upsample.regularization", r, (0.0..=1.0).contains(&r), "[0, 1]");
    if p.iter().all(|x| !x.at.starts_with("upsample."))
        && let Err(e) = s.upsample.params().validate()
    {
        p.push(Problem::field("upsample", e.to_string()));
    }
    let t = s.refine.tolerance;
    range(&mut p, "refine.tolerance", t, pos(t), "a finite number > 0");
    p
}

/// Problems that need the input's counts.
pub fn input_problems(_c: &Config, info: &InputInfo) -> Vec<Problem> {
    let mut p = Vec::new();
    if info.n_faces == 0 {
        p.push(Problem::field("input.path", "the input mesh has no faces"));
    }
    p
}
