//! `run`: the TOML pipeline with its cache, as `cubist run`.

use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::Value;

use crate::convert;
use crate::errors::{self, Failure, input_error};
use crate::interrupt::{Stop, interruptible};
use cubist_pipeline::{Config, Observer, RunOptions, Stage};

/// Keeps the run's warnings, to issue them as Python warnings once the GIL is held again,
/// and stops the run after Ctrl-C.
struct Watch<'a> {
    warnings: Vec<String>,
    stop: &'a Stop,
}

impl Observer for Watch<'_> {
    fn warning(&mut self, message: &str) {
        self.warnings.push(message.to_owned());
    }

    fn interrupted(&mut self) -> bool {
        self.stop.requested()
    }
}

/// A JSON value as a TOML value; `at` names it in messages.
fn toml_value(at: &str, value: Value) -> PyResult<toml::Value> {
    toml::Value::try_from(value).map_err(|e| input_error(format!("{at}: not a TOML value ({e})")))
}

/// `key=value` assignments (the command line's `--set`) from the keyword overrides: a key
/// with a dot is a dotted path, a dict value sets each of its entries under its key.
fn assignments(key: &str, value: Value, out: &mut Vec<String>) -> PyResult<()> {
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                assignments(&format!("{key}.{k}"), v, out)?;
            }
        }
        other => out.push(format!("{key}={}", toml_value(key, other)?)),
    }
    Ok(())
}

fn stage(name: &str, value: Option<String>) -> PyResult<Option<Stage>> {
    value.map(|s| s.parse::<Stage>().map_err(|e| input_error(format!("{name}: {e}")))).transpose()
}

/// Runs a pipeline (load, clean, decimate, stylize, upsample, write) as ``cubist run`` does,
/// each stage's output cached under a content key so that a second run with one parameter
/// changed recomputes only the stages it affects.
///
/// ``config`` is the path of a TOML config (relative paths in it resolve against its
/// directory) or a dict of the same tables (relative paths resolve against the working
/// directory), e.g. ``{"input": {"path": "scan.ply"}, "decimate": {"target_faces": 5000}}``.
/// Keyword overrides apply on top, type-checked as ``--set``: ``stylize={"lambda": 0.4}`` or
/// ``**{"stylize.lambda": 0.4}``. ``from_stage`` recomputes that stage and the later ones,
/// ``until`` stops after a stage, ``force`` recomputes everything, ``threads`` sets the
/// worker count (default all cores or ``RAYON_NUM_THREADS``).
///
/// Returns the run report as a dict (what ``--report`` writes; also written to
/// ``[report] path`` when the config sets it). Warnings are also issued as ``UserWarning``s.
/// Raises ``InputError`` listing every problem of an invalid config. The GIL is released
/// while it runs; Ctrl-C stops it before its next stage or at the next stylize or refine
/// iteration, caching and writing nothing of that stage, and raises ``KeyboardInterrupt``.
#[pyfunction]
#[pyo3(signature = (config, *, from_stage=None, until=None, force=false, threads=None, **overrides))]
pub fn run<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyAny>,
    from_stage: Option<String>,
    until: Option<String>,
    force: bool,
    threads: Option<usize>,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut sets = Vec::new();
    for (key, value) in convert::options("run", overrides)? {
        assignments(&key, value, &mut sets)?;
    }
    let config = if let Ok(d) = config.cast::<PyDict>() {
        let table = toml_value("config", convert::to_json("config", d.as_any())?)?;
        let text =
            toml::to_string(&table).map_err(|e| input_error(format!("config: not a TOML table ({e})")))?;
        py.detach(|| Config::from_text(&text, Path::new("<dict>"), &sets)).map_err(errors::pipeline)?
    } else {
        let path: PathBuf = config.extract().map_err(|_| {
            input_error("config must be a path (str or os.PathLike) or a dict of TOML tables")
        })?;
        py.detach(|| Config::load(&path, &sets)).map_err(errors::pipeline)?
    };
    let options = RunOptions { from: stage("from_stage", from_stage)?, until: stage("until", until)?, force };
    let (report, warnings) = interruptible(py, |stop| {
        let mut watch = Watch { warnings: Vec::new(), stop };
        let report =
            cubist_pipeline::with_threads(threads, || cubist_pipeline::run(&config, &options, &mut watch))
                .and_then(|r| r)
                .map_err(errors::pipeline)?;
        let doc = serde_json::to_value(&report).map_err(|e| Failure::Compute(e.to_string()))?;
        if let Some(path) = config.report_path() {
            let text = serde_json::to_vec_pretty(&doc).map_err(|e| Failure::Compute(e.to_string()))?;
            cubist_io::write_atomically(&path, |w| std::io::Write::write_all(w, &text))
                .map_err(|e| Failure::File(format!("writing the report {}: {e}", path.display())))?;
        }
        Ok((doc, watch.warnings))
    })?;
    for w in &warnings {
        crate::warn(py, w)?;
    }
    convert::to_py(py, &report)
}
