//! Vertex -> faces of the current level, updated in place by every split.
//!
//! Removal swaps with the last entry, so a list's order depends only on the inputs.
//!
//! # Layout
//! A vertex's length, capacity and first [`INLINE`] slots share one 64-byte block, so reading
//! or growing a list costs one cache miss rather than two (a head array and a slot array): a
//! split touches the lists of four vertices, and on a million-face replay these misses are
//! most of its time. The few vertices that come to hold more faces (coarse vertices of high
//! valence) move their list to an overflow pool, doubling its room each time, so the replay
//! allocates only a handful of times in all. (An exact dry run over the history could size
//! every list up front, but it costs a tenth of the whole replay on igea-loop-1m, on the
//! critical path.)

/// Slots held in a vertex's own block: 16 words less length and capacity. A vertex of a
/// decimated scan rarely has more faces than this at any level (on igea-loop-1m: 0.2 % of
/// the vertices ever do).
const INLINE: usize = 14;

/// Words in a vertex's block, `[len, pool capacity, slots...]` or `[len, pool capacity, pool
/// start, ..]` when the pool capacity is not 0 (0: the list is inline, with room for
/// [`INLINE`]). Blocks start on a cache line, so that a block is exactly one.
const BLOCK: usize = 16;

/// Per-vertex incident faces.
#[derive(Debug)]
pub(crate) struct FaceLists {
    /// The blocks, from `words[first..]`, where the buffer's first cache line starts.
    ///
    /// An empty list is all zeros, so the buffer (34 MB for igea-loop-1m's half a million
    /// vertices) comes zeroed from the allocator and the kernel provides each page when the
    /// replay first touches it, instead of the serial set-up writing every block (with a
    /// non-zero capacity, as before) ahead of the replay. (A `Vec` of an aligned block type
    /// would not come zeroed: the allocator's zeroing applies to arrays of integers, not to
    /// structs.)
    words: Vec<u32>,
    /// Where the first block starts in `words`, in words.
    first: usize,
    /// Slots of the vertices whose lists outgrew [`INLINE`] (regions they left are not reused).
    pool: Vec<u32>,
}

impl FaceLists {
    /// Empty lists for `n_vertices` vertices.
    pub(crate) fn new(n_vertices: usize) -> Self {
        // One block more than needed, so that the blocks fit after aligning their start.
        let words = vec![0u32; (n_vertices + 1) * BLOCK];
        let first = words.as_ptr().align_offset(64).min(BLOCK);
        Self { words, first, pool: Vec::new() }
    }

    /// `v`'s block.
    #[inline]
    fn block(&self, v: usize) -> &[u32; BLOCK] {
        &self.words[self.first..].as_chunks::<BLOCK>().0[v]
    }

    /// `v`'s block, mutably.
    #[inline]
    fn block_mut(&mut self, v: usize) -> &mut [u32; BLOCK] {
        &mut self.words[self.first..].as_chunks_mut::<BLOCK>().0[v]
    }

    /// The faces of `v` at the current level.
    #[inline]
    pub(crate) fn faces_of(&self, v: usize) -> &[u32] {
        let b = self.block(v);
        let len = b[0] as usize;
        if b[1] == 0 { &b[2..2 + len] } else { &self.pool[b[2] as usize..b[2] as usize + len] }
    }

    /// `v`'s slots in use, mutably.
    #[inline]
    fn slots_mut(&mut self, v: usize) -> &mut [u32] {
        // Not `block_mut`: the pool is borrowed beside the block.
        let b = &mut self.words[self.first..].as_chunks_mut::<BLOCK>().0[v];
        let len = b[0] as usize;
        if b[1] == 0 {
            &mut b[2..2 + len]
        } else {
            let start = b[2] as usize;
            &mut self.pool[start..start + len]
        }
    }

    /// Adds face `f` to `v`; `false` only if the pool would outgrow `u32` indices.
    #[inline]
    pub(crate) fn push(&mut self, v: usize, f: u32) -> bool {
        let b = self.block(v);
        let (len, pool_cap) = (b[0] as usize, b[1] as usize);
        if len == if pool_cap == 0 { INLINE } else { pool_cap } && !self.grow(v) {
            return false;
        }
        let b = self.block_mut(v);
        b[0] += 1;
        if b[1] == 0 {
            b[2 + len] = f;
        } else {
            let at = b[2] as usize + len;
            self.pool[at] = f;
        }
        true
    }

    /// Moves `v`'s full list to a new pool region of twice its capacity.
    #[cold]
    fn grow(&mut self, v: usize) -> bool {
        let b = *self.block(v);
        let (len, pool_cap) = (b[0] as usize, b[1] as usize);
        let start = self.pool.len();
        let new_cap = 2 * if pool_cap == 0 { INLINE } else { pool_cap };
        if start + new_cap > u32::MAX as usize {
            return false;
        }
        if pool_cap == 0 {
            self.pool.extend_from_slice(&b[2..2 + len]);
        } else {
            let old = b[2] as usize;
            self.pool.extend_from_within(old..old + len);
        }
        self.pool.resize(start + new_cap, 0);
        let b = self.block_mut(v);
        b[1] = new_cap as u32;
        b[2] = start as u32;
        true
    }

    /// Removes one occurrence of face `f` from `v`; `false` when it is not listed.
    #[inline]
    pub(crate) fn remove(&mut self, v: usize, f: u32) -> bool {
        let list = self.slots_mut(v);
        match list.iter().position(|&x| x == f) {
            Some(k) => {
                let last = list.len() - 1;
                list[k] = list[last];
                self.block_mut(v)[0] -= 1;
                true
            }
            None => false,
        }
    }

    /// Reads `v`'s block, which holds its length and first slots (for prefetching; the value
    /// means nothing).
    #[inline]
    pub(crate) fn touch(&self, v: usize) -> u32 {
        self.block(v)[0]
    }

    /// Bytes held.
    pub(crate) fn heap_bytes(&self) -> usize {
        (self.words.len() + self.pool.len()) * 4
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_keep_their_order_while_they_outgrow_the_block_and_the_pool() {
        let mut lists = FaceLists::new(3);
        // Vertex 0 grows inline -> pool (at 15) -> a larger pool region (at 29); vertex 2 stays
        // inline; vertex 1 grows in between, so the pool holds interleaved regions.
        for f in 0..40u32 {
            assert!(lists.push(0, f));
            if f % 3 == 0 {
                assert!(lists.push(1, 100 + f));
            }
            if f < 5 {
                assert!(lists.push(2, 200 + f));
            }
        }
        assert_eq!(lists.faces_of(0), (0..40).collect::<Vec<_>>());
        assert_eq!(lists.faces_of(1), (0..40).step_by(3).map(|f| 100 + f).collect::<Vec<_>>());
        assert_eq!(lists.faces_of(2), [200, 201, 202, 203, 204]);
        for v in [0, 2] {
            let first = lists.faces_of(v)[0];
            assert!(lists.remove(v, first));
            assert!(!lists.remove(v, first), "removed once");
            assert!(!lists.faces_of(v).contains(&first));
        }
        // Removal swaps the last entry into the hole.
        assert_eq!(lists.faces_of(0)[0], 39);
        assert_eq!(lists.faces_of(0).len(), 39);
        assert_eq!(lists.faces_of(2), [204, 201, 202, 203]);
    }
}
