//! The set-up's parallel sweeps, run on the calling thread when rayon's pool has one thread.
//!
//! A pool of one thread is not the calling thread: handing it a sweep costs waking it, and
//! its core's caches do not hold what the calling thread just built (the faces, the face
//! lists, the vertex records), nor does the calling thread's hold what it returns. On
//! rocker-arm at 1 % with `RAYON_NUM_THREADS=1` (2026-12-17, evening): the first candidates
//! took 1.9 ms on the calling thread against 2.9 ms on the pool (timers, warm calls); the
//! whole call 0.96x / 0.94x the time (fastest / median of 20 calls, 6 rounds of A B B A
//! processes), and a process's second call, which `scripts/compare_decimation.py` times as
//! "warm", 19-20 ms against 23-26 ms (two runs of 7 rounds each).

use rayon::prelude::*;

/// `(0..n).map(|i| f(&mut scratch, i))` collected in order, with a scratch from `init` per
/// piece of work: on rayon's pool in pieces of at least `min_len` indices, or on the calling
/// thread when the pool has one thread. The result does not depend on which.
pub(crate) fn map_in_order<S, T: Send>(
    n: usize,
    min_len: usize,
    init: impl Fn() -> S + Sync + Send,
    f: impl Fn(&mut S, usize) -> T + Sync + Send,
) -> Vec<T> {
    if rayon::current_num_threads() == 1 {
        let mut scratch = init();
        (0..n).map(|i| f(&mut scratch, i)).collect()
    } else {
        (0..n).into_par_iter().with_min_len(min_len).map_init(init, f).collect()
    }
}
