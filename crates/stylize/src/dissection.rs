//! The ordering of the global step's matrix, and its split into two independent halves.
//!
//! The fill-reducing ordering is faer's approximate minimum degree (AMD), as before. Its
//! elimination tree says which columns of the Cholesky factor depend on which: a column only
//! touches the rows of its ancestors. So two disjoint sets of whole subtrees, `A` and `B`, never
//! touch each other's rows, and numbering them first (`[A | B | S]`, each in AMD's relative
//! order) is again a topological order of the same tree, which leaves the factor's fill exactly
//! as AMD's. The substitutions of `A` and `B` then run on two threads (see
//! [`crate::global_step`]); the rest `S` (the top of the tree, where the last separators of the
//! mesh are eliminated) runs alone.
//!
//! Choosing the halves: peel the tree from the root, moving a subtree's root to `S` while that
//! subtree holds more than half of what is left (the top of an AMD tree is a chain: the last
//! separators); then deal the remaining subtrees out to `A` and `B`, biggest first, each to the
//! smaller half. On bumpy.obj the halves have 10,887 and 8,612 columns and `S` 470.
//!
//! Tried and dropped: a plane-cut nested dissection made the factor 18% denser on bumpy.obj
//! and the solve slower overall. Balancing the halves by factor entries instead of columns
//! shortened the critical path `max(A, B) + S` by 10% on igea.ply and bumpy.obj, but the
//! global step did not get measurably faster, alternated (32.7 against 32.9 ms on igea),
//! since the two threads share one memory bandwidth, and counting the entries cost 9% more
//! precomputation.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::SymbolicSparseColMatRef;
use faer::sparse::linalg::amd;

/// Below this many unknowns the split is not worth a thread hand-off.
const MIN_SPLIT: usize = 2000;

/// The peeling stops once no subtree holds more than this share of what is left.
const BALANCED: f64 = 0.5;

/// An ordering of the unknowns as `[A | B | S]`.
#[derive(Debug, Clone)]
pub struct Dissection {
    /// `perm[k]` is the unknown at position `k`.
    pub perm: Vec<usize>,
    /// Size of the first half.
    pub n_a: usize,
    /// Size of the second half; the rest is `perm[n_a + n_b..]`.
    pub n_b: usize,
}

/// Orders the unknowns of the symmetric pattern `adj` (CSR, both triangles, without the
/// diagonal): AMD, then the halves (`n_a = n_b = 0` when the tree does not split usefully).
pub fn order(adj_ptr: &[usize], adj: &[usize]) -> Dissection {
    let n = adj_ptr.len() - 1;
    let amd = amd_order(adj_ptr, adj);
    if n < MIN_SPLIT {
        return Dissection { perm: amd, n_a: 0, n_b: 0 };
    }
    let mut pos = vec![0usize; n];
    for (k, &v) in amd.iter().enumerate() {
        pos[v] = k;
    }
    let parent = elimination_tree(adj_ptr, adj, &amd, &pos);
    // Subtree sizes and children, in positions (a parent comes after its children).
    let mut size = vec![1usize; n];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut roots = Vec::new();
    for k in 0..n {
        match parent[k] {
            Some(p) => {
                size[p] += size[k];
                children[p].push(k);
            }
            None => roots.push(k),
        }
    }
    // Peel the tree from the top: while one subtree holds more than half of what is left,
    // its root goes to S and its children become subtrees of their own. Then share the
    // subtrees between the halves, biggest first, each to the smaller half.
    let mut pool: BinaryHeap<(usize, Reverse<usize>)> =
        roots.iter().map(|&r| (size[r], Reverse(r))).collect();
    let mut total = n;
    let mut side = vec![2u8; n];
    while let Some(&(big, Reverse(k))) = pool.peek() {
        if total < MIN_SPLIT {
            return Dissection { perm: amd, n_a: 0, n_b: 0 };
        }
        if (big as f64) <= BALANCED * total as f64 {
            break;
        }
        pool.pop();
        total -= 1;
        pool.extend(children[k].iter().map(|&c| (size[c], Reverse(c))));
    }
    let mut filled = [0usize; 2];
    let mut stack = Vec::new();
    while let Some((sz, Reverse(k))) = pool.pop() {
        let half = usize::from(filled[1] < filled[0]);
        filled[half] += sz;
        stack.push(k);
        while let Some(t) = stack.pop() {
            side[t] = half as u8;
            stack.extend(&children[t]);
        }
    }
    let (side, amd) = (&side, &amd);
    let pick = |s: u8| (0..n).filter(move |&k| side[k] == s).map(move |k| amd[k]);
    let mut perm: Vec<usize> = pick(0).collect();
    let n_a = perm.len();
    perm.extend(pick(1));
    let n_b = perm.len() - n_a;
    perm.extend(pick(2));
    Dissection { perm, n_a, n_b }
}

/// The elimination tree of the matrix permuted by `order` (`pos` its inverse), as positions:
/// Liu's algorithm with path compression.
fn elimination_tree(adj_ptr: &[usize], adj: &[usize], order: &[usize], pos: &[usize]) -> Vec<Option<usize>> {
    let n = order.len();
    let mut parent = vec![None; n];
    let mut ancestor: Vec<Option<usize>> = vec![None; n];
    for (k, &v) in order.iter().enumerate() {
        for &w in &adj[adj_ptr[v]..adj_ptr[v + 1]] {
            let mut i = pos[w];
            if i >= k {
                continue;
            }
            // Climb from i to its current root, pointing the path at k.
            loop {
                match ancestor[i] {
                    Some(a) if a == k => break,
                    Some(a) => {
                        ancestor[i] = Some(k);
                        i = a;
                    }
                    None => {
                        ancestor[i] = Some(k);
                        parent[i] = Some(k);
                        break;
                    }
                }
            }
        }
    }
    parent
}

/// faer's AMD on the whole pattern; the identity if it reports an error (it only fails on
/// malformed input, which the caller never builds).
fn amd_order(adj_ptr: &[usize], adj: &[usize]) -> Vec<usize> {
    let n = adj_ptr.len() - 1;
    // Sorted, in range and duplicate-free (the stencil's rows are), which new_checked verifies.
    let pattern = SymbolicSparseColMatRef::new_checked(n, n, adj_ptr, None, adj);
    let mut fwd = vec![0usize; n];
    let mut inv = vec![0usize; n];
    let mut buf = MemBuffer::new(amd::order_scratch::<usize>(n, adj.len()));
    match amd::order(&mut fwd, &mut inv, pattern, amd::Control::default(), MemStack::new(&mut buf)) {
        Ok(_) => fwd,
        Err(_) => (0..n).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a grid the halves exist, are disjoint whole subtrees (no edge joins A and B), and
    /// together with S they are a permutation.
    #[test]
    fn halves_are_independent() {
        let (w, h) = (60, 50);
        let n = w * h;
        let mut adj_ptr = vec![0];
        let mut adj = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let mut nb = Vec::new();
                if y > 0 {
                    nb.push((y - 1) * w + x);
                }
                if x > 0 {
                    nb.push(y * w + x - 1);
                }
                if x + 1 < w {
                    nb.push(y * w + x + 1);
                }
                if y + 1 < h {
                    nb.push((y + 1) * w + x);
                }
                adj.extend(nb);
                adj_ptr.push(adj.len());
            }
        }
        let d = order(&adj_ptr, &adj);
        assert!(d.n_a > n / 5 && d.n_b > n / 5, "{} {}", d.n_a, d.n_b);
        let mut seen = vec![false; n];
        for &v in &d.perm {
            assert!(!seen[v]);
            seen[v] = true;
        }
        assert!(seen.iter().all(|&s| s));
        let mut side = vec![2; n];
        for &v in &d.perm[..d.n_a] {
            side[v] = 0;
        }
        for &v in &d.perm[d.n_a..d.n_a + d.n_b] {
            side[v] = 1;
        }
        for v in 0..n {
            for &u in &adj[adj_ptr[v]..adj_ptr[v + 1]] {
                assert!(side[v] + side[u] != 1, "edge {v}-{u} joins the halves");
            }
        }
    }
}
