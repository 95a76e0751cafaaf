//! Payload encoding of stage outputs: flat little-endian buffers with their lengths, and the
//! stage crate's report as JSON. Decoding checks every length, so a payload that passed the
//! checksum but comes from a mismatched build still cannot produce a wrong mesh silently.

use cubist_mesh::TriMesh;

/// Appends to a payload.
#[derive(Default)]
pub struct Writer {
    /// The bytes so far.
    pub buf: Vec<u8>,
}

impl Writer {
    /// A `u64`.
    pub fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A length-prefixed byte string.
    pub fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.buf.extend_from_slice(b);
    }

    /// Length-prefixed positions.
    pub fn positions(&mut self, p: &[[f64; 3]]) {
        self.u64(p.len() as u64);
        self.buf.reserve(p.len() * 24);
        for x in p.iter().flatten() {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }

    /// Length-prefixed faces.
    pub fn faces(&mut self, f: &[[u32; 3]]) {
        self.u64(f.len() as u64);
        self.buf.reserve(f.len() * 12);
        for x in f.iter().flatten() {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }

    /// A mesh: positions then faces.
    pub fn mesh(&mut self, m: &TriMesh) {
        self.positions(m.positions());
        self.faces(m.faces());
    }

    /// A serialisable value as length-prefixed JSON.
    pub fn json<T: serde::Serialize>(&mut self, v: &T) {
        let text = serde_json::to_vec(v).unwrap_or_default();
        self.bytes(&text);
    }
}

/// Reads a payload.
pub struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

type R<T> = Result<T, String>;

impl<'a> Reader<'a> {
    /// Reads from the start of `b`.
    pub fn new(b: &'a [u8]) -> Self {
        Self { b, at: 0 }
    }

    fn take(&mut self, n: usize) -> R<&'a [u8]> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len()).ok_or_else(|| {
            format!("payload ends at byte {} but {} more are needed at {}", self.b.len(), n, self.at)
        })?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }

    /// A `u64`.
    pub fn u64(&mut self) -> R<u64> {
        let mut a = [0u8; 8];
        a.copy_from_slice(self.take(8)?);
        Ok(u64::from_le_bytes(a))
    }

    fn len(&mut self, elem: usize) -> R<usize> {
        let n = self.u64()?;
        let remaining = (self.b.len() - self.at) as u64;
        if n.saturating_mul(elem as u64) > remaining {
            return Err(format!("count {n} exceeds the payload"));
        }
        Ok(n as usize)
    }

    /// A length-prefixed byte string.
    pub fn bytes(&mut self) -> R<&'a [u8]> {
        let n = self.len(1)?;
        self.take(n)
    }

    /// Length-prefixed positions.
    pub fn positions(&mut self) -> R<Vec<[f64; 3]>> {
        let n = self.len(24)?;
        let raw = self.take(n * 24)?;
        Ok(raw
            .chunks_exact(24)
            .map(|c| {
                let f = |i: usize| {
                    let mut a = [0u8; 8];
                    a.copy_from_slice(&c[8 * i..8 * i + 8]);
                    f64::from_le_bytes(a)
                };
                [f(0), f(1), f(2)]
            })
            .collect())
    }

    /// Length-prefixed faces.
    pub fn faces(&mut self) -> R<Vec<[u32; 3]>> {
        let n = self.len(12)?;
        let raw = self.take(n * 12)?;
        Ok(raw
            .chunks_exact(12)
            .map(|c| {
                let f = |i: usize| {
                    let mut a = [0u8; 4];
                    a.copy_from_slice(&c[4 * i..4 * i + 4]);
                    u32::from_le_bytes(a)
                };
                [f(0), f(1), f(2)]
            })
            .collect())
    }

    /// A mesh, validated.
    pub fn mesh(&mut self) -> R<TriMesh> {
        let p = self.positions()?;
        let f = self.faces()?;
        TriMesh::new(p, f).map_err(|e| format!("invalid mesh: {e}"))
    }

    /// Length-prefixed JSON.
    pub fn json(&mut self) -> R<serde_json::Value> {
        let b = self.bytes()?;
        serde_json::from_slice(b).map_err(|e| format!("invalid report: {e}"))
    }

    /// Checks that nothing is left.
    pub fn finish(self) -> R<()> {
        if self.at == self.b.len() {
            Ok(())
        } else {
            Err(format!("{} bytes left over", self.b.len() - self.at))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mesh_round_trip_and_truncation() {
        let m = cubist_mesh::shapes::icosphere(1);
        let mut w = Writer::default();
        w.mesh(&m);
        w.json(&serde_json::json!({"a": 1}));
        let mut r = Reader::new(&w.buf);
        assert_eq!(r.mesh().unwrap(), m);
        assert_eq!(r.json().unwrap()["a"], 1);
        r.finish().unwrap();
        for n in [0, 7, 100, w.buf.len() - 1] {
            let mut r = Reader::new(&w.buf[..n]);
            assert!(r.mesh().and_then(|_| r.json()).is_err(), "{n}");
        }
    }
}
