//! Payload encoding of stage outputs: flat little-endian buffers with their lengths, and the
//! stage crate's report as JSON. Decoding checks every length, so a payload that passed the
//! checksum but comes from a mismatched build still cannot produce a wrong mesh silently.

use cubist_mesh::history::{Collapse, RemovedFace};
use cubist_mesh::{History, TriMesh};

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
    /// `n` numbers (the count is checked on reading).
    fn u32s(&mut self, n: usize, v: impl IntoIterator<Item = u32>) {
        self.u64(n as u64);
        self.buf.reserve(n * 4);
        for x in v {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }

    fn f64s(&mut self, n: usize, v: impl IntoIterator<Item = f64>) {
        self.u64(n as u64);
        self.buf.reserve(n * 8);
        for x in v {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }

    /// A collapse history over the full mesh `full`. Each record's `kept_before` and
    /// `removed_position` are where a forward replay from `full`'s positions puts those vertices,
    /// so they are left out (a third of the bytes) whenever that replay reproduces them bit for
    /// bit, and the coarse positions whenever they are `coarse`'s; otherwise the history's own
    /// format is stored whole.
    pub fn history(&mut self, h: &History, full: Option<&TriMesh>, coarse: &TriMesh) {
        if !full.is_some_and(|full| replays_from(h, full, coarse)) {
            self.u64(0);
            let start = self.buf.len();
            self.u64(0);
            // Writing into a Vec cannot fail.
            let _ = h.write_to(&mut self.buf);
            let n = (self.buf.len() - start - 8) as u64;
            self.buf[start..start + 8].copy_from_slice(&n.to_le_bytes());
            return;
        }
        self.u64(1);
        self.u64(h.n_full_vertices() as u64);
        self.u64(h.n_full_faces() as u64);
        let c = h.collapses();
        let n = c.len();
        self.u32s(n, c.iter().map(|c| c.kept));
        self.u32s(n, c.iter().map(|c| c.removed));
        self.f64s(3 * n, c.iter().flat_map(|c| c.kept_after));
        self.f64s(n, c.iter().map(|c| c.error));
        let removed = |i| h.removed_faces(i).iter();
        self.u32s(n, (0..n).map(|i| removed(i).len() as u32));
        let n_removed: usize = (0..n).map(|i| removed(i).len()).sum();
        self.u32s(
            4 * n_removed,
            (0..n).flat_map(|i| removed(i).flat_map(|r| [r.face, r.corners[0], r.corners[1], r.corners[2]])),
        );
        self.u32s(n, (0..n).map(|i| h.renamed_corners(i).len() as u32));
        let n_renamed: usize = (0..n).map(|i| h.renamed_corners(i).len()).sum();
        self.u32s(n_renamed, (0..n).flat_map(|i| h.renamed_corners(i).iter().copied()));
        self.u64(u64::from(h.coarse_positions().is_some()));
    }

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
    fn u32s(&mut self) -> R<Vec<u32>> {
        let n = self.len(4)?;
        let raw = self.take(n * 4)?;
        Ok(raw.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
    }

    fn f64s(&mut self) -> R<Vec<f64>> {
        let n = self.len(8)?;
        let raw = self.take(n * 8)?;
        Ok(raw
            .chunks_exact(8)
            .map(|c| {
                let mut a = [0u8; 8];
                a.copy_from_slice(c);
                f64::from_le_bytes(a)
            })
            .collect())
    }

    /// A history written by [`Writer::history`] against the same `full` and `coarse` meshes,
    /// validated as [`History::from_bytes`] validates a file.
    pub fn history(&mut self, full: &TriMesh, coarse: &TriMesh) -> R<History> {
        if self.u64()? == 0 {
            return History::from_bytes(self.bytes()?).map_err(|e| e.to_string());
        }
        let (nv, nf) = (self.u64()? as usize, self.u64()? as usize);
        if nv != full.n_vertices() || nf != full.n_faces() {
            return Err("the history belongs to another mesh".into());
        }
        let (kept, removed, after, error) = (self.u32s()?, self.u32s()?, self.f64s()?, self.f64s()?);
        let (removed_counts, removed_faces) = (self.u32s()?, self.u32s()?);
        let (renamed_counts, renamed) = (self.u32s()?, self.u32s()?);
        let has_coarse = self.u64()? == 1;
        let n = kept.len();
        let sum = |c: &[u32]| c.iter().map(|&k| k as usize).sum::<usize>();
        if removed.len() != n
            || after.len() != 3 * n
            || error.len() != n
            || removed_counts.len() != n
            || renamed_counts.len() != n
            || 4 * sum(&removed_counts) != removed_faces.len()
            || sum(&renamed_counts) != renamed.len()
        {
            return Err("history arrays of different lengths".into());
        }
        let mut h = History::new(nv, nf);
        h.reserve(n, removed_faces.len() / 4, renamed.len());
        let mut at = full.positions().to_vec();
        let (mut rf, mut rc) = (0, 0);
        let mut faces = Vec::new();
        for i in 0..n {
            let (k, r) = (kept[i] as usize, removed[i] as usize);
            if k >= nv || r >= nv {
                return Err(format!("collapse {i}: vertex out of range"));
            }
            let kept_after = [after[3 * i], after[3 * i + 1], after[3 * i + 2]];
            let c = Collapse {
                kept: kept[i],
                removed: removed[i],
                kept_before: at[k],
                removed_position: at[r],
                kept_after,
                error: error[i],
            };
            at[k] = kept_after;
            faces.clear();
            for q in removed_faces[rf..rf + 4 * removed_counts[i] as usize].chunks_exact(4) {
                faces.push(RemovedFace { face: q[0], corners: [q[1], q[2], q[3]] });
            }
            rf += 4 * removed_counts[i] as usize;
            let rn = renamed_counts[i] as usize;
            h.push(c, &faces, &renamed[rc..rc + rn]);
            rc += rn;
        }
        if has_coarse {
            h.set_coarse_positions(coarse.positions()).map_err(|e| e.to_string())?;
        }
        h.validate().map_err(|e| e.to_string())?;
        Ok(h)
    }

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

/// Whether a forward replay of `h` from `full`'s positions meets every record's
/// `kept_before` and `removed_position` bit for bit, and the history's coarse positions (if it
/// records them) are `coarse`'s.
fn replays_from(h: &History, full: &TriMesh, coarse: &TriMesh) -> bool {
    if h.n_full_vertices() != full.n_vertices() {
        return false;
    }
    let bits = |p: [f64; 3]| p.map(f64::to_bits);
    let mut at = full.positions().to_vec();
    for c in h.collapses() {
        let (k, r) = (c.kept as usize, c.removed as usize);
        if k >= at.len()
            || r >= at.len()
            || bits(at[k]) != bits(c.kept_before)
            || bits(at[r]) != bits(c.removed_position)
        {
            return false;
        }
        at[k] = c.kept_after;
    }
    h.coarse_positions().is_none_or(|p| {
        p.iter().zip(coarse.positions()).all(|(a, b)| bits(*a) == bits(*b)) && p.len() == coarse.n_vertices()
    })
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

    /// The compact form (rest positions replayed from the full mesh) and the whole form give
    /// back the same history, and the compact one is about two thirds of the whole one.
    #[test]
    fn history_round_trip_compact_and_whole() {
        let full = cubist_mesh::shapes::icosphere(3);
        let d = cubist_decimate::decimate(&full, &cubist_decimate::Params::to_faces(100), &mut |_, _| {})
            .unwrap();
        let (mut compact, mut whole) = (Writer::default(), Writer::default());
        compact.history(&d.history, Some(&full), &d.coarse);
        whole.history(&d.history, None, &d.coarse);
        assert!(compact.buf.len() * 10 < whole.buf.len() * 8, "{} vs {}", compact.buf.len(), whole.buf.len());
        for w in [&compact, &whole] {
            let mut r = Reader::new(&w.buf);
            assert_eq!(r.history(&full, &d.coarse).unwrap(), d.history);
            r.finish().unwrap();
            for n in [0, 9, w.buf.len() / 2, w.buf.len() - 1] {
                assert!(Reader::new(&w.buf[..n]).history(&full, &d.coarse).is_err(), "{n}");
            }
        }
        // Against another mesh the compact form is refused, not replayed into wrong positions.
        let other = cubist_mesh::shapes::icosphere(2);
        assert!(Reader::new(&compact.buf).history(&other, &d.coarse).is_err());
    }
}
