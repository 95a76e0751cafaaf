//! [`Config`]: a [`Spec`] read from a file, with `--set` overrides applied and paths resolved
//! against the config's directory; [`Config::problems`] checks every value at once.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{Error, Problem};
use crate::spec::Spec;

/// A loaded configuration.
#[derive(Debug, Clone)]
pub struct Config {
    /// The configuration file as given.
    pub path: PathBuf,
    /// The directory relative paths are resolved against (the config file's).
    pub base_dir: PathBuf,
    /// The spec after the overrides that apply.
    pub spec: Spec,
    /// The overrides that do not apply (bad syntax, unknown key, wrong type), reported with
    /// the value problems by [`Config::problems`] so that one run lists everything.
    pub override_problems: Vec<Problem>,
}

/// A parsed `--set key.path=value` assignment.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The assignment as written, for messages.
    pub text: String,
    /// The dotted key, split (`["stylize", "lambda"]`).
    pub key: Vec<String>,
    /// The value: TOML when it parses as a TOML value (`0.4`, `true`, `[1, 2]`, `"x"`),
    /// otherwise the text as a string (so `--set output.path=out/a.ply` needs no quotes).
    pub value: toml::Value,
}

impl Override {
    /// Parses `key.path=value`.
    ///
    /// # Errors
    /// A [`Problem`] for a missing `=` or an empty key segment.
    pub fn parse(text: &str) -> Result<Self, Problem> {
        let at = format!("--set {text}");
        let Some((key, value)) = text.split_once('=') else {
            return Err(Problem { at, message: "expected KEY=VALUE, e.g. stylize.lambda=0.4".into() });
        };
        let key: Vec<String> = key.trim().split('.').map(|s| s.trim().to_owned()).collect();
        if key.iter().any(String::is_empty) {
            return Err(Problem { at, message: "empty key segment".into() });
        }
        let value = parse_value(value.trim());
        Ok(Self { text: text.to_owned(), key, value })
    }

    /// The dotted key.
    pub fn dotted_key(&self) -> String {
        self.key.join(".")
    }
}

/// A string as a TOML value, falling back to a plain string.
pub fn parse_value(text: &str) -> toml::Value {
    match toml::from_str::<toml::Table>(&format!("v = {text}")) {
        Ok(mut t) => t.remove("v").unwrap_or_else(|| toml::Value::String(text.to_owned())),
        Err(_) => toml::Value::String(text.to_owned()),
    }
}

/// Sets `value` at the dotted `key` in `table`, creating tables on the way.
///
/// # Errors
/// A message when a segment on the way is not a table.
pub fn set_in(table: &mut toml::Table, key: &[String], value: toml::Value) -> Result<(), String> {
    let Some((last, path)) = key.split_last() else {
        return Err("empty key".into());
    };
    let mut t = table;
    for (i, seg) in path.iter().enumerate() {
        let entry = t.entry(seg.clone()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(inner) => inner,
            _ => return Err(format!("{} is not a table", key[..=i].join("."))),
        };
    }
    t.insert(last.clone(), value);
    Ok(())
}

impl Config {
    /// Reads and parses `path`, then applies `overrides` in order.
    ///
    /// # Errors
    /// [`Error::ReadConfig`] when the file cannot be read; [`Error::Config`] with the parse
    /// error (with `file:line:column` and the section). Failing overrides are kept in
    /// [`Config::override_problems`].
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, Error> {
        let bytes = cubist_io::read_file(path).map_err(|e| match e {
            cubist_io::Error::Io { source, .. } => Error::ReadConfig { path: path.to_path_buf(), source },
            other => Error::Mesh(other),
        })?;
        let text = String::from_utf8(bytes).map_err(|e| Error::ReadConfig {
            path: path.to_path_buf(),
            source: std::io::Error::new(std::io::ErrorKind::InvalidData, format!("not UTF-8 text: {e}")),
        })?;
        Self::from_text(&text, path, overrides)
    }

    /// As [`Config::load`] with the file's text given.
    ///
    /// # Errors
    /// As [`Config::load`].
    pub fn from_text(text: &str, path: &Path, overrides: &[String]) -> Result<Self, Error> {
        let config_error = |problems| Error::Config { path: path.to_path_buf(), problems };
        let name = path.display().to_string();
        // Deserialising from the text (not from a `Table`) keeps spans, so an unknown key or a
        // wrong type is reported at its line.
        let spec: Spec = toml::from_str(text).map_err(|e| config_error(all_problems(&name, text, &e)))?;
        let mut table: toml::Table =
            toml::from_str(text).map_err(|e| config_error(vec![parse_problem(&name, text, &e)]))?;
        let mut problems = Vec::new();
        let mut spec = if overrides.is_empty() {
            spec
        } else {
            let mut last_good = spec;
            for text in overrides {
                let o = match Override::parse(text) {
                    Ok(o) => o,
                    Err(p) => {
                        problems.push(p);
                        continue;
                    }
                };
                let mut candidate = table.clone();
                if let Err(message) = set_in(&mut candidate, &o.key, o.value.clone()) {
                    problems.push(Problem { at: format!("--set {}", o.text), message });
                    continue;
                }
                // Each override is checked on its own so that its error names it; a failing
                // one is left out and the others still apply (all problems are reported).
                match Spec::deserialize(toml::Value::Table(candidate.clone())) {
                    Ok(s) => {
                        table = candidate;
                        last_good = s;
                    }
                    Err(e) => problems.push(Problem {
                        at: format!("--set {}", o.text),
                        message: format!("{} (for key {})", e.message().trim(), o.dotted_key()),
                    }),
                }
            }
            last_good
        };
        apply_pipeline_defaults(&mut spec, &table);
        Ok(Self { path: path.to_path_buf(), base_dir: base_dir_of(path), spec, override_problems: problems })
    }

    /// Resolves a path of the config against its directory.
    pub fn resolve(&self, p: &Path) -> PathBuf {
        if p.is_absolute() { p.to_path_buf() } else { self.base_dir.join(p) }
    }

    /// The input mesh.
    pub fn input_path(&self) -> PathBuf {
        self.resolve(&self.spec.input.path)
    }

    /// The output mesh: `[output] path`, or `[output] name` (default `{stem}-cubic.ply`)
    /// filled in for the input, in `[output] dir` (default `out`).
    pub fn output_path(&self) -> PathBuf {
        let out = &self.spec.output;
        match &out.path {
            Some(p) => self.resolve(p),
            None => {
                let template = out.name.as_deref().unwrap_or(crate::spec::DEFAULT_OUTPUT_NAME);
                // A bad template is reported by `problems`; the path is then only for messages.
                let name =
                    output_name(template, &self.spec.input.path).unwrap_or_else(|_| template.to_owned());
                self.resolve(out.dir.as_deref().unwrap_or(Path::new("out"))).join(name)
            }
        }
    }

    /// The cache directory: `[cache] dir`, or `.cubist-cache` beside the config.
    pub fn cache_dir(&self) -> PathBuf {
        match &self.spec.cache.dir {
            Some(d) => self.resolve(d),
            None => self.base_dir.join(".cubist-cache"),
        }
    }

    /// The JSON report path from `[report] path`, if any.
    pub fn report_path(&self) -> Option<PathBuf> {
        self.spec.report.path.as_deref().map(|p| self.resolve(p))
    }

    /// The files a run reads (the config, the input) and writes (the output, the report, the
    /// preview), for the check that none is written over another.
    pub fn file_plan(&self) -> cubist_io::FilePlan {
        cubist_io::FilePlan::new()
            .reads("config", &self.path)
            .reads("input mesh", self.input_path())
            .writes("output mesh", self.output_path())
            .writes_opt("report", self.report_path())
            .writes_opt("preview", self.spec.report.preview.as_deref().map(|p| self.resolve(p)))
    }

    /// The config field that names an output path of [`Config::file_plan`], for messages.
    pub(crate) fn field_of(&self, path: &Path) -> &'static str {
        if self.report_path().as_deref() == Some(path) {
            "report.path"
        } else if self.spec.report.preview.as_deref().map(|p| self.resolve(p)).as_deref() == Some(path) {
            "report.preview"
        } else {
            "output.path"
        }
    }

    /// Every problem with the values that can be seen without reading the input, each
    /// naming its field. The input's existence is checked too (a metadata call, not work).
    pub fn problems(&self) -> Vec<Problem> {
        let mut p = self.override_problems.clone();
        let input = &self.spec.input;
        if input.is_batch() {
            p.push(Problem::field(
                "input.paths",
                "this config names many inputs (paths, glob or [[input.scan]]); run it with `cubist batch`",
            ));
            return p;
        }
        if input.path.as_os_str().is_empty() {
            p.push(Problem::field("input.path", "missing: name the scan to process"));
            return p;
        }
        if let Some(template) = &self.spec.output.name
            && let Err(message) = output_name(template, &input.path)
        {
            p.push(Problem::field("output.name", message));
        }
        p.extend(crate::validate::static_problems(self));
        p
    }

    /// A config for one scan of a batch: `table` is a whole single-run config (with
    /// `[input] path` and no batch keys), read as if it were the file at `path`.
    ///
    /// # Errors
    /// The deserialiser's message when `table` is no valid config.
    pub fn from_table(table: toml::Table, path: &Path) -> Result<Self, String> {
        let mut spec = Spec::deserialize(toml::Value::Table(table.clone()))
            .map_err(|e| e.message().trim().to_owned())?;
        apply_pipeline_defaults(&mut spec, &table);
        Ok(Self {
            path: path.to_path_buf(),
            base_dir: base_dir_of(path),
            spec,
            override_problems: Vec::new(),
        })
    }
}

/// The directory a config's relative paths are resolved against: its own.
fn base_dir_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// `[output] name`'s template filled in for `input`: `{stem}` is its file name without the
/// extension, `{parent}` the name of the folder holding it.
///
/// # Errors
/// A message naming an unknown or unclosed placeholder, or a template that is no plain file
/// name.
pub fn output_name(template: &str, input: &Path) -> Result<String, String> {
    let stem = input.file_stem().map_or_else(|| "output".to_owned(), |s| s.to_string_lossy().into_owned());
    let parent = input
        .parent()
        .and_then(Path::file_name)
        .map_or_else(|| "scans".to_owned(), |s| s.to_string_lossy().into_owned());
    let mut out = String::new();
    let mut rest = template;
    while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        let Some(close) = rest[open..].find('}') else {
            return Err(format!("{template:?}: unclosed '{{' (placeholders are {{stem}} and {{parent}})"));
        };
        match &rest[open + 1..open + close] {
            "stem" => out.push_str(&stem),
            "parent" => out.push_str(&parent),
            other => {
                return Err(format!(
                    "{template:?}: unknown placeholder {{{other}}} (expected {{stem}} or {{parent}})"
                ));
            }
        }
        rest = &rest[open + close + 1..];
    }
    out.push_str(rest);
    if out.is_empty() || out.contains('/') || out.contains('\\') || out == "." || out == ".." {
        return Err(format!("{template:?}: must give a plain file name (the folder is output.dir)"));
    }
    Ok(out)
}

/// Sets the fields whose pipeline default differs from the stage crate's own default, where
/// the config (with its overrides, `table`) leaves them out. The stage crates default to the
/// reference's behaviour; the pipeline defaults to what serves a scan best.
fn apply_pipeline_defaults(spec: &mut Spec, table: &toml::Table) {
    let given = |section: &str, key: &str| {
        table.get(section).and_then(toml::Value::as_table).is_some_and(|t| t.contains_key(key))
    };
    apply_decimated_defaults(&mut spec.stylize, |key| given("stylize", key));
}

/// Gives the stylization parameters a config's `[stylize]` table left out (`given(key)` is
/// false) the values of [`cubist_stylize::Params::for_decimated`] instead of the crate's
/// defaults: the pipeline's stylize stage runs on a decimated mesh, and so does `cubist
/// stylize --decimated`, so no second place can disagree with the stylize crate.
pub fn apply_decimated_defaults(params: &mut cubist_stylize::Params, given: impl Fn(&str) -> bool) {
    let decimated = cubist_stylize::Params::for_decimated();
    if !given("acceleration") {
        params.acceleration = decimated.acceleration;
    }
    if !given("nonnegative_weights") {
        params.nonnegative_weights = decimated.nonnegative_weights;
    }
}

/// Every problem of a config that does not deserialise: `first` (where serde stopped, with its
/// line), then each other key of the file that fails on its own, so that one run lists them
/// all. Each key is tried alone in its section (every field but `[input] path` has a default).
fn all_problems(name: &str, text: &str, first: &toml::de::Error) -> Vec<Problem> {
    let mut problems = vec![parse_problem(name, text, first)];
    let Ok(table) = toml::from_str::<toml::Table>(text) else { return problems };
    let input = table
        .get("input")
        .filter(|i| Spec::deserialize(single("input", (*i).clone(), None)).is_ok())
        .cloned()
        .unwrap_or_else(|| {
            let mut t = toml::Table::new();
            t.insert("path".into(), toml::Value::String("input.ply".into()));
            toml::Value::Table(t)
        });
    for (section, value) in &table {
        let tried: Vec<(String, toml::Value)> = match value.as_table() {
            Some(t) if section != "input" => t
                .iter()
                .map(|(k, v)| {
                    let mut one = toml::Table::new();
                    one.insert(k.clone(), v.clone());
                    (format!("{section}.{k}"), single(section, toml::Value::Table(one), Some(&input)))
                })
                .collect(),
            _ => vec![(
                section.clone(),
                single(section, value.clone(), (section != "input").then_some(&input)),
            )],
        };
        for (at, doc) in tried {
            if let Err(e) = Spec::deserialize(doc) {
                let message = e.message().trim().to_owned();
                if !problems[0].message.starts_with(&message) {
                    problems.push(Problem { at, message });
                }
            }
        }
    }
    problems
}

/// A one-section document, with a valid `[input]` beside it.
fn single(section: &str, value: toml::Value, input: Option<&toml::Value>) -> toml::Value {
    let mut t = toml::Table::new();
    if let Some(i) = input {
        t.insert("input".into(), i.clone());
    }
    t.insert(section.to_owned(), value);
    toml::Value::Table(t)
}

/// A TOML error as `file:line:column: message (in [section])`.
fn parse_problem(name: &str, text: &str, e: &toml::de::Error) -> Problem {
    let message = e.message().trim().to_owned();
    match e.span() {
        Some(span) => {
            let (line, col) = line_col(text, span.start);
            let section = section_at(text, span.start);
            let message = match section {
                Some(s) if !message.contains(&format!("[{s}]")) => format!("{message} (in [{s}])"),
                _ => message,
            };
            Problem { at: format!("{name}:{line}:{col}"), message }
        }
        None => Problem { at: name.to_owned(), message },
    }
}

/// 1-based line and column (in characters) of a byte offset.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..floor_char_boundary(text, offset)];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

fn floor_char_boundary(text: &str, mut i: usize) -> usize {
    while i > 0 && !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// The `[table]` header in force at a byte offset, if any.
fn section_at(text: &str, offset: usize) -> Option<String> {
    let before = &text[..floor_char_boundary(text, offset.min(text.len()))];
    before.lines().rev().find_map(|l| {
        let l = l.trim();
        (l.starts_with('[') && l.ends_with(']'))
            .then(|| l.trim_start_matches('[').trim_end_matches(']').trim().to_owned())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The smallest useful config.
    const MINIMAL: &str = "[input]\npath = \"scan.ply\"\n[output]\npath = \"out/scan-cubic.ply\"\n[decimate]\ntarget_faces = 20000\n[stylize]\nlambda = 0.2\n";

    fn load(text: &str, overrides: &[&str]) -> Result<Config, Error> {
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        Config::from_text(text, Path::new("dir/job.toml"), &o)
    }

    fn problems(e: Error) -> Vec<Problem> {
        match e {
            Error::Config { problems, .. } => problems,
            other => panic!("not a config error: {other}"),
        }
    }

    #[test]
    fn minimal_config_and_defaults() {
        let c = load(MINIMAL, &[]).unwrap();
        assert_eq!(c.input_path(), Path::new("dir/scan.ply"));
        assert_eq!(c.output_path(), Path::new("dir/out/scan-cubic.ply"));
        assert_eq!(c.cache_dir(), Path::new("dir/.cubist-cache"));
        assert_eq!(c.spec.decimate.target_faces, Some(20000));
        let c = load("[input]\npath = \"/abs/scan.obj\"\n", &[]).unwrap();
        assert_eq!(c.output_path(), Path::new("dir/out/scan-cubic.ply"));
        assert_eq!(c.input_path(), Path::new("/abs/scan.obj"));
    }

    #[test]
    fn unknown_key_names_key_line_and_section() {
        let text = "[input]\npath = \"a.ply\"\n\n[decimate]\ntarget_faces = 10\ntarget_facez = 3\n";
        let p = problems(load(text, &[]).unwrap_err());
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].at, "dir/job.toml:6:1");
        assert!(p[0].message.contains("unknown field `target_facez`"), "{}", p[0].message);
        assert!(p[0].message.contains("[decimate]"), "{}", p[0].message);
    }

    #[test]
    fn overrides_are_type_checked_and_all_reported() {
        let c = load(MINIMAL, &["decimate.target_faces=500", "output.path=o/x.obj", "stylize.lambda=0.4"])
            .unwrap();
        assert_eq!(c.spec.decimate.target_faces, Some(500));
        assert_eq!(c.spec.stylize.lambda, 0.4);
        assert_eq!(c.output_path(), Path::new("dir/o/x.obj"));
        let c = load(MINIMAL, &["stylize.lambda=abc", "stylize.lamda=1", "noequals", "stylize.lambda=0.4"])
            .unwrap();
        assert_eq!(c.spec.stylize.lambda, 0.4);
        let p = c.override_problems;
        assert_eq!(p.len(), 3, "{p:?}");
        assert!(p[0].at.contains("stylize.lambda=abc") && p[0].message.contains("invalid type"), "{p:?}");
        assert!(p[1].message.contains("unknown field `lamda`"), "{p:?}");
        assert!(p[2].message.contains("KEY=VALUE"), "{p:?}");
    }

    #[test]
    fn pipeline_defaults_apply_unless_given() {
        use cubist_stylize::Acceleration;
        let c = load(MINIMAL, &[]).unwrap();
        assert_eq!(c.spec.stylize.acceleration, cubist_stylize::Params::for_decimated().acceleration);
        assert!(c.spec.stylize.nonnegative_weights);
        assert!(!cubist_stylize::Params::default().nonnegative_weights);
        let signed = format!("{MINIMAL}nonnegative_weights = false\n");
        assert!(!load(&signed, &[]).unwrap().spec.stylize.nonnegative_weights);
        assert_ne!(cubist_stylize::Params::for_decimated().acceleration, Acceleration::default());
        let plain = format!("{MINIMAL}acceleration = \"none\"\n");
        assert_eq!(load(&plain, &[]).unwrap().spec.stylize.acceleration, Acceleration::None);
        let c = load(MINIMAL, &["stylize.acceleration=none"]).unwrap();
        assert_eq!(c.spec.stylize.acceleration, Acceleration::None);
        let c = load(&plain, &["stylize.acceleration={ anderson = { m = 3 } }"]).unwrap();
        assert_eq!(c.spec.stylize.acceleration, Acceleration::Anderson { m: 3 });
        // A failing override leaves the config's own value in force.
        let c = load(&plain, &["stylize.acceleration=fast"]).unwrap();
        assert_eq!(c.spec.stylize.acceleration, Acceleration::None);
        assert_eq!(c.override_problems.len(), 1);
    }

    #[test]
    fn line_and_column() {
        assert_eq!(line_col("ab\ncd\n", 4), (2, 2));
        assert_eq!(line_col("ab", 0), (1, 1));
    }
}
