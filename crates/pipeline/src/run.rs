//! The executor: validates everything, computes the cache keys of every stage up front (they
//! depend only on the input's bytes and the parameters, not on outputs), then works backwards
//! from the last requested stage, reading a stage from the cache when it can and computing it
//! from its dependencies otherwise. A fully cached run therefore reads one entry and writes
//! the output; a run with only `stylize.lambda` changed reads the decimation and recomputes
//! the rest.

use crate::Stage;
use crate::cache::{Cache, INFO_SLOT, Lookup};
use crate::codec::{Reader, Writer};
use crate::config::Config;
use crate::error::{Error, Problem};
use crate::key::{Key, input_hash, stage_keys};
use crate::measure::{self, Probe};
use std::ops::ControlFlow;

use crate::report::{CacheStatus, Counts, RunReport, StageReport};
use crate::stages::{self, Artifact};
use crate::validate::{self, InputInfo};

/// What part of the pipeline to run and how to use the cache.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunOptions {
    /// Recompute this stage and every later one; read the earlier ones from the cache (an
    /// error if they are missing).
    pub from: Option<Stage>,
    /// Stop after this stage (default: write).
    pub until: Option<Stage>,
    /// Recompute every stage, ignoring (and then replacing) cached entries.
    pub force: bool,
}

/// Receives progress while a run goes on. Every method has an empty default.
pub trait Observer {
    /// A stage starts; `computing` is false when it is read from the cache.
    fn stage_started(&mut self, _stage: Stage, _computing: bool) {}
    /// Progress within a computing stage: `done` of `total` steps.
    fn progress(&mut self, _stage: Stage, _done: u64, _total: u64) {}
    /// An outer iteration of the stylize stage ended; it stops once `reldV` is below
    /// `tolerance`, so that is its measure of progress, not a count.
    fn iteration(&mut self, _info: &cubist_stylize::IterationInfo, _tolerance: f64) {}
    /// A stage is done.
    fn stage_finished(&mut self, _report: &StageReport) {}
    /// Something worth a warning (also recorded in the report).
    fn warning(&mut self, _message: &str) {}
    /// Something routine worth a line (a target the input already meets).
    fn note(&mut self, _message: &str) {}
    /// Whether the run should stop (the user pressed Ctrl-C): asked before each stage starts
    /// computing and after each stylize or refine iteration. When it answers yes the run ends
    /// with [`Error::Interrupted`] and the stage in progress caches and writes nothing.
    fn interrupted(&mut self) -> bool {
        false
    }
}

/// Whether an iterating stage goes on, from [`Observer::interrupted`].
fn go_on(observer: &mut dyn Observer) -> ControlFlow<()> {
    if observer.interrupted() { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
}

/// An [`Observer`] that ignores everything.
pub struct Silent;

impl Observer for Silent {}

/// Runs `f` on a pool of `threads` workers, or on rayon's global pool (all cores, or
/// `RAYON_NUM_THREADS`) when `None`.
///
/// # Errors
/// [`Error::Threads`] when the pool cannot be built.
pub fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T, Error> {
    match threads {
        None => Ok(f()),
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| Error::Threads { threads: n, message: e.to_string() })?;
            Ok(pool.install(f))
        }
    }
}

/// Runs the pipeline described by `config`.
///
/// # Errors
/// [`Error::Config`] listing every invalid value (before any stage runs), [`Error::Options`]
/// for contradicting options, [`Error::NotCached`] when `--from` needs a missing entry, and
/// the stages' errors.
pub fn run(config: &Config, options: &RunOptions, observer: &mut dyn Observer) -> Result<RunReport, Error> {
    let started = Probe::start();
    if let (Some(from), Some(until)) = (options.from, options.until)
        && from > until
    {
        return Err(Error::Options(format!("--from {from} comes after --until {until}")));
    }
    let mut problems = config.problems();
    let input = config.input_path();
    let input_ok = !problems.iter().any(|p| p.at == "input.path");
    let input_key = if input_ok {
        match cubist_io::read_file(&input) {
            Ok(bytes) => Some(input_hash(&bytes)),
            Err(e) => {
                problems.push(Problem::field("input.path", e.to_string()));
                None
            }
        }
    } else {
        None
    };
    let mut exec = Exec {
        config,
        options,
        cache: Cache::new(config.cache_dir()),
        cache_enabled: config.spec.cache.enabled,
        keys: [None; Stage::ALL.len()],
        memo: Default::default(),
        reports: Default::default(),
        warnings: Vec::new(),
        observer,
    };
    if let Some(ik) = input_key {
        exec.keys = stage_keys(&config.spec, &ik).map(Some);
        if config.spec.decimate.target_faces.is_some() {
            match exec.input_info() {
                Ok(info) => problems.extend(validate::input_problems(config, &info)),
                Err(Error::Mesh(e)) => problems.push(Problem::field("input.path", e.to_string())),
                Err(e) => return Err(e),
            }
        }
    }
    if !problems.is_empty() {
        return Err(Error::Config { path: config.path.clone(), problems });
    }
    // Output folders made and checked writable before any work; temporaries of killed runs
    // removed from them and from the cache.
    config.file_plan().prepare()?;
    if exec.cache_enabled {
        exec.cache.remove_stale_temporaries();
    }
    let prepare_s = started.elapsed_s();

    let target = options.until.unwrap_or(Stage::Write);
    exec.ensure(target)?;

    let stages: Vec<StageReport> = Stage::ALL
        .iter()
        .map(|&s| exec.reports[s.index()].take().unwrap_or_else(|| StageReport::skipped(s)))
        .collect();
    let total = started.stop();
    // The process's own high-water mark: what `/usr/bin/time -v` and a scheduler see.
    let peak = total.peak_rss_bytes;
    Ok(RunReport {
        config: config.path.clone(),
        input,
        input_hash: input_key.map(|k| k.hex()).unwrap_or_default(),
        output: (target == Stage::Write).then(|| config.output_path()),
        preview: config
            .spec
            .report
            .preview
            .as_ref()
            .filter(|_| target == Stage::Write)
            .map(|p| config.resolve(p)),
        cache_dir: config.cache_dir(),
        threads: rayon::current_num_threads(),
        prepare_s,
        stages,
        warnings: exec.warnings,
        wall_s: total.wall_s,
        cpu_s: total.cpu_s,
        peak_rss_bytes: peak,
    })
}

struct Exec<'a> {
    config: &'a Config,
    options: &'a RunOptions,
    cache: Cache,
    cache_enabled: bool,
    keys: [Option<Key>; Stage::ALL.len()],
    memo: [Option<Artifact>; Stage::ALL.len()],
    reports: [Option<StageReport>; Stage::ALL.len()],
    warnings: Vec<String>,
    observer: &'a mut dyn Observer,
}

impl Exec<'_> {
    fn warn(&mut self, message: String) {
        log::warn!("{message}");
        self.observer.warning(&message);
        self.warnings.push(message);
    }

    fn key(&self, stage: Stage) -> Key {
        // Keys are computed for every stage before execution starts.
        self.keys[stage.index()].unwrap_or(Key([0; 32]))
    }

    /// The input's counts: from the cache's summary, else from the load stage.
    fn input_info(&mut self) -> Result<InputInfo, Error> {
        let key = self.key(Stage::Load);
        if self.cache_enabled
            && !self.options.force
            && let Lookup::Hit(p) = self.cache.read(INFO_SLOT, &key)
        {
            let mut r = Reader::new(&p);
            if let (Ok(v), Ok(f)) = (r.u64(), r.u64()) {
                return Ok(InputInfo { n_vertices: v as usize, n_faces: f as usize });
            }
        }
        let mesh_counts = |a: &Artifact| match a {
            Artifact::Loaded(m) => Some(InputInfo { n_vertices: m.n_vertices(), n_faces: m.n_faces() }),
            _ => None,
        };
        if self.options.from.is_some_and(|f| f > Stage::Load) {
            // The load stage must not run under `--from`; parse just for the counts.
            let a = stages::load(&self.config.input_path())?;
            return mesh_counts(&a).ok_or_else(|| Error::Options("internal: load".into()));
        }
        self.ensure(Stage::Load)?;
        self.memo[Stage::Load.index()]
            .as_ref()
            .and_then(mesh_counts)
            .ok_or_else(|| Error::Stage { stage: Stage::Load, message: "internal error: no mesh".into() })
    }

    fn ensure(&mut self, stage: Stage) -> Result<(), Error> {
        if self.memo[stage.index()].is_some() {
            return Ok(());
        }
        if !self.config.spec.runs(stage) {
            // Nothing to compute or cache; what reads it reads its inputs instead.
            for dep in self.config.spec.deps(stage) {
                self.ensure(dep)?;
            }
            return Ok(());
        }
        let key = self.key(stage);
        let forced = self.options.force || self.options.from.is_some_and(|f| stage >= f);
        // An uncached stage before `--from` (the load) is recomputed: it is never stored.
        let must_be_cached = self.options.from.is_some_and(|f| stage < f) && stage.is_cached();
        let mut status =
            if stage.is_cached() && self.cache_enabled { CacheStatus::Miss } else { CacheStatus::Uncached };

        if stage.is_cached() && self.cache_enabled && !forced {
            let lookup = self.cache.read(stage.slot(), &key);
            if matches!(lookup, Lookup::Hit(_)) {
                for &dep in stage.decode_deps() {
                    self.ensure(dep)?;
                }
            }
            self.observer.stage_started(stage, false);
            let probe = Probe::sampled();
            let path = self.cache.entry_path(stage.slot(), &key);
            let found = match lookup {
                Lookup::Hit(payload) => match stages::decode(stage, &payload, &self.decode_inputs(stage)) {
                    Ok(a) => Ok(a),
                    Err(reason) => Err(Some(reason)),
                },
                Lookup::Miss => Err(None),
                Lookup::Corrupt(reason) => Err(Some(reason)),
            };
            match found {
                Ok((artifact, counts)) => {
                    let m = probe.stop();
                    return self.finish(stage, artifact, counts, CacheStatus::Hit, m);
                }
                Err(Some(reason)) => {
                    self.cache.remove(stage.slot(), &key);
                    if must_be_cached {
                        return Err(self.not_cached(stage, format!("a corrupted entry ({reason})")));
                    }
                    self.warn(format!(
                        "cache entry {} of the {stage} stage is corrupt ({reason}); recomputing it",
                        path.display()
                    ));
                    status = CacheStatus::Recovered;
                }
                Err(None) => {}
            }
        } else if forced && stage.is_cached() && self.cache_enabled {
            status = CacheStatus::Forced;
        }
        if must_be_cached {
            let what = if self.cache_enabled {
                "no entry for its key".to_owned()
            } else {
                "nothing (caching is off)".to_owned()
            };
            return Err(self.not_cached(stage, what));
        }

        let deps = self.config.spec.deps(stage);
        for &dep in &deps {
            self.ensure(dep)?;
        }
        if self.observer.interrupted() {
            return Err(Error::Interrupted { stage });
        }
        self.observer.stage_started(stage, true);
        let probe = Probe::sampled();
        let mut artifact = self.compute(stage)?;
        // A stage carries its inputs' warnings too, so a later run that reads only this
        // stage from the cache still reports them.
        let inherited: Vec<String> = deps
            .iter()
            .filter_map(|d| self.reports[d.index()].as_ref())
            .flat_map(|r| stages::warnings(&r.detail))
            .collect();
        stages::settle_warnings(&mut artifact, stage, inherited);
        let faces_in = deps.first().and_then(|d| self.memo[d.index()].as_ref()).and_then(stages::faces_of);
        let counts = stages::counts(&artifact, faces_in);
        if stage.is_cached() && self.cache_enabled {
            for &dep in stage.decode_deps() {
                self.ensure(dep)?;
            }
            let payload = stages::encode(&artifact, &counts, &self.decode_inputs(stage));
            if let Err(e) = self.cache.write(stage.slot(), &key, &payload) {
                // One warning, then the run goes on without the cache (a full or read-only
                // filesystem fails every later write the same way).
                self.warn(format!(
                    "could not cache the {stage} stage ({e}); caching is skipped for the rest of this run"
                ));
                self.cache_enabled = false;
            }
        }
        if let Artifact::Loaded(m) = &artifact
            && self.cache_enabled
        {
            // The input's counts, so that a later run checks its config without parsing.
            let mut w = Writer::default();
            w.u64(m.n_vertices() as u64);
            w.u64(m.n_faces() as u64);
            let _ = self.cache.write(INFO_SLOT, &key, &w.buf);
        }
        let m = probe.stop();
        self.finish(stage, artifact, counts, status, m)
    }

    /// Frees the outputs that no stage after `done` in this run reads, so that each stage
    /// runs beside only what is still to be read: the input mesh once cleaned, and without
    /// the cache, a refinement or a preview, the cleaned mesh once decimated (24 bytes per
    /// face through the upsampling, `docs/upsampling.md`). The stage just finished is kept
    /// (the run's last is what its caller reads).
    fn release_unread(&mut self, done: Stage) {
        let last = self.options.until.unwrap_or(Stage::Write);
        let spec = &self.config.spec;
        let reads = |s: Stage, held: Stage| {
            spec.deps(s).contains(&held)
                || (self.cache_enabled && s.is_cached() && s.decode_deps().contains(&held))
                || (s == Stage::Write && held == Stage::Clean && spec.report.preview.is_some())
        };
        for held in Stage::ALL.into_iter().filter(|&h| h != done) {
            let read_later =
                Stage::ALL.into_iter().any(|s| s > done && s <= last && spec.runs(s) && reads(s, held));
            if !read_later {
                self.memo[held.index()] = None;
            }
        }
    }

    fn not_cached(&self, stage: Stage, what: String) -> Error {
        Error::NotCached {
            from: self.options.from.unwrap_or(stage),
            stage,
            dir: self.cache.dir().to_path_buf(),
            what,
        }
    }

    /// The artifacts a cached entry of `stage` is encoded against (all computed by then).
    fn decode_inputs(&self, stage: Stage) -> Vec<&Artifact> {
        stage.decode_deps().iter().filter_map(|d| self.memo[d.index()].as_ref()).collect()
    }

    fn dep(&self, stage: Stage) -> Result<&Artifact, Error> {
        self.memo[stage.index()].as_ref().ok_or_else(|| missing(stage))
    }

    fn compute(&mut self, stage: Stage) -> Result<Artifact, Error> {
        let spec = &self.config.spec;
        match stage {
            Stage::Load => stages::load(&self.config.input_path()),
            Stage::Clean => stages::clean(spec, self.dep(Stage::Load)?),
            Stage::Decimate => {
                let Some(cleaned) = self.memo[Stage::Clean.index()].as_ref() else {
                    return Err(missing(Stage::Clean));
                };
                let observer = &mut *self.observer;
                stages::decimate(spec, cleaned, &mut |done, total| {
                    observer.progress(Stage::Decimate, done as u64, total as u64)
                })
            }
            Stage::Stylize => {
                let Some(decimated) = self.memo[Stage::Decimate.index()].as_ref() else {
                    return Err(missing(Stage::Decimate));
                };
                if spec.checks.missed_target == crate::spec::MissedTarget::Stop
                    && let Some(message) = stages::far_above_target(decimated)
                {
                    return Err(Error::Stage { stage: Stage::Decimate, message });
                }
                let observer = &mut *self.observer;
                stages::stylize(spec, decimated, &mut |info| {
                    observer.iteration(info, spec.stylize.reldv_tolerance);
                    go_on(observer)
                })
            }
            Stage::Upsample => {
                let (Some(decimated), Some(stylized)) =
                    (self.memo[Stage::Decimate.index()].as_ref(), self.memo[Stage::Stylize.index()].as_ref())
                else {
                    return Err(missing(Stage::Upsample));
                };
                let observer = &mut *self.observer;
                stages::upsample(spec, decimated, stylized, &mut |done, total| {
                    observer.progress(Stage::Upsample, done as u64, total as u64)
                })
            }
            Stage::Refine => {
                let (Some(upsampled), Some(cleaned)) =
                    (self.memo[Stage::Upsample.index()].as_ref(), self.memo[Stage::Clean.index()].as_ref())
                else {
                    return Err(missing(Stage::Refine));
                };
                let observer = &mut *self.observer;
                stages::refine_stage(spec, upsampled, cleaned, &mut |info| {
                    observer.iteration(info, spec.refine.tolerance);
                    go_on(observer)
                })
            }
            Stage::Write => {
                if self.config.spec.report.preview.is_some() {
                    // The preview's "before": the cleaned input (from the cache when this run
                    // did not need it).
                    self.ensure(Stage::Clean)?;
                }
                let mesh = stages::result_mesh(self.dep(spec.deps(Stage::Write)[0])?)?;
                let written = stages::write(spec, &self.config.output_path(), mesh)?;
                if let Some(preview) = &self.config.spec.report.preview {
                    let Some(Artifact::Cleaned { mesh: before, .. }) =
                        self.memo[Stage::Clean.index()].as_ref()
                    else {
                        return Err(missing(Stage::Write));
                    };
                    stages::preview(spec, &self.config.resolve(preview), before, mesh)?;
                }
                Ok(written)
            }
        }
    }

    fn finish(
        &mut self,
        stage: Stage,
        artifact: Artifact,
        counts: Counts,
        cache: CacheStatus,
        m: measure::Measured,
    ) -> Result<(), Error> {
        let report = StageReport {
            stage,
            key: stage.is_cached().then(|| self.key(stage).hex()),
            cache,
            wall_s: m.wall_s,
            cpu_s: m.cpu_s,
            peak_rss_bytes: m.peak_rss_bytes,
            counts,
            detail: stages::detail(&artifact),
        };
        self.observer.stage_finished(&report);
        // A stage's warnings travel in its cached detail, so a cache hit warns as the
        // computation did.
        let warnings = stages::warnings(&report.detail);
        for w in &warnings {
            if !self.warnings.contains(w) {
                self.warn(w.clone());
            }
        }
        if let Some(note) = report.detail.get("note").and_then(serde_json::Value::as_str) {
            self.observer.note(&format!("{stage} stage: {note}"));
        }
        self.reports[stage.index()] = Some(report);
        self.memo[stage.index()] = Some(artifact);
        self.release_unread(stage);
        if self.config.spec.checks.strict && !warnings.is_empty() {
            return Err(Error::Suspect { stage, warnings });
        }
        Ok(())
    }
}

fn missing(stage: Stage) -> Error {
    // `ensure` computes every dependency before a stage runs; reaching this is a bug.
    Error::Stage { stage, message: "internal error: dependency not computed".into() }
}
