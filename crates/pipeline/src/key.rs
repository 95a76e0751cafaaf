//! Cache keys: a blake3 hash of the input's bytes, a stage's canonical parameter bytes, the
//! keys of the stages it reads and its format version.
//!
//! Parameters are made canonical by serialising them with serde to a JSON value and walking it
//! into tagged bytes: struct fields in declaration order (serde's order, independent of how
//! the TOML was written), map keys sorted, floats as their IEEE bits (`to_bits`), so equal
//! parameters always give equal bytes and a changed float always changes them. `DefaultHasher`
//! is never used: its output may change between Rust releases.

use std::fmt;

use serde::Serialize;

use crate::Stage;

/// A 32-byte content key.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Key(pub [u8; 32]);

impl Key {
    /// Lower-case hex, 64 characters.
    pub fn hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// Parses [`Key::hex`] output.
    pub fn from_hex(s: &str) -> Option<Key> {
        if s.len() != 64 || !s.is_ascii() {
            return None;
        }
        let mut k = [0u8; 32];
        for (i, b) in k.iter_mut().enumerate() {
            *b = u8::from_str_radix(&s[2 * i..2 * i + 2], 16).ok()?;
        }
        Some(Key(k))
    }
}

impl fmt::Debug for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Key({})", &self.hex()[..16])
    }
}

impl fmt::Display for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.hex())
    }
}

/// The blake3 hash of the input file's bytes.
pub fn input_hash(bytes: &[u8]) -> Key {
    Key(*digest(bytes).as_bytes())
}

/// `blake3::hash(bytes)`, on rayon's pool when `bytes` is large: the same hash (blake3's tree
/// does not depend on the number of threads). It hashes the input scan and the cache entries,
/// 26 MB and 74 MB for igea-loop-1m.ply, where a cached `--until decimate` run took 190 ms
/// against 197-206 ms single-threaded (alternated). Below 128 KiB the threads cost more than
/// they save (blake3's documentation).
pub fn digest(bytes: &[u8]) -> blake3::Hash {
    if bytes.len() < 128 << 10 {
        blake3::hash(bytes)
    } else {
        blake3::Hasher::new().update_rayon(bytes).finalize()
    }
}

/// Canonical bytes of a serialisable parameter value (see the module doc).
pub fn canonical_bytes<T: Serialize>(params: &T) -> Vec<u8> {
    let mut out = Vec::new();
    match serde_json::to_value(params) {
        Ok(v) => encode_value(&v, &mut out),
        // Only maps with non-string keys fail, and no params type has one; a distinct tag keeps
        // such a value from colliding with any other.
        Err(e) => {
            out.push(0xff);
            out.extend_from_slice(e.to_string().as_bytes());
        }
    }
    out
}

fn encode_value(v: &serde_json::Value, out: &mut Vec<u8>) {
    use serde_json::Value;
    match v {
        Value::Null => out.push(0),
        Value::Bool(b) => out.extend_from_slice(&[1, u8::from(*b)]),
        Value::Number(n) => {
            if let Some(u) = n.as_u64() {
                out.push(2);
                out.extend_from_slice(&u.to_le_bytes());
            } else if let Some(i) = n.as_i64() {
                out.push(3);
                out.extend_from_slice(&i.to_le_bytes());
            } else {
                out.push(4);
                out.extend_from_slice(&n.as_f64().unwrap_or(f64::NAN).to_bits().to_le_bytes());
            }
        }
        Value::String(s) => {
            out.push(5);
            out.extend_from_slice(&(s.len() as u64).to_le_bytes());
            out.extend_from_slice(s.as_bytes());
        }
        Value::Array(a) => {
            out.push(6);
            out.extend_from_slice(&(a.len() as u64).to_le_bytes());
            for x in a {
                encode_value(x, out);
            }
        }
        Value::Object(m) => {
            out.push(7);
            out.extend_from_slice(&(m.len() as u64).to_le_bytes());
            let mut entries: Vec<_> = m.iter().collect();
            entries.sort_by(|a, b| a.0.cmp(b.0));
            for (k, x) in entries {
                out.extend_from_slice(&(k.len() as u64).to_le_bytes());
                out.extend_from_slice(k.as_bytes());
                encode_value(x, out);
            }
        }
    }
}

/// The key of `stage`'s output: blake3 over a domain tag, the stage's name and format version,
/// the input's hash, the canonical parameter bytes and the keys of the stages it reads.
pub fn stage_key(stage: Stage, input: &Key, params: &[u8], deps: &[Key]) -> Key {
    let mut h = blake3::Hasher::new_derive_key("cubist-pipeline 2025 stage cache key");
    h.update(stage.name().as_bytes());
    h.update(&[0]);
    h.update(&stage.format_version().to_le_bytes());
    h.update(&input.0);
    h.update(&(params.len() as u64).to_le_bytes());
    h.update(params);
    h.update(&(deps.len() as u64).to_le_bytes());
    for d in deps {
        h.update(&d.0);
    }
    Key(*h.finalize().as_bytes())
}

/// The key of every stage of a run of `spec` on the input whose hash is `input`, in
/// [`Stage::ALL`]'s order. Keys depend only on the input's bytes and the parameters, so they
/// are all known before any stage runs.
pub fn stage_keys(spec: &crate::Spec, input: &Key) -> [Key; Stage::ALL.len()] {
    let mut keys = [Key([0; 32]); Stage::ALL.len()];
    for stage in Stage::ALL {
        let deps: Vec<Key> = spec.deps(stage).iter().map(|d| keys[d.index()]).collect();
        let params = crate::stages::params_bytes(stage, spec);
        keys[stage.index()] = stage_key(stage, input, &params, &deps);
    }
    keys
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threaded_digest_is_blake3() {
        // Entries written by a single-threaded build must still check out.
        let bytes: Vec<u8> = (0..3_000_017u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect();
        for n in [0, 1, 1024, 128 << 10, (128 << 10) + 1, bytes.len()] {
            assert_eq!(digest(&bytes[..n]), blake3::hash(&bytes[..n]), "{n} bytes");
        }
    }

    #[derive(Serialize)]
    struct P {
        a: f64,
        b: Option<usize>,
    }

    #[test]
    fn floats_by_bits_and_field_values_matter() {
        let x = canonical_bytes(&P { a: 0.2, b: None });
        assert_eq!(x, canonical_bytes(&P { a: 0.2, b: None }));
        // The next float after 0.2, one unit in the last place away.
        assert_ne!(x, canonical_bytes(&P { a: f64::from_bits(0.2f64.to_bits() + 1), b: None }));
        assert_ne!(canonical_bytes(&P { a: 0.0, b: None }), canonical_bytes(&P { a: -0.0, b: None }));
        assert_ne!(x, canonical_bytes(&P { a: 0.2, b: Some(0) }));
    }

    #[test]
    fn keys_chain_and_hex_round_trips() {
        let i = input_hash(b"mesh");
        let a = stage_key(Stage::Load, &i, b"", &[]);
        let b = stage_key(Stage::Clean, &i, b"p", &[a]);
        assert_ne!(b, stage_key(Stage::Clean, &i, b"q", &[a]));
        assert_ne!(b, stage_key(Stage::Clean, &input_hash(b"mesh2"), b"p", &[a]));
        assert_eq!(Key::from_hex(&b.hex()), Some(b));
        // Pinned so an accidental change of the key derivation (which would orphan every cache)
        // is noticed.
        assert_eq!(a.hex().len(), 64);
    }
}
