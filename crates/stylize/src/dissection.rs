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
//! Choosing the halves, by work (a column's entries in the factor, which both substitutions
//! stream; counted from the elimination tree before the factorization): peel the tree from the
//! root, moving a subtree's root to `S` while that subtree holds more than half of what is left
//! (the top of an AMD tree is a chain: the last separators); deal the remaining subtrees out to
//! `A` and `B`, biggest first, each to the half with less work; then keep peeling the biggest
//! subtree (up to [`EXTRA_PEELS`] more columns) and keep whichever state has the least parallel
//! cost `max(A, B) + S`. The first deal alone leaves a few large subtrees unevenly split: on
//! igea.ply it gave the halves 2.56M and 4.06M entries and `S` 0.59M (a critical path of
//! 4.65M); the balanced split is 3.11M, 3.02M and 1.07M (4.18M). On bumpy.obj: 260k, 420k and
//! 133k before, 332k, 312k and 169k after. (A plane-cut nested dissection was tried first: it
//! made the factor 18% denser on bumpy.obj and the solve slower overall.)

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::SymbolicSparseColMatRef;
use faer::sparse::linalg::amd;

/// Below this many unknowns the split is not worth a thread hand-off.
const MIN_SPLIT: usize = 2000;

/// The peeling stops once no subtree holds more than this share of what is left.
const BALANCED: f64 = 0.5;

/// How many more subtrees the balancing may peel (each moves one column to `S`). The top of a
/// big subtree is again a chain of separator columns, hundreds long on igea.ply, before it
/// branches into subtrees that balance.
const EXTRA_PEELS: usize = 4096;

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
    // Work per column: its entries in the factor (what both substitutions stream), summed
    // over subtrees (a parent comes after its children).
    let mut work = column_counts(adj_ptr, adj, &amd, &pos, &parent);
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut roots = Vec::new();
    for k in 0..n {
        match parent[k] {
            Some(p) => {
                work[p] += work[k];
                children[p].push(k);
            }
            None => roots.push(k),
        }
    }
    let total_work: usize = roots.iter().map(|&r| work[r]).sum();
    let column_work = |k: usize| work[k] - children[k].iter().map(|&c| work[c]).sum::<usize>();
    // Peel the tree from the top: while one subtree holds more than half of what is left,
    // its root goes to S and its children become subtrees of their own.
    let mut pool: BinaryHeap<(usize, Reverse<usize>)> =
        roots.iter().map(|&r| (work[r], Reverse(r))).collect();
    let mut left = total_work;
    let mut peeled = 0usize;
    let mut s_work = 0usize;
    while let Some(&(big, Reverse(k))) = pool.peek() {
        if n - peeled < MIN_SPLIT {
            return Dissection { perm: amd, n_a: 0, n_b: 0 };
        }
        if (big as f64) <= BALANCED * left as f64 {
            break;
        }
        pool.pop();
        peeled += 1;
        left -= column_work(k);
        s_work += column_work(k);
        pool.extend(children[k].iter().map(|&c| (work[c], Reverse(c))));
    }
    // Then keep peeling the biggest subtree while that lowers the parallel cost
    // `max(A, B) + S` of the greedy deal below (a few large subtrees deal out unevenly: on
    // bumpy.obj the first deal gave the halves 260k and 420k of the factor's entries).
    let mut best = (deal(&pool).0 + s_work, pool.clone());
    for _ in 0..EXTRA_PEELS {
        let Some((_, Reverse(k))) = pool.pop() else { break };
        s_work += column_work(k);
        pool.extend(children[k].iter().map(|&c| (work[c], Reverse(c))));
        let cost = deal(&pool).0 + s_work;
        if cost < best.0 {
            best = (cost, pool.clone());
        }
    }
    let (_, halves) = deal(&best.1);
    let mut side = vec![2u8; n];
    let mut stack = Vec::new();
    for (k, half) in halves {
        stack.push(k);
        while let Some(t) = stack.pop() {
            side[t] = half;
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

/// The subtrees of `pool` dealt to the halves, biggest first, each to the half with less work:
/// the larger half's work and each subtree root's half.
fn deal(pool: &BinaryHeap<(usize, Reverse<usize>)>) -> (usize, Vec<(usize, u8)>) {
    let mut filled = [0usize; 2];
    let mut out = Vec::with_capacity(pool.len());
    for &(w, Reverse(k)) in pool.clone().into_sorted_vec().iter().rev() {
        let half = usize::from(filled[1] < filled[0]);
        filled[half] += w;
        out.push((k, half as u8));
    }
    (filled[0].max(filled[1]), out)
}

/// The number of entries of each column of the Cholesky factor (the diagonal included) of
/// the matrix permuted by `order`, in positions: row `k` of the factor has an entry in every
/// column on the tree paths from its pattern's columns up to `k` (the row subtree).
fn column_counts(
    adj_ptr: &[usize],
    adj: &[usize],
    order: &[usize],
    pos: &[usize],
    parent: &[Option<usize>],
) -> Vec<usize> {
    let n = order.len();
    let mut count = vec![1usize; n];
    let mut mark = vec![usize::MAX; n];
    for (k, &v) in order.iter().enumerate() {
        mark[k] = k;
        for &w in &adj[adj_ptr[v]..adj_ptr[v + 1]] {
            let mut i = pos[w];
            while i < k && mark[i] != k {
                mark[i] = k;
                count[i] += 1;
                match parent[i] {
                    Some(p) => i = p,
                    None => break,
                }
            }
        }
    }
    count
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
        // The halves carry about the same share of the factor's entries (the work of the
        // substitutions), and S (sequential) much less than either.
        let mut pos = vec![0usize; n];
        for (k, &v) in d.perm.iter().enumerate() {
            pos[v] = k;
        }
        let parent = elimination_tree(&adj_ptr, &adj, &d.perm, &pos);
        let counts = column_counts(&adj_ptr, &adj, &d.perm, &pos, &parent);
        let s0 = d.n_a + d.n_b;
        let (wa, wb, ws) = (
            counts[..d.n_a].iter().sum::<usize>() as f64,
            counts[d.n_a..s0].iter().sum::<usize>() as f64,
            counts[s0..].iter().sum::<usize>() as f64,
        );
        assert!((wa - wb).abs() <= 0.1 * (wa + wb), "halves' work {wa} and {wb}");
        assert!(ws < 0.5 * wa.min(wb), "S's work {ws} against {wa}, {wb}");
    }

    /// The column counts agree with the factor's pattern computed by brute force (symbolic
    /// elimination with sets) on a small grid.
    #[test]
    fn column_counts_match_a_symbolic_elimination() {
        let (w, h) = (7, 6);
        let n = w * h;
        let mut nbrs: Vec<std::collections::BTreeSet<usize>> = vec![Default::default(); n];
        for y in 0..h {
            for x in 0..w {
                let v = y * w + x;
                if x + 1 < w {
                    nbrs[v].insert(v + 1);
                    nbrs[v + 1].insert(v);
                }
                if y + 1 < h {
                    nbrs[v].insert(v + w);
                    nbrs[v + w].insert(v);
                }
            }
        }
        let mut adj_ptr = vec![0];
        let mut adj = Vec::new();
        for s in &nbrs {
            adj.extend(s.iter().copied());
            adj_ptr.push(adj.len());
        }
        let order = amd_order(&adj_ptr, &adj);
        let mut pos = vec![0usize; n];
        for (k, &v) in order.iter().enumerate() {
            pos[v] = k;
        }
        let parent = elimination_tree(&adj_ptr, &adj, &order, &pos);
        let counts = column_counts(&adj_ptr, &adj, &order, &pos, &parent);
        // Eliminate in order: column k's rows are its later neighbours, which become a clique.
        let mut g: Vec<std::collections::BTreeSet<usize>> = vec![Default::default(); n];
        for v in 0..n {
            for &u in &nbrs[v] {
                g[pos[v]].insert(pos[u]);
            }
        }
        for k in 0..n {
            let later: Vec<usize> = g[k].iter().copied().filter(|&j| j > k).collect();
            assert_eq!(counts[k], later.len() + 1, "column {k}");
            for &a in &later {
                for &b in &later {
                    if a != b {
                        g[a].insert(b);
                    }
                }
            }
        }
    }
}
