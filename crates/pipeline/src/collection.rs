//! Timing over a collection: the `cubist batch --report` files of one or more batches read
//! back, each computed stage's wall time against the scan's input faces, and a least-squares
//! line `wall = a + b * faces` per stage giving the cost per million faces (`b * 10^6`).
//!
//! Only stages that were computed are samples (`miss`, `forced`, `recovered`, or never cached);
//! a cache hit measures a read, not the stage. Results: `OUT/collection.csv` (one row per
//! sample), `OUT/collection.json` (the samples and the fits) and `OUT/collection.svg` (the
//! samples as dots and each stage's fitted line, its cost per million faces in the legend).

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::Stage;
use crate::batch_report::BatchReport;
use crate::error::Error;

/// One computed stage of one scan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sample {
    /// The scan.
    pub scan: String,
    /// The stage.
    pub stage: String,
    /// Faces of the scan's input.
    pub faces: u64,
    /// Wall time of the stage, seconds.
    pub wall_s: f64,
}

/// A stage's fitted line `wall_s = intercept_s + per_million_faces_s * faces / 10^6`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fit {
    /// The stage.
    pub stage: String,
    /// Samples fitted.
    pub samples: usize,
    /// The time at zero faces, seconds (`a`).
    pub intercept_s: f64,
    /// Seconds per million input faces (`b * 10^6`).
    pub per_million_faces_s: f64,
}

/// What a collection study produced.
#[derive(Debug, Clone, Serialize)]
pub struct CollectionReport {
    /// The batch reports read.
    pub reports: Vec<PathBuf>,
    /// Every computed stage of every scan, in report, scan and stage order.
    pub samples: Vec<Sample>,
    /// One fit per stage with samples at two or more face counts.
    pub fits: Vec<Fit>,
    /// The files written.
    pub files: Vec<PathBuf>,
}

/// The least-squares line through `points` (`None` with fewer than two distinct x).
pub fn least_squares(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    // Fewer than two distinct x leave the slope undetermined.
    if points.len() < 2 || sxx <= 0.0 {
        return None;
    }
    let b = sxy / sxx;
    Some((my - b * mx, b))
}

impl CollectionReport {
    /// Reads batch reports (JSON, as `cubist batch --report FILE.json` writes) and fits each
    /// stage.
    ///
    /// # Errors
    /// [`Error::ReadConfig`] for a file that cannot be read, [`Error::Config`] naming a file
    /// that is not a batch report.
    pub fn from_batch_reports(paths: &[PathBuf]) -> Result<Self, Error> {
        let mut samples = Vec::new();
        for path in paths {
            let bytes =
                std::fs::read(path).map_err(|source| Error::ReadConfig { path: path.clone(), source })?;
            let report: BatchReport = serde_json::from_slice(&bytes).map_err(|e| Error::Config {
                path: path.clone(),
                problems: vec![crate::Problem {
                    at: path.display().to_string(),
                    message: format!("not a `cubist batch --report` JSON file: {e}"),
                }],
            })?;
            for scan in &report.scans {
                for st in scan.stages.iter().filter(|st| st.cache.computed()) {
                    samples.push(Sample {
                        scan: scan.scan.clone(),
                        stage: st.stage.name().to_owned(),
                        faces: scan.faces,
                        wall_s: st.wall_s,
                    });
                }
            }
        }
        let fits = Stage::ALL
            .iter()
            .filter_map(|stage| {
                let points: Vec<(f64, f64)> = samples
                    .iter()
                    .filter(|s| s.stage == stage.name())
                    .map(|s| (s.faces as f64, s.wall_s))
                    .collect();
                let (a, b) = least_squares(&points)?;
                Some(Fit {
                    stage: stage.name().to_owned(),
                    samples: points.len(),
                    intercept_s: a,
                    per_million_faces_s: b * 1e6,
                })
            })
            .collect();
        Ok(Self { reports: paths.to_vec(), samples, fits, files: Vec::new() })
    }

    /// The samples as CSV, with a header.
    pub fn csv(&self) -> String {
        let mut out = String::from("scan,stage,faces,wall_s\n");
        for s in &self.samples {
            let scan = crate::batch_report::csv_field(&s.scan);
            out.push_str(&format!("{scan},{},{},{:.6}\n", s.stage, s.faces, s.wall_s));
        }
        out
    }

    /// The figure: samples as dots (x in millions of faces) and each stage's fitted line.
    fn figure(&self) -> crate::plot::Figure {
        let series = self
            .fits
            .iter()
            .map(|f| {
                let dots: Vec<(f64, f64)> = self
                    .samples
                    .iter()
                    .filter(|s| s.stage == f.stage)
                    .map(|s| (s.faces as f64 / 1e6, s.wall_s))
                    .collect();
                let (x0, x1) = dots
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
                let at = |x: f64| (x, f.intercept_s + f.per_million_faces_s * x);
                crate::plot::Series {
                    label: format!(
                        "{}: {:.3} s per M faces {:+.3} s",
                        f.stage, f.per_million_faces_s, f.intercept_s
                    ),
                    line: vec![at(x0), at(x1)],
                    dots,
                    ..Default::default()
                }
            })
            .collect();
        crate::plot::Figure {
            title: format!(
                "time per stage against input faces, {} scans",
                self.samples.iter().map(|s| &s.scan).collect::<std::collections::BTreeSet<_>>().len()
            ),
            x_label: "input faces (millions)".into(),
            y_label: "wall time of the stage, s".into(),
            series,
        }
    }

    /// Writes `collection.csv`, `collection.json` and `collection.svg` into `out` (made if
    /// missing), each atomically.
    ///
    /// # Errors
    /// [`Error::Io`] when `out` cannot be made, [`Error::Mesh`] when a file cannot be written.
    pub fn write(&mut self, out: &Path) -> Result<(), Error> {
        std::fs::create_dir_all(out).map_err(|source| Error::Io {
            path: out.to_path_buf(),
            action: "create",
            source,
        })?;
        let write = |path: &Path, bytes: &[u8]| {
            cubist_io::write_atomically(path, |w| w.write_all(bytes)).map_err(Error::Mesh)
        };
        let (csv, json, svg) =
            (out.join("collection.csv"), out.join("collection.json"), out.join("collection.svg"));
        write(&csv, self.csv().as_bytes())?;
        write(&svg, crate::plot::svg(&self.figure()).as_bytes())?;
        self.files = vec![csv, json.clone(), svg];
        write(&json, &serde_json::to_vec_pretty(self).unwrap_or_default())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn the_fit_recovers_a_known_line() {
        let points: Vec<(f64, f64)> =
            (1..=5).map(|i| (i as f64 * 1e5, 0.25 + 3.0e-6 * i as f64 * 1e5)).collect();
        let (a, b) = least_squares(&points).unwrap();
        assert!((a - 0.25).abs() < 1e-12 && (b - 3.0e-6).abs() < 1e-15, "{a} {b}");
        assert_eq!(least_squares(&[(1.0, 2.0), (1.0, 3.0)]), None);
        assert_eq!(least_squares(&[]), None);
    }
}
