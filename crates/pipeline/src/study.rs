//! Timing studies: a base config, parameter sweeps and a repeat count; every combination is
//! run, and each stage's time is recorded cold (computed) and warm (read from the cache).
//!
//! ```toml
//! base = "demo.toml"                      # the base config, relative to this file
//! repeat = 3                              # passes of each kind; default 1
//! out = "study-out"                       # results directory; default "<study stem>-results"
//! set = ["refine.iterations=0"]  # overrides applied to every run; default none
//!
//! [sweep]
//! decimate.target_faces = [2000, 5000, 20000, 50000]
//! stylize.lambda = [0.1, 0.2, 0.4]
//! ```
//!
//! # Procedure
//! Combinations are run with the swept keys ordered by pipeline stage (earliest outermost,
//! then by name). The study has its own cache, `OUT/cache`, never the base config's.
//! * A **cold pass** runs every combination in order, each from an empty cache: every stage
//!   of every run is computed, so each sample, the run's total included, is a cold one.
//! * A **warm pass** runs every combination again with the cache full (filled by one
//!   unrecorded run of each): every stage is a hit, which measures the cost of a cached run.
//!
//! `repeat` cold passes then `repeat` warm passes. Results: `OUT/study.csv` (one row per stage
//! of every run, and a `total` row per run), `OUT/study.json` (the same plus medians per
//! combination and stage, swept values as the numbers or strings they are) and, per swept key,
//! `OUT/study-KEY.svg` (median cold time of each stage with the min-max band of its samples,
//! and the median warm total, against the key). [`crate::collection`] plots the timings of
//! `cubist batch --report` files against input faces instead.
//! Meshes go to `OUT/meshes/`, unless `write_meshes = false` (runs then stop after the
//! upsample stage).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::batch_report::csv_field;
use crate::config::{Config, parse_value};
use crate::error::{Error, Problem};
use crate::report::RunReport;
use crate::run::{Observer, RunOptions, run};
use crate::{Cache, Stage};

/// A study file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySpec {
    /// The base config, relative to the study file.
    pub base: PathBuf,
    /// Cold and warm passes, each; default 1.
    #[serde(default = "one")]
    pub repeat: usize,
    /// Results directory, relative to the study file; default `<study stem>-results`.
    #[serde(default)]
    pub out: Option<PathBuf>,
    /// Overrides applied to every run (`KEY=VALUE`, as `--set`).
    #[serde(default)]
    pub set: Vec<String>,
    /// Swept keys (dotted, possibly nested as TOML tables) and their values.
    pub sweep: toml::Table,
    /// Write each combination's mesh to `OUT/meshes/` (and its preview, when the base config
    /// asks for one). Default `true`; `false` stops every run after the upsample stage, which
    /// leaves the timings of the stages before it as they are.
    #[serde(default = "yes")]
    pub write_meshes: bool,
}

fn yes() -> bool {
    true
}

fn one() -> usize {
    1
}

/// One swept key.
#[derive(Debug, Clone, Serialize)]
pub struct Sweep {
    /// Dotted key.
    pub key: String,
    /// Its values, in the file's order.
    pub values: Vec<toml::Value>,
}

/// A loaded study.
#[derive(Debug, Clone)]
pub struct Study {
    /// The study file.
    pub path: PathBuf,
    /// The base config.
    pub base: PathBuf,
    /// Passes of each kind.
    pub repeat: usize,
    /// Results directory.
    pub out: PathBuf,
    /// Fixed overrides.
    pub set: Vec<String>,
    /// Sweeps, outermost first.
    pub sweeps: Vec<Sweep>,
    /// Write each combination's mesh.
    pub write_meshes: bool,
}

/// One stage of one run, as a CSV row.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// `cold` or `warm`.
    pub pass: &'static str,
    /// Pass number, from 0.
    pub repeat: usize,
    /// Combination number, from 0.
    pub combination: usize,
    /// The swept values, as text, in sweep order (in JSON with their TOML types).
    #[serde(serialize_with = "typed")]
    pub values: Vec<String>,
    /// Stage name, or `total`.
    pub stage: String,
    /// Cache status (`hit`, `miss`, ...; empty for totals).
    pub cache: String,
    /// Wall time, seconds.
    pub wall_s: f64,
    /// CPU time, seconds.
    pub cpu_s: Option<f64>,
    /// Peak resident memory, bytes.
    pub peak_rss_bytes: Option<u64>,
    /// Output faces of the stage.
    pub faces_out: Option<usize>,
    /// Iterations of the stage.
    pub iterations: Option<usize>,
    /// Energy of the stage.
    pub energy: Option<f64>,
}

/// Median cold and warm times of one stage at one combination.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Combination number.
    pub combination: usize,
    /// The swept values, as text (in JSON with their TOML types).
    #[serde(serialize_with = "typed")]
    pub values: Vec<String>,
    /// Stage name or `total`.
    pub stage: String,
    /// Median wall time over the samples where the stage was computed (cold passes).
    pub cold_median_s: Option<f64>,
    /// Number of such samples.
    pub cold_samples: usize,
    /// Median wall time over the warm passes.
    pub warm_median_s: Option<f64>,
    /// Number of warm samples.
    pub warm_samples: usize,
}

/// What a study produced.
#[derive(Debug, Clone, Serialize)]
pub struct StudyReport {
    /// The study file.
    pub study: PathBuf,
    /// The base config.
    pub base: PathBuf,
    /// Sweeps, outermost first.
    pub sweeps: Vec<Sweep>,
    /// Passes of each kind.
    pub repeat: usize,
    /// Every stage of every run.
    pub rows: Vec<Row>,
    /// Medians.
    pub summary: Vec<Summary>,
    /// Warnings from the runs.
    pub warnings: Vec<String>,
    /// The files written.
    pub files: Vec<PathBuf>,
}

/// Receives study progress.
pub trait StudyObserver: Observer {
    /// A run starts: pass kind, pass number, combination number and its overrides.
    fn run_started(&mut self, _pass: &str, _repeat: usize, _combination: usize, _set: &[String]) {}
    /// A run is done.
    fn run_finished(&mut self, _report: &RunReport) {}
}

fn section_order(key: &str) -> usize {
    let section = key.split('.').next().unwrap_or("");
    ["input", "clean", "decimate", "stylize", "upsample", "refine", "output", "report", "cache"]
        .iter()
        .position(|s| *s == section)
        .unwrap_or(usize::MAX)
}

fn flatten(prefix: &str, t: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Table(inner) => flatten(&key, inner, out),
            other => out.push((key, other.clone())),
        }
    }
}

/// Swept values in JSON as the numbers, booleans and strings they are in the study file
/// (`5000`, not `"5000"`), parsed back from their `--set` text.
fn typed<S: serde::Serializer>(values: &[String], s: S) -> Result<S::Ok, S::Error> {
    values.iter().map(|v| parse_value(v)).collect::<Vec<_>>().serialize(s)
}

fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => format!("{s:?}"),
        other => other.to_string(),
    }
}

impl Study {
    /// Reads a study file.
    ///
    /// # Errors
    /// [`Error::ReadConfig`] or [`Error::Config`] (unknown keys with their line, a sweep that is
    /// not a non-empty array, `repeat = 0`).
    pub fn load(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| Error::ReadConfig { path: path.to_path_buf(), source })?;
        let config_error = |problems| Error::Config { path: path.to_path_buf(), problems };
        let spec: StudySpec = toml::from_str(&text).map_err(|e| {
            let at = match e.span() {
                Some(s) => {
                    let (l, c) = crate::config::line_col(&text, s.start);
                    format!("{}:{l}:{c}", path.display())
                }
                None => path.display().to_string(),
            };
            config_error(vec![Problem { at, message: e.message().trim().to_owned() }])
        })?;
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let resolve = |p: &Path| if p.is_absolute() { p.to_path_buf() } else { dir.join(p) };
        let mut problems = Vec::new();
        let mut flat = Vec::new();
        flatten("", &spec.sweep, &mut flat);
        let mut sweeps = Vec::new();
        for (key, v) in flat {
            match v {
                toml::Value::Array(values) if !values.is_empty() => sweeps.push(Sweep { key, values }),
                _ => problems
                    .push(Problem::field(&format!("sweep.{key}"), "must be a non-empty array of values")),
            }
        }
        if sweeps.is_empty() {
            problems.push(Problem::field("sweep", "needs at least one swept key"));
        }
        if spec.repeat == 0 {
            problems.push(Problem::field("repeat", "must be at least 1"));
        }
        if !problems.is_empty() {
            return Err(config_error(problems));
        }
        sweeps.sort_by(|a, b| (section_order(&a.key), &a.key).cmp(&(section_order(&b.key), &b.key)));
        let stem = path.file_stem().map_or_else(|| "study".to_owned(), |s| s.to_string_lossy().into_owned());
        let out = spec.out.as_deref().map_or_else(|| dir.join(format!("{stem}-results")), resolve);
        Ok(Self {
            path: path.to_path_buf(),
            base: resolve(&spec.base),
            repeat: spec.repeat,
            out,
            set: spec.set,
            sweeps,
            write_meshes: spec.write_meshes,
        })
    }

    /// Every combination's swept values, outermost key varying slowest.
    pub fn combinations(&self) -> Vec<Vec<toml::Value>> {
        let mut combos = vec![Vec::new()];
        for s in &self.sweeps {
            combos = combos
                .into_iter()
                .flat_map(|c| {
                    s.values.iter().map(move |v| {
                        let mut c = c.clone();
                        c.push(v.clone());
                        c
                    })
                })
                .collect();
        }
        combos
    }

    /// The overrides of one combination (fixed ones, then the cache, output and swept values).
    /// Every file a combination writes goes under its own name in the study's folder, so no
    /// combination overwrites another's or the base config's.
    fn overrides(&self, index: usize, combo: &[toml::Value], ext: &str, preview: bool) -> Vec<String> {
        let mut o = self.set.clone();
        o.push(format!("cache.dir={:?}", self.out.join("cache").display().to_string()));
        o.push("cache.enabled=true".into());
        let mesh = self.out.join("meshes").join(format!("combination-{index}.{ext}"));
        o.push(format!("output.path={:?}", mesh.display().to_string()));
        if preview {
            let png = self.out.join("previews").join(format!("combination-{index}.png"));
            o.push(format!("report.preview={:?}", png.display().to_string()));
        }
        for (s, v) in self.sweeps.iter().zip(combo) {
            o.push(format!("{}={}", s.key, value_text(v)));
        }
        o
    }

    /// The plot of one swept key: `OUT/study-KEY.svg`.
    pub fn plot_path(&self, key: &str) -> PathBuf {
        self.out.join(format!("study-{key}.svg"))
    }

    /// Runs the study and writes its files.
    ///
    /// # Errors
    /// [`Error::Config`] listing the problems of every combination (before any run), then the
    /// runs' and the writes' errors.
    pub fn run(&self, observer: &mut dyn StudyObserver) -> Result<StudyReport, Error> {
        let combos = self.combinations();
        let base = Config::load(&self.base, &self.set)?;
        let ext = base
            .output_path()
            .extension()
            .map_or_else(|| "ply".to_owned(), |e| e.to_string_lossy().into_owned());
        let preview = base.spec.report.preview.is_some();
        let mut configs = Vec::with_capacity(combos.len());
        let mut problems = Vec::new();
        let plan = cubist_io::FilePlan::new()
            .reads("study", &self.path)
            .reads("base config", &self.base)
            .reads("input mesh", base.input_path())
            .writes("study table", self.out.join("study.csv"))
            .writes("study report", self.out.join("study.json"));
        let plan = self.sweeps.iter().fold(plan, |p, sw| p.writes("study plot", self.plot_path(&sw.key)));
        problems.extend(plan.conflicts().into_iter().map(|e| Problem::field("out", e.to_string())));
        for (i, combo) in combos.iter().enumerate() {
            match Config::load(&self.base, &self.overrides(i, combo, &ext, preview)) {
                Ok(c) => {
                    for p in c.problems() {
                        if !problems.contains(&p) {
                            problems.push(p);
                        }
                    }
                    configs.push(c);
                }
                Err(Error::Config { problems: ps, .. }) => problems.extend(ps),
                Err(e) => return Err(e),
            }
        }
        if !problems.is_empty() {
            return Err(Error::Config { path: self.path.clone(), problems });
        }
        let cache = Cache::new(self.out.join("cache"));
        let mut rows = Vec::new();
        let mut warnings = Vec::new();
        let options =
            RunOptions { until: (!self.write_meshes).then_some(Stage::Upsample), ..Default::default() };
        for pass in ["cold", "warm"] {
            if pass == "warm" {
                // The cold passes left only the last combination cached; every warm sample
                // must be a hit.
                for config in &configs {
                    run(config, &options, &mut crate::Silent)?;
                }
            }
            for r in 0..self.repeat {
                for (i, (config, combo)) in configs.iter().zip(&combos).enumerate() {
                    if pass == "cold" {
                        // Every stage of a cold sample computed, none read from an earlier
                        // combination's entries: its total is a whole cold run.
                        cache.clear()?;
                    }
                    observer.run_started(pass, r, i, &self.overrides(i, combo, &ext, preview));
                    let report = run(config, &options, observer)?;
                    observer.run_finished(&report);
                    let values: Vec<String> = combo.iter().map(value_text).collect();
                    for s in &report.stages {
                        rows.push(Row {
                            pass,
                            repeat: r,
                            combination: i,
                            values: values.clone(),
                            stage: s.stage.name().to_owned(),
                            cache: s.cache.name().to_owned(),
                            wall_s: s.wall_s,
                            cpu_s: s.cpu_s,
                            peak_rss_bytes: s.peak_rss_bytes,
                            faces_out: s.counts.faces_out,
                            iterations: s.counts.iterations,
                            energy: s.counts.energy,
                        });
                    }
                    rows.push(Row {
                        pass,
                        repeat: r,
                        combination: i,
                        values,
                        stage: "total".into(),
                        cache: String::new(),
                        wall_s: report.wall_s,
                        cpu_s: report.cpu_s,
                        peak_rss_bytes: report.peak_rss_bytes,
                        faces_out: None,
                        iterations: None,
                        energy: None,
                    });
                    for w in report.warnings {
                        if !warnings.contains(&w) {
                            warnings.push(w);
                        }
                    }
                }
            }
        }
        let summary = summarise(&rows, combos.len());
        let mut report = StudyReport {
            study: self.path.clone(),
            base: self.base.clone(),
            sweeps: self.sweeps.clone(),
            repeat: self.repeat,
            rows,
            summary,
            warnings,
            files: Vec::new(),
        };
        std::fs::create_dir_all(&self.out).map_err(|source| Error::Io {
            path: self.out.clone(),
            action: "create",
            source,
        })?;
        let csv = self.out.join("study.csv");
        write_file(&csv, csv_text(&report).as_bytes())?;
        report.files = vec![csv, self.out.join("study.json")];
        for (key, figure) in figures(&report) {
            let svg = self.plot_path(&key);
            write_file(&svg, crate::plot::svg(&figure).as_bytes())?;
            report.files.push(svg);
        }
        let json = self.out.join("study.json");
        let text = serde_json::to_vec_pretty(&report).unwrap_or_default();
        write_file(&json, &text)?;
        Ok(report)
    }
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    cubist_io::write_atomically(path, |w| w.write_all(bytes)).map_err(Error::Mesh)
}

/// Whether a row's stage was computed (a cold sample), not read from the cache or skipped.
fn computed(r: &Row) -> bool {
    r.stage == "total" || matches!(r.cache.as_str(), "miss" | "forced" | "recovered" | "-")
}

/// One figure per swept key: for each stage its median cold time against the key's values,
/// with the range (min to max) of the samples at each value as a band, and the warm total.
/// The samples at a value are every repeat of every combination holding it, so a stage that
/// does not depend on the other keys shows the spread of its repeats alone.
fn figures(report: &StudyReport) -> Vec<(String, crate::plot::Figure)> {
    let series_of = |ki: usize, sweep: &Sweep, stage: &str, pass: &str| {
        let mut s = crate::plot::Series::default();
        for (i, v) in sweep.values.iter().enumerate() {
            let text = value_text(v);
            let x = numeric(&text).unwrap_or(i as f64);
            let samples: Vec<f64> = report
                .rows
                .iter()
                .filter(|r| r.stage == stage && r.pass == pass && r.values.get(ki) == Some(&text))
                .filter(|r| pass == "warm" || computed(r))
                .map(|r| r.wall_s)
                .collect();
            let lo = samples.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = samples.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if let Some(m) = median(samples) {
                s.line.push((x, m));
                s.band.push((x, lo, hi));
            }
        }
        s
    };
    report
        .sweeps
        .iter()
        .enumerate()
        .map(|(ki, sweep)| {
            let mut series = Vec::new();
            for stage in Stage::ALL {
                let s = series_of(ki, sweep, stage.name(), "cold");
                if !s.line.is_empty() {
                    series.push(crate::plot::Series { label: format!("{} (cold)", stage.name()), ..s });
                }
            }
            let warm = series_of(ki, sweep, "total", "warm");
            if !warm.line.is_empty() {
                series.push(crate::plot::Series { label: "total (warm)".into(), thin: true, ..warm });
            }
            let figure = crate::plot::Figure {
                title: format!("time per stage against {}", sweep.key),
                x_label: sweep.key.clone(),
                y_label: "wall time, s (median; band: min to max)".into(),
                series,
            };
            (sweep.key.clone(), figure)
        })
        .collect()
}

/// The median of `xs` (`None` when empty).
pub fn median(mut xs: Vec<f64>) -> Option<f64> {
    if xs.is_empty() {
        return None;
    }
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    Some(if n % 2 == 1 { xs[n / 2] } else { 0.5 * (xs[n / 2 - 1] + xs[n / 2]) })
}

fn summarise(rows: &[Row], n_combos: usize) -> Vec<Summary> {
    let stages: Vec<String> =
        Stage::ALL.iter().map(|s| s.name().to_owned()).chain(["total".to_owned()]).collect();
    // Keyed by (combination, stage position): iteration order is the key order, so the
    // summary's order is fixed.
    type Samples = (Vec<f64>, Vec<f64>, Vec<String>);
    let mut acc: BTreeMap<(usize, usize), Samples> = BTreeMap::new();
    for r in rows {
        let Some(si) = stages.iter().position(|s| *s == r.stage) else { continue };
        let e = acc.entry((r.combination, si)).or_insert_with(|| (Vec::new(), Vec::new(), r.values.clone()));
        match r.pass {
            "cold" if computed(r) => e.0.push(r.wall_s),
            "warm" => e.1.push(r.wall_s),
            _ => {}
        }
    }
    debug_assert!(acc.keys().all(|k| k.0 < n_combos));
    acc.into_iter()
        .map(|((combination, si), (cold, warm, values))| Summary {
            combination,
            values,
            stage: stages[si].clone(),
            cold_samples: cold.len(),
            cold_median_s: median(cold),
            warm_samples: warm.len(),
            warm_median_s: median(warm),
        })
        .collect()
}

fn opt<T: ToString>(v: Option<T>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}

/// The rows as CSV, with one column per swept key.
pub fn csv_text(report: &StudyReport) -> String {
    let mut out = String::from("pass,repeat,combination");
    for s in &report.sweeps {
        out.push(',');
        out.push_str(&csv_field(&s.key));
    }
    out.push_str(",stage,cache,wall_s,cpu_s,peak_rss_bytes,faces_out,iterations,energy\n");
    for r in &report.rows {
        let mut f = vec![r.pass.to_owned(), r.repeat.to_string(), r.combination.to_string()];
        f.extend(r.values.iter().map(|v| csv_field(v)));
        f.extend([
            r.stage.clone(),
            r.cache.clone(),
            format!("{:.6}", r.wall_s),
            opt(r.cpu_s.map(|c| format!("{c:.2}"))),
            opt(r.peak_rss_bytes),
            opt(r.faces_out),
            opt(r.iterations),
            opt(r.energy),
        ]);
        out.push_str(&f.join(","));
        out.push('\n');
    }
    out
}

/// Parses a swept value as a number for plotting (`None` for strings and tables).
pub fn numeric(text: &str) -> Option<f64> {
    match parse_value(text) {
        toml::Value::Integer(i) => Some(i as f64),
        toml::Value::Float(f) => Some(f),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweeps_order_by_stage_and_cross() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.toml");
        std::fs::write(
            &p,
            "base = \"b.toml\"\nrepeat = 2\n[sweep]\nstylize.lambda = [0.1, 0.4]\n\"decimate.target_faces\" = [10, 20, 30]\n",
        )
        .unwrap();
        let s = Study::load(&p).unwrap();
        assert_eq!(s.sweeps[0].key, "decimate.target_faces");
        assert_eq!(s.sweeps[1].key, "stylize.lambda");
        let c = s.combinations();
        assert_eq!(c.len(), 6);
        assert_eq!(c[1], vec![toml::Value::Integer(10), toml::Value::Float(0.4)]);
        std::fs::write(&p, "base = \"b.toml\"\nrepat = 2\n[sweep]\na.b = [1]\n").unwrap();
        let e = Study::load(&p).unwrap_err().to_string();
        assert!(e.contains("s.toml:2:1") && e.contains("unknown field `repat`"), "{e}");
    }

    #[test]
    fn median_of_even_and_odd() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![4.0, 1.0]), Some(2.5));
        assert_eq!(median(vec![]), None);
    }
}
