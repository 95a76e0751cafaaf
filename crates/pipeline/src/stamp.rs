//! Output stamps: a cache entry saying "the file at this path, of this size and modification
//! time, is the write stage's output for this key", so that a rerun of a batch skips a scan
//! whose output is up to date after hashing its input and reading one small entry, without
//! decoding a mesh.
//!
//! The stamp's key is the write stage's key (input bytes, every parameter, through
//! [`crate::key::stage_keys`]) together with the output's path: two scans with the same bytes
//! write two files and have two stamps. A changed parameter or input changes the key (no
//! stamp: the scan runs, reading what it can from the cache); a changed, replaced or deleted
//! output fails the size and time check. Stamps go through [`Cache`], so they are written by
//! rename, checksummed, and a corrupt one is a miss.

use std::path::Path;
use std::time::UNIX_EPOCH;

use serde::{Deserialize, Serialize};

use crate::cache::Slot;
use crate::config::Config;
use crate::key::{Key, stage_keys};
use crate::{Cache, Lookup, Stage};

/// The cache slot of output stamps.
pub const OUTPUT_SLOT: Slot = Slot { name: "output", version: 1 };

/// What a stamp records of the output file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
struct Stamp {
    output: String,
    bytes: u64,
    modified_ns: u128,
}

fn stamp_key(config: &Config, input: &Key) -> Key {
    let write = stage_keys(&config.spec, input)[Stage::Write.index()];
    let mut h = blake3::Hasher::new_derive_key("cubist-pipeline 2025 batch output stamp");
    h.update(&write.0);
    h.update(config.output_path().to_string_lossy().as_bytes());
    Key(*h.finalize().as_bytes())
}

fn observe(output: &Path) -> Option<Stamp> {
    let m = std::fs::metadata(output).ok()?;
    let modified_ns = m.modified().ok()?.duration_since(UNIX_EPOCH).ok()?.as_nanos();
    Some(Stamp { output: output.to_string_lossy().into_owned(), bytes: m.len(), modified_ns })
}

/// Whether `config`'s output is the write stage's result for its current input and
/// parameters. Reads and hashes the input; `false` when anything is missing or unreadable, or
/// when caching is off.
pub fn is_up_to_date(config: &Config) -> bool {
    if !config.spec.cache.enabled {
        return false;
    }
    let Ok(bytes) = cubist_io::read_file(&config.input_path()) else { return false };
    let key = stamp_key(config, &crate::key::input_hash(&bytes));
    let Lookup::Hit(payload) = Cache::new(config.cache_dir()).read(OUTPUT_SLOT, &key) else {
        return false;
    };
    let Ok(stamp) = serde_json::from_slice::<Stamp>(&payload) else { return false };
    observe(&config.output_path()).is_some_and(|now| now == stamp)
}

/// Records that `config`'s output was just written from the input whose hash is `input_hash`
/// (the [`crate::RunReport::input_hash`] of the run that wrote it). Nothing when caching is
/// off.
///
/// # Errors
/// [`crate::Error::Io`] when the output cannot be read or the stamp cannot be written.
pub fn record(config: &Config, input_hash: &str) -> Result<(), crate::Error> {
    if !config.spec.cache.enabled {
        return Ok(());
    }
    let output = config.output_path();
    let io =
        |source| crate::Error::Io { path: output.clone(), action: "read the output's size and time", source };
    let input = Key::from_hex(input_hash)
        .ok_or_else(|| io(std::io::Error::new(std::io::ErrorKind::InvalidInput, "no input hash")))?;
    let stamp = observe(&output).ok_or_else(|| io(std::io::Error::from(std::io::ErrorKind::NotFound)))?;
    let payload = serde_json::to_vec(&stamp).unwrap_or_default();
    Cache::new(config.cache_dir()).write(OUTPUT_SLOT, &stamp_key(config, &input), &payload)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn stamp_follows_input_parameters_and_output() {
        let dir = tempfile::tempdir().unwrap();
        let mesh = cubist_mesh::shapes::pebble(1);
        cubist_io::write_mesh(&dir.path().join("s.ply"), &mesh, &Default::default()).unwrap();
        let job = dir.path().join("job.toml");
        std::fs::write(&job, "[input]\npath = \"s.ply\"\n").unwrap();
        let c = Config::load(&job, &[]).unwrap();
        assert!(!is_up_to_date(&c));
        std::fs::create_dir_all(dir.path().join("out")).unwrap();
        std::fs::write(c.output_path(), b"result").unwrap();
        let hash = crate::key::input_hash(&std::fs::read(c.input_path()).unwrap()).hex();
        record(&c, &hash).unwrap();
        assert!(is_up_to_date(&c));
        assert!(!is_up_to_date(&Config::load(&job, &["stylize.lambda=0.3".into()]).unwrap()));
        std::fs::write(c.output_path(), b"another result").unwrap();
        assert!(!is_up_to_date(&c));
        record(&c, &hash).unwrap();
        assert!(is_up_to_date(&c));
        cubist_io::write_mesh(
            &dir.path().join("s.ply"),
            &cubist_mesh::shapes::pebble(2),
            &Default::default(),
        )
        .unwrap();
        assert!(!is_up_to_date(&c));
    }
}
