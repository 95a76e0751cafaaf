//! Every file in `configs/` stays valid, and the reference config lists the defaults.

use std::path::Path;

use cubist_pipeline::Config;
use cubist_pipeline::study::Study;

fn configs() -> Vec<std::path::PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let mut v: Vec<_> = std::fs::read_dir(&dir)
        .expect("configs/ is listable")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_config_parses_and_validates() {
    let files = configs();
    let names: Vec<_> = files.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    for expected in ["demo.toml", "igea-1m.toml", "reference.toml", "study.toml"] {
        assert!(names.iter().any(|n| n == expected), "configs/{expected} missing: {names:?}");
    }
    for p in &files {
        let text = std::fs::read_to_string(p).unwrap();
        if text.contains("[sweep]") {
            let s = Study::load(p).unwrap_or_else(|e| panic!("{e}"));
            Config::load(&s.base, &s.set).unwrap_or_else(|e| panic!("{e}"));
            continue;
        }
        let c = Config::load(p, &[]).unwrap_or_else(|e| panic!("{e}"));
        // The only problem allowed is a missing input outside the repository (the shared
        // million-face scan on a machine without it).
        for problem in c.problems() {
            assert!(
                problem.at == "input.path" && c.spec.input.path.starts_with("../../shared"),
                "{}: {problem}",
                p.display()
            );
        }
    }
}

#[test]
fn reference_config_is_the_defaults() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/reference.toml");
    let reference = Config::load(&p, &[]).unwrap().spec;
    let minimal = Config::from_text("[input]\npath = \"../data/creature.ply\"\n", &p, &[]).unwrap().spec;
    assert_eq!(reference.output, minimal.output);
    assert_eq!(reference.cache, minimal.cache);
    assert_eq!(reference.clean, minimal.clean);
    assert_eq!(reference.decimate, minimal.decimate);
    assert_eq!(reference.upsample, minimal.upsample);
    assert_eq!(reference.report, minimal.report);
    assert_eq!(reference.stylize, minimal.stylize);
    assert_eq!(reference, minimal);
}

#[test]
fn demo_runs_on_the_shipped_pebble() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/demo.toml");
    let c = Config::load(&p, &[]).unwrap();
    assert!(c.input_path().exists(), "{}", c.input_path().display());
}

/// The pipeline's stylization defaults are the stylize crate's for a decimated mesh, and a
/// config's own value still wins.
#[test]
fn stylize_defaults_are_the_decimated_ones() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/demo.toml");
    let spec = Config::from_text("[input]\npath = \"x.ply\"\n", &p, &[]).unwrap().spec;
    assert_eq!(spec.stylize, cubist_stylize::Params::for_decimated());
    assert_ne!(spec.stylize, cubist_stylize::Params::default());
    let spec =
        Config::from_text("[input]\npath = \"x.ply\"\n[stylize]\nnonnegative_weights = false\n", &p, &[])
            .unwrap()
            .spec;
    assert!(!spec.stylize.nonnegative_weights);
    assert_eq!(spec.stylize.acceleration, cubist_stylize::Params::for_decimated().acceleration);
}
