//! An observer that asks the run to stop ends it at the next iteration, and the stopped stage
//! leaves neither a cache entry nor an output behind.

use cubist_pipeline::{Config, Error, Observer, RunOptions, Stage};

/// Asks to stop after `after` stylize iterations.
struct StopAfter {
    after: usize,
    seen: usize,
}

impl Observer for StopAfter {
    fn iteration(&mut self, _info: &cubist_stylize::IterationInfo, _tolerance: f64) {
        self.seen += 1;
    }

    fn interrupted(&mut self) -> bool {
        self.seen >= self.after
    }
}

fn entries(dir: &std::path::Path) -> usize {
    walk(dir).len()
}

fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let Ok(read) = std::fs::read_dir(dir) else { return Vec::new() };
    read.flat_map(|e| {
        let p = e.expect("a directory entry").path();
        if p.is_dir() { walk(&p) } else { vec![p] }
    })
    .collect()
}

#[test]
fn an_interrupted_stylization_caches_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("pebble.ply");
    cubist_io::write_mesh(&input, &cubist_mesh::shapes::pebble(3), &Default::default()).unwrap();
    let text = "[input]\npath = \"pebble.ply\"\n[output]\npath = \"out.ply\"\n[cache]\ndir = \"cache\"\n\
                [decimate]\ntarget_faces = 300\n[stylize]\nmax_iterations = 50\nreldv_tolerance = 1e-12\n";
    let config = Config::from_text(text, &dir.path().join("c.toml"), &[]).unwrap();

    let mut stop = StopAfter { after: 3, seen: 0 };
    let err = cubist_pipeline::run(&config, &RunOptions::default(), &mut stop).unwrap_err();
    assert!(matches!(err, Error::Interrupted { stage: Stage::Stylize }), "{err}");
    assert_eq!(stop.seen, 3, "stopped at the iteration it was asked to");
    assert!(!dir.path().join("out.ply").exists());
    // The clean and decimate stages before it are cached; the stylization is not.
    let cached = entries(&dir.path().join("cache"));

    let mut never = StopAfter { after: usize::MAX, seen: 0 };
    let report = cubist_pipeline::run(&config, &RunOptions::default(), &mut never).unwrap();
    let status = |s: Stage| report.stages.iter().find(|r| r.stage == s).unwrap().cache;
    assert_eq!(status(Stage::Decimate), cubist_pipeline::report::CacheStatus::Hit);
    assert_eq!(status(Stage::Stylize), cubist_pipeline::report::CacheStatus::Miss);
    assert_eq!(never.seen, 50);
    assert!(entries(&dir.path().join("cache")) > cached);

    // Asked before any stage computes, it stops before the first.
    let mut at_once = StopAfter { after: 0, seen: 0 };
    let forced = RunOptions { force: true, ..Default::default() };
    let err = cubist_pipeline::run(&config, &forced, &mut at_once).unwrap_err();
    assert!(matches!(err, Error::Interrupted { stage: Stage::Load }), "{err}");
}
