//! Vertex -> faces lists that grow and shrink as edges collapse, without being rebuilt.
//!
//! All lists live in one pool of face indices; each vertex owns a slot `(start, len, cap)`.
//! A collapse of `removed` into `kept` writes the union of the two lists (less the faces the
//! collapse deletes) into `kept`'s slot when it fits, else into fresh space at the pool's end;
//! the old space is abandoned. Each collapse appends at most the size of the two fans, so the
//! pool grows by a bounded factor over a whole decimation (about 2x on a scan) and never moves
//! an entry twice per collapse.
//!
//! Each slot also holds its vertex's version stamp (see [`Adjacency::version`]).

use crate::branch_free::Compact;

/// The slot of one vertex in the pool, and the vertex's version stamp.
#[derive(Debug, Clone, Copy, Default)]
struct Slot {
    start: u32,
    len: u32,
    cap: u32,
    /// Bumped whenever the vertex changes; see [`Adjacency::version`].
    version: u32,
}

/// Growable vertex -> face lists in one flat pool.
#[derive(Debug, Clone)]
pub struct Adjacency {
    slots: Vec<Slot>,
    pool: Vec<u32>,
    /// The low byte of each vertex's version stamp, see [`Adjacency::version_low`].
    low: Vec<u8>,
    /// Scratch of [`Adjacency::merge`].
    scratch: Vec<u32>,
}

impl Adjacency {
    /// The lists of `faces` over `n_vertices` vertices, skipping the faces `skip` names; each
    /// list in increasing face order.
    pub fn new(n_vertices: usize, faces: &[[u32; 3]], skip: impl Fn(usize) -> bool) -> Self {
        let mut slots = vec![Slot::default(); n_vertices];
        for (fi, f) in faces.iter().enumerate() {
            if !skip(fi) {
                for &v in f {
                    slots[v as usize].cap += 1;
                }
            }
        }
        let mut start = 0u32;
        for s in &mut slots {
            s.start = start;
            start += s.cap;
        }
        // Merged lists that outgrow their slot move to the end: reserve for the pool's usual
        // doubling over a decimation so it is not regrown and copied along the way.
        let mut pool = Vec::with_capacity(2 * start as usize);
        pool.resize(start as usize, 0u32);
        for (fi, f) in faces.iter().enumerate() {
            if !skip(fi) {
                for &v in f {
                    let s = &mut slots[v as usize];
                    pool[(s.start + s.len) as usize] = fi as u32;
                    s.len += 1;
                }
            }
        }
        Self { low: vec![0; slots.len()], slots, pool, scratch: Vec::new() }
    }

    /// The faces around `vi`.
    #[inline]
    pub fn faces_of(&self, vi: usize) -> &[u32] {
        let s = self.slots[vi];
        &self.pool[s.start as usize..(s.start + s.len) as usize]
    }

    /// `vi`'s version stamp: the number of collapses that changed it. It is kept here, next
    /// to the list's slot, because the queue's staleness test reads the stamps of every
    /// candidate before it is popped: that read then also brings the slot in, and the first
    /// of the dependent loads a collapse starts with (slot, list, faces, their corners) is
    /// already in cache. On igea-loop-1m the touch of a collapse's surroundings went from
    /// 0.66 to 0.55 s and the pops, whose staleness tests now read a 16-byte record instead of
    /// a 4-byte stamp, from 0.21 to 0.26 s: a small net gain.
    #[inline]
    pub fn version(&self, vi: usize) -> u32 {
        self.slots[vi].version
    }

    /// The low byte of `vi`'s version stamp, from an array of one byte per vertex (half a
    /// megabyte on igea-loop-1m, where the slots take 8.6 MB): a filter for the queue's
    /// staleness test that mostly hits in cache. Equal low bytes do not prove a stamp
    /// unchanged (256 changes wrap it), different ones prove it changed; see
    /// [`crate::queue::Queue::pop`].
    #[inline]
    pub fn version_low(&self, vi: usize) -> u8 {
        self.low[vi]
    }

    /// Marks `vi` as changed.
    #[inline]
    pub fn bump_version(&mut self, vi: usize) {
        self.slots[vi].version = self.slots[vi].version.wrapping_add(1);
        self.low[vi] = self.slots[vi].version as u8;
    }

    /// Starts loading `vi`'s slot (and with it its version stamp) into the cache.
    #[inline]
    pub fn prefetch_slot(&self, vi: usize) {
        crate::latency::prefetch(&self.slots[vi]);
    }

    /// Starts loading the first 16 entries of `vi`'s face list into the cache (reads its
    /// slot): 64 bytes, at most two cache lines.
    #[inline]
    pub fn prefetch_faces(&self, vi: usize) {
        let list = self.faces_of(vi);
        if let Some(last) = list.len().checked_sub(1) {
            crate::latency::prefetch(&list[0]);
            crate::latency::prefetch(&list[last.min(15)]);
        }
    }

    /// Number of faces around `vi`.
    #[inline]
    pub fn degree(&self, vi: usize) -> usize {
        self.slots[vi].len as usize
    }

    /// Removes face `fi` from `vi`'s list, keeping the order of the rest.
    ///
    /// The search goes over the whole list (a fan has a handful of faces) and the shift is a
    /// plain loop: a search that stops at the face and a call to `memmove` both branch on
    /// where in the list the face is, which the predictor cannot know.
    pub fn remove(&mut self, vi: usize, fi: u32) {
        let s = self.slots[vi];
        let list = &mut self.pool[s.start as usize..(s.start + s.len) as usize];
        let mut at = list.len();
        for (i, &f) in list.iter().enumerate().rev() {
            at = if f == fi { i } else { at };
        }
        if at < list.len() {
            for i in at + 1..list.len() {
                list[i - 1] = list[i];
            }
            self.slots[vi].len -= 1;
        }
    }

    /// Gives `kept` the faces of both lists except `gone` (`kept`'s first, then `removed`'s)
    /// and empties `removed`'s list. Every face of `gone` must be in both lists (the faces on
    /// the collapsed edge are), so the merged length is known without a counting pass.
    pub fn merge(&mut self, kept: usize, removed: usize, gone: &[u32]) {
        let (sk, sr) = (self.slots[kept], self.slots[removed]);
        let (k0, k1) = (sk.start as usize, (sk.start + sk.len) as usize);
        let (r0, r1) = (sr.start as usize, (sr.start + sr.len) as usize);
        let total = (sk.len + sr.len) as usize - 2 * gone.len();
        let (w0, cap) = if total <= sk.cap as usize {
            // In place: the writes trail the reads through `kept`'s list, then fill its spare
            // room; `removed`'s list lies in its own slot.
            (k0, sk.cap as usize)
        } else {
            let start = self.pool.len();
            // Room for the fan to grow by a few faces before it has to move again.
            let cap = total + 4;
            self.pool.resize(start + cap, u32::MAX);
            (start, cap)
        };
        // A collapse deletes one or two faces: two comparisons instead of a search.
        let (g0, g1) = match *gone {
            [g] => (g, g),
            [g, h] => (g, h),
            _ => (u32::MAX, u32::MAX),
        };
        let stays = |f: u32| (f != g0) & (f != g1) & (gone.len() <= 2 || !gone.contains(&f));
        // Through the scratch list, with no branch on where in the fans the deleted faces
        // are (compacted in the pool itself, the last write could land past the slot).
        // Two loops rather than one over a chained range, whose every step tests which half
        // it is in.
        let mut kept_faces = Compact::new(&mut self.scratch, (sk.len + sr.len) as usize);
        for range in [k0..k1, r0..r1] {
            for i in range {
                let f = self.pool[i];
                kept_faces.push(f, stays(f));
            }
        }
        let w = kept_faces.len();
        debug_assert_eq!(w, total, "every face of `gone` is in both lists");
        for (to, &f) in self.pool[w0..w0 + total].iter_mut().zip(&self.scratch) {
            *to = f;
        }
        self.slots[kept] = Slot { start: w0 as u32, len: total as u32, cap: cap as u32, ..sk };
        self.slots[removed].len = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merge_and_remove_keep_lists_exact() {
        let faces = [[0, 1, 2], [0, 2, 3], [1, 4, 2], [2, 4, 5]];
        let mut adj = Adjacency::new(6, &faces, |_| false);
        assert_eq!(adj.faces_of(2), &[0, 1, 2, 3]);
        adj.remove(2, 1);
        assert_eq!(adj.faces_of(2), &[0, 2, 3]);
        // Collapse 4 into 1, deleting face 2.
        adj.merge(1, 4, &[2]);
        assert_eq!(adj.faces_of(1), &[0, 3]);
        assert_eq!(adj.degree(4), 0);
        adj.merge(0, 1, &[0]);
        assert_eq!(adj.faces_of(0), &[1, 3]);
    }

    #[test]
    fn low_bytes_follow_the_version_stamps() {
        let mut adj = Adjacency::new(2, &[[0, 1, 1]], |_| false);
        for _ in 0..300 {
            adj.bump_version(1);
        }
        assert_eq!((adj.version(1), adj.version_low(1)), (300, 44));
        assert_eq!((adj.version(0), adj.version_low(0)), (0, 0));
    }
}
