//! The cubist pipeline: a TOML [`Spec`] in, a stylized mesh and a [`RunReport`] out, with
//! every stage's output cached under a content key so that changing one parameter recomputes
//! only the stages it affects.
//!
//! # Where it sits
//! `mesh <- {io, decimate, stylize, upsample} <- pipeline <- cli`. The stage crates know
//! nothing of files, caches or configs; this crate turns a config into their `Params`, runs
//! them in order and keeps their outputs. It never prints: progress goes to an [`Observer`],
//! results to the [`RunReport`], and the `cubist` binary prints both.
//!
//! # Tour
//! * [`spec`]: the TOML sections and their defaults; [`config`]: reading a file, `--set`
//!   overrides, paths relative to the config; `validate`: every value checked before any
//!   work, all problems reported at once.
//! * [`Stage`]: load, clean, decimate, stylize, upsample, write, and what each reads.
//! * [`key`]: blake3 cache keys over the input's bytes, canonical parameter bytes, the keys of
//!   earlier stages and the stage's format version.
//! * [`cache`]: checksummed entries written by rename; `ls`, `clear`, `gc`.
//! * [`run()`]: the executor; [`report`]: what a run measured; `measure`: CPU time and peak
//!   memory from `/proc`.
//! * [`study`]: parameter sweeps with cold and warm timings, written as CSV, JSON and SVG.
//! * [`collection`]: batch reports read back, each stage's time against input faces, with its
//!   fitted cost per million faces.
//! * Many scans: [`batch`] expands a config naming many inputs into one config per scan;
//!   [`estimate`] reads face counts from headers and estimates each run's peak memory;
//!   [`shard`] splits a batch into size-balanced parts; [`plan`] orders the scans and admits
//!   them within a memory budget; [`stamp`] tells an up-to-date output without running;
//!   [`batch_report`] gathers every scan's stages; [`slurm`] writes the array job's script.
//!
//! ```
//! use cubist_pipeline::{Config, RunOptions, Silent, Stage, run};
//!
//! let dir = tempfile::tempdir()?;
//! cubist_io::write_mesh(&dir.path().join("scan.ply"), &cubist_mesh::shapes::pebble(2), &Default::default())?;
//! let toml = "[input]\npath = \"scan.ply\"\n[decimate]\ntarget_faces = 100\n";
//! std::fs::write(dir.path().join("job.toml"), toml)?;
//! let config = Config::load(&dir.path().join("job.toml"), &[])?;
//! let opts = RunOptions { until: Some(Stage::Decimate), ..RunOptions::default() };
//! let first = run(&config, &opts, &mut Silent)?;
//! assert!(first.stage(Stage::Decimate).unwrap().cache.computed());
//! let second = run(&config, &opts, &mut Silent)?;
//! assert_eq!(second.stage(Stage::Decimate).unwrap().cache, cubist_pipeline::CacheStatus::Hit);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod batch;
pub mod batch_report;
pub mod cache;
mod codec;
pub mod collection;
pub mod config;
mod error;
pub mod estimate;
pub mod key;
pub mod measure;
pub mod plan;
mod plot;
pub mod report;
mod run;
pub mod shard;
pub mod slurm;
pub mod spec;
mod stage;
pub mod stages;
pub mod stamp;
pub mod study;
mod validate;

pub use batch::{Batch, Scan};
pub use batch_report::{BatchReport, ScanRecord, ScanStatus};
pub use cache::{Cache, GcPolicy, Lookup, Payload};
pub use config::{Config, Override};
pub use error::{Error, Problem};
pub use key::Key;
pub use report::{CacheStatus, Counts, RunReport, StageReport};
pub use run::{Observer, RunOptions, Silent, run, with_threads};
pub use spec::Spec;
pub use stage::Stage;
pub use validate::InputInfo;
