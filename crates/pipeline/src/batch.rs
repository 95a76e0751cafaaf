//! [`Batch`]: a config that names many scans, expanded into one single-run [`Config`] per scan.
//!
//! ```toml
//! [input]
//! paths = ["extra/statue.obj"]         # scans named one by one
//! glob = "scans/**/*.ply"              # and by pattern (sorted; hidden files left out)
//!
//! [[input.scan]]                       # overrides for one scan
//! path = "scans/bust.ply"
//! stylize.lambda = 0.4
//!
//! [output]
//! dir = "out"                          # default "out"
//! name = "{stem}-cubic.ply"            # the default
//!
//! [decimate]                           # every other table applies to every scan
//! target_faces = 5000
//! ```
//!
//! Paths (and the pattern) are relative to the config's directory. A scan's identity, in
//! reports, shards and messages, is its path as named relative to that directory. Everything a
//! batch can get wrong before it runs is found by [`Batch::load`] and reported at once: a
//! pattern that matches nothing, a scan listed twice, an override naming an unknown key, two
//! scans writing one output, an output folder that is a file. What can only go wrong while a
//! scan runs (an unreadable or broken mesh) fails that scan alone.
//!
//! A config with only `[input] path` is a batch of one scan, written where `cubist run` writes
//! it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::config::{Config, Override, set_in};
use crate::error::{Error, Problem};

/// One scan of a batch.
#[derive(Debug, Clone)]
pub struct Scan {
    /// The scan's name: its path relative to the config's directory (`/`-separated), or its
    /// absolute path when it lies outside.
    pub id: String,
    /// The input file, resolved.
    pub input: PathBuf,
    /// The output file, resolved.
    pub output: PathBuf,
    /// The single-run config of this scan (the batch's tables with its overrides).
    pub config: Config,
}

/// A loaded batch.
#[derive(Debug, Clone)]
pub struct Batch {
    /// The batch config as loaded (its `[input]` holds the batch keys).
    pub config: Config,
    /// Every scan, sorted by [`Scan::id`].
    pub scans: Vec<Scan>,
}

/// Where a scan came from, for messages.
struct Listed {
    path: PathBuf,
    at: String,
    overrides: Option<(usize, toml::Table)>,
}

impl Batch {
    /// Reads the config at `path` with `overrides` (`--set`) applied to every scan, and
    /// expands its inputs.
    ///
    /// # Errors
    /// [`Error::ReadConfig`]; [`Error::Config`] listing every problem of the batch.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, Error> {
        let config = Config::load(path, overrides)?;
        if !config.override_problems.is_empty() {
            return Err(Error::Config {
                path: path.to_path_buf(),
                problems: config.override_problems.clone(),
            });
        }
        let text = std::fs::read_to_string(path)
            .map_err(|source| Error::ReadConfig { path: path.to_path_buf(), source })?;
        let mut table: toml::Table = toml::from_str(&text).map_err(|e| Error::Config {
            path: path.to_path_buf(),
            problems: vec![Problem::field("config", e.message().trim())],
        })?;
        for o in overrides {
            // Every override applied cleanly in `Config::load` (its problems are empty).
            if let Ok(o) = Override::parse(o) {
                let _ = set_in(&mut table, &o.key, o.value);
            }
        }
        Self::expand(config, table)
    }

    /// The folder of the outputs (`[output] dir`, default `out`, or the single output's).
    pub fn output_dir(&self) -> PathBuf {
        match (&self.config.spec.output.path, self.scans.first()) {
            (Some(_), Some(s)) => s.output.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf),
            _ => self.config.resolve(self.config.spec.output.dir.as_deref().unwrap_or(Path::new("out"))),
        }
    }

    /// The scan named `id`.
    pub fn scan(&self, id: &str) -> Option<&Scan> {
        self.scans.iter().find(|s| s.id == id)
    }

    fn expand(config: Config, table: toml::Table) -> Result<Self, Error> {
        let mut problems = Vec::new();
        let spec = &config.spec;
        let input = &spec.input;
        let batch = input.is_batch();
        let mut listed = Vec::new();
        if !batch {
            if input.path.as_os_str().is_empty() {
                problems.push(Problem::field(
                    "input.path",
                    "missing: name a scan, or many with input.paths or input.glob",
                ));
            } else {
                listed.push(Listed { path: input.path.clone(), at: "input.path".into(), overrides: None });
            }
        } else {
            if !input.path.as_os_str().is_empty() {
                problems.push(Problem::field(
                    "input.path",
                    "names one scan, but this config names many (paths, glob or [[input.scan]]): list it in input.paths",
                ));
            }
            if spec.output.path.is_some() {
                problems.push(Problem::field(
                    "output.path",
                    "names one file, but a batch writes one per scan: give output.dir and output.name instead",
                ));
            }
            if spec.report.preview.is_some() {
                problems.push(Problem::field(
                    "report.preview",
                    "names one file, but a batch has many scans: render previews with `cubist render`",
                ));
            }
            for (i, p) in input.paths.iter().enumerate() {
                listed.push(Listed { path: p.clone(), at: format!("input.paths[{i}]"), overrides: None });
            }
            for (i, entry) in input.scan.iter().enumerate() {
                let mut entry = entry.clone();
                match entry.remove("path") {
                    Some(toml::Value::String(p)) => listed.push(Listed {
                        path: PathBuf::from(p),
                        at: format!("input.scan[{i}]"),
                        overrides: Some((i, entry)),
                    }),
                    Some(_) => {
                        problems.push(Problem::field(&format!("input.scan[{i}].path"), "must be a string"))
                    }
                    None => problems.push(Problem::field(
                        &format!("input.scan[{i}]"),
                        "has no path: say which scan the overrides are for",
                    )),
                }
            }
        }
        if let Some(pattern) = &input.glob {
            match matches(&config, pattern) {
                Ok(found) if found.is_empty() => problems.push(Problem::field(
                    "input.glob",
                    format!("{pattern:?} matches no file (relative to {})", config.base_dir.display()),
                )),
                Ok(found) => listed.extend(found.into_iter().map(|path| Listed {
                    path,
                    at: "input.glob".into(),
                    overrides: None,
                })),
                Err(message) => problems.push(Problem::field("input.glob", message)),
            }
        }

        // One entry per file: a glob match may also be named in `paths` or `[[input.scan]]`
        // (a set, and the overrides of that scan), but an explicit listing may not repeat.
        let mut by_file: BTreeMap<PathBuf, (String, Listed)> = BTreeMap::new();
        for l in listed {
            let file = identity(&config.resolve(&l.path));
            match by_file.get_mut(&file) {
                None => {
                    by_file.insert(file, (scan_id(&config, &l.path), l));
                }
                Some((id, first)) => {
                    let explicit = |l: &Listed| l.at != "input.glob";
                    let both_scan_entries = first.overrides.is_some() && l.overrides.is_some();
                    let both_paths = first.at.starts_with("input.paths") && l.at.starts_with("input.paths");
                    if both_scan_entries || both_paths {
                        problems.push(Problem::field(
                            &l.at,
                            format!("{id} is listed twice (also at {}); name each scan once", first.at),
                        ));
                    } else if l.overrides.is_some() {
                        first.overrides = l.overrides;
                        first.at = l.at;
                    } else if explicit(&l) && !explicit(first) {
                        first.at = l.at;
                    }
                }
            }
        }

        let mut scans = Vec::new();
        for (id, l) in by_file.into_values() {
            let mut t = table.clone();
            if let Some(toml::Value::Table(input)) = t.get_mut("input") {
                for k in ["paths", "glob", "scan"] {
                    input.remove(k);
                }
            }
            if let Err(m) = set_in(&mut t, &["input".into(), "path".into()], path_value(&l.path)) {
                problems.push(Problem::field("input", m));
                continue;
            }
            // The batch writes its own report; each scan's would name one file for all.
            if let Some(toml::Value::Table(report)) = t.get_mut("report") {
                report.remove("path");
            }
            if let Some((i, overrides)) = &l.overrides {
                let at = format!("input.scan[{i}] ({id})");
                let before = problems.len();
                for (key, value) in leaves(overrides) {
                    if key[0] == "input" {
                        problems
                            .push(Problem::field(&at, format!("{} cannot be set per scan", key.join("."))));
                        continue;
                    }
                    let mut candidate = t.clone();
                    let applied = set_in(&mut candidate, &key, value.clone())
                        .and_then(|()| Config::from_table(candidate.clone(), &config.path).map(|_| ()));
                    match applied {
                        Ok(()) => t = candidate,
                        Err(m) => problems.push(Problem::field(&at, format!("{}: {m}", key.join(".")))),
                    }
                }
                if problems.len() > before {
                    continue;
                }
            }
            match Config::from_table(t, &config.path) {
                Ok(c) => scans.push(Scan { input: c.input_path(), output: c.output_path(), id, config: c }),
                Err(m) => problems.push(Problem::field(&l.at, m)),
            }
        }

        if let Some(template) = &spec.output.name
            && let Err(m) = crate::config::output_name(template, Path::new("scan.ply"))
        {
            problems.push(Problem::field("output.name", m));
        }
        let mut outputs: BTreeMap<PathBuf, &str> = BTreeMap::new();
        for s in &scans {
            if let Err(e) = cubist_io::Format::from_path(&s.output) {
                problems.push(Problem::field("output.name", format!("{} (for {})", e, s.id)));
            }
            if let Some(other) = outputs.insert(identity(&s.output), &s.id) {
                problems.push(Problem::field(
                    "output.name",
                    format!(
                        "{other} and {} would both write {}; put {{parent}} in output.name or give one an override",
                        s.id,
                        s.output.display()
                    ),
                ));
            }
        }
        for s in &scans {
            if let Some(other) = outputs.get(&identity(&s.input)) {
                problems.push(Problem::field(
                    "output.name",
                    format!("the output of {other} would overwrite the scan {}", s.id),
                ));
            }
            if let Some(dir) = s.output.parent()
                && let Ok(m) = std::fs::metadata(dir)
                && !m.is_dir()
            {
                let p = Problem::field("output.dir", format!("{} is a file, not a directory", dir.display()));
                if !problems.contains(&p) {
                    problems.push(p);
                }
            }
        }
        if !problems.is_empty() {
            return Err(Error::Config { path: config.path.clone(), problems });
        }
        scans.sort_by(|a, b| a.id.cmp(&b.id));
        Ok(Self { config, scans })
    }
}

/// The files `pattern` matches, sorted, leaving out hidden files (temporaries, caches) and
/// anything under the output folder or the cache, so a rerun never takes outputs for scans.
fn matches(config: &Config, pattern: &str) -> Result<Vec<PathBuf>, String> {
    let full = if Path::new(pattern).is_absolute() {
        pattern.to_owned()
    } else {
        let base = glob::Pattern::escape(&config.base_dir.to_string_lossy());
        format!("{base}/{pattern}")
    };
    let options = glob::MatchOptions {
        case_sensitive: true,
        require_literal_separator: true,
        require_literal_leading_dot: true,
    };
    let paths = glob::glob_with(&full, options).map_err(|e| format!("{pattern:?}: {e}"))?;
    let excluded: Vec<PathBuf> =
        [config.resolve(config.spec.output.dir.as_deref().unwrap_or(Path::new("out"))), config.cache_dir()]
            .iter()
            .map(|p| identity(p))
            .collect();
    let mut found = Vec::new();
    for p in paths {
        let p = p.map_err(|e| format!("{pattern:?}: {e}"))?;
        if !p.is_file() {
            continue;
        }
        let file = identity(&p);
        if excluded.iter().any(|d| file.starts_with(d)) {
            continue;
        }
        // Named relative to the config's directory, as a listed path would be.
        let rel = p.strip_prefix(&config.base_dir).map_or_else(|_| p.clone(), Path::to_path_buf);
        found.push(rel);
    }
    found.sort();
    Ok(found)
}

/// A path as the file it names: canonical when it exists (links and `..` resolved), else
/// absolute, so two spellings of one file compare equal.
fn identity(p: &Path) -> PathBuf {
    std::fs::canonicalize(p).unwrap_or_else(|_| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf()))
}

/// The scan's name (see [`Scan::id`]).
fn scan_id(config: &Config, p: &Path) -> String {
    let p = if p.is_absolute() { p.strip_prefix(&config.base_dir).unwrap_or(p) } else { p };
    let parts: Vec<String> = p
        .components()
        .filter(|c| !matches!(c, std::path::Component::CurDir))
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    let joined = parts.join("/");
    if p.is_absolute() { format!("/{}", joined.trim_start_matches('/')) } else { joined }
}

fn path_value(p: &Path) -> toml::Value {
    toml::Value::String(p.to_string_lossy().into_owned())
}

/// Every leaf of a table as a dotted key and its value.
fn leaves(t: &toml::Table) -> Vec<(Vec<String>, toml::Value)> {
    let mut out = Vec::new();
    for (k, v) in t {
        match v {
            toml::Value::Table(inner) if !inner.is_empty() => {
                for (mut key, value) in leaves(inner) {
                    key.insert(0, k.clone());
                    out.push((key, value));
                }
            }
            other => out.push((vec![k.clone()], other.clone())),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn batch_in(dir: &Path, files: &[&str], config: &str) -> Result<Batch, Error> {
        for f in files {
            let p = dir.join(f);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(&p, b"ply\n").unwrap();
        }
        std::fs::write(dir.join("batch.toml"), config).unwrap();
        Batch::load(&dir.join("batch.toml"), &[])
    }

    fn problems(e: Error) -> Vec<Problem> {
        match e {
            Error::Config { problems, .. } => problems,
            other => panic!("not a config error: {other}"),
        }
    }

    #[test]
    fn glob_and_paths_expand_sorted_with_overrides() {
        let dir = tempfile::tempdir().unwrap();
        let config = "[input]\npaths = [\"extra/z.obj\"]\nglob = \"scans/**/*.ply\"\n\
                      [[input.scan]]\npath = \"scans/b/b.ply\"\nstylize.lambda = 0.4\n\
                      [stylize]\nlambda = 0.1\n";
        let files = ["scans/a.ply", "scans/b/b.ply", "scans/.hidden.ply", "extra/z.obj", "out/a-cubic.ply"];
        let b = batch_in(dir.path(), &files, config).unwrap();
        let ids: Vec<&str> = b.scans.iter().map(|s| s.id.as_str()).collect();
        assert_eq!(ids, ["extra/z.obj", "scans/a.ply", "scans/b/b.ply"]);
        let lambdas: Vec<f64> = b.scans.iter().map(|s| s.config.spec.stylize.lambda).collect();
        assert_eq!(lambdas, [0.1, 0.1, 0.4]);
        assert_eq!(b.scans[1].output, dir.path().join("out/a-cubic.ply"));
        assert_eq!(b.scans[0].output, dir.path().join("out/z-cubic.ply"));
        assert!(b.scans.iter().all(|s| !s.config.spec.input.is_batch()));
        assert!(b.scans.iter().all(|s| s.config.problems().is_empty()), "{:?}", b.scans[0].config.problems());
    }

    #[test]
    fn single_input_is_a_batch_of_one() {
        let dir = tempfile::tempdir().unwrap();
        let b = batch_in(dir.path(), &["s.ply"], "[input]\npath = \"s.ply\"\n[output]\npath = \"r/x.obj\"\n")
            .unwrap();
        assert_eq!(b.scans.len(), 1);
        assert_eq!(b.scans[0].output, dir.path().join("r/x.obj"));
        assert_eq!(b.output_dir(), dir.path().join("r"));
    }

    #[test]
    fn bad_batches_name_the_scan_or_key() {
        let dir = tempfile::tempdir().unwrap();
        let p = problems(batch_in(dir.path(), &[], "[input]\nglob = \"none/*.ply\"\n").unwrap_err());
        assert!(p[0].at == "input.glob" && p[0].message.contains("matches no file"), "{p:?}");

        let p = problems(
            batch_in(dir.path(), &["a.ply"], "[input]\npaths = [\"a.ply\", \"./a.ply\"]\n").unwrap_err(),
        );
        assert!(p[0].at == "input.paths[1]" && p[0].message.contains("a.ply is listed twice"), "{p:?}");

        let text = "[input]\npaths = [\"a.ply\"]\n[[input.scan]]\npath = \"a.ply\"\nstylize.lamda = 1\n";
        let p = problems(batch_in(dir.path(), &["a.ply"], text).unwrap_err());
        assert_eq!(p[0].at, "input.scan[0] (a.ply)");
        assert!(p[0].message.starts_with("stylize.lamda: unknown field `lamda`"), "{p:?}");

        let text = "[input]\nglob = \"*/s.ply\"\n";
        let p = problems(batch_in(dir.path(), &["x/s.ply", "y/s.ply"], text).unwrap_err());
        assert!(
            p[0].at == "output.name" && p[0].message.contains("x/s.ply and y/s.ply would both write"),
            "{p:?}"
        );
        let text = "[input]\nglob = \"*/s.ply\"\n[output]\nname = \"{parent}-{stem}.obj\"\n";
        let b = batch_in(dir.path(), &[], text).unwrap();
        assert_eq!(b.scans[1].output, dir.path().join("out/y-s.obj"));

        std::fs::write(dir.path().join("file"), b"").unwrap();
        let text = "[input]\npaths = [\"a.ply\"]\n[output]\ndir = \"file\"\n";
        let p = problems(batch_in(dir.path(), &[], text).unwrap_err());
        assert!(p[0].at == "output.dir" && p[0].message.contains("is a file"), "{p:?}");

        let text = "[input]\npaths = [\"a.ply\"]\n[output]\nname = \"{stme}.ply\"\n";
        let p = problems(batch_in(dir.path(), &[], text).unwrap_err());
        assert!(
            p.iter().any(|p| p.at == "output.name" && p.message.contains("unknown placeholder {stme}")),
            "{p:?}"
        );
    }

    #[test]
    fn run_refuses_a_batch_config() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("b.toml"), "[input]\npaths = [\"a.ply\"]\n").unwrap();
        let c = Config::load(&dir.path().join("b.toml"), &[]).unwrap();
        assert!(c.problems()[0].message.contains("cubist batch"), "{:?}", c.problems());
    }
}
