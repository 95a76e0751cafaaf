//! Cache prefetch hints: ask the core to start loading a cache line without waiting for it.
//!
//! A prefetch has no effect on what the program computes, only on when its data arrives, so
//! the decimator can name the data of the collapses it expects next while it still works on
//! the current one (see `State::prefetch_upcoming`). On x86 this is `prefetcht0` through
//! `safe_arch`, which exposes it as a safe function of a reference; elsewhere a no-op.

/// Starts loading the cache line holding `r` into every cache level.
#[inline(always)]
pub fn prefetch<T>(r: &T) {
    #[cfg(all(any(target_arch = "x86", target_arch = "x86_64"), target_feature = "sse"))]
    safe_arch::prefetch_t0(r);
    #[cfg(not(all(any(target_arch = "x86", target_arch = "x86_64"), target_feature = "sse")))]
    let _ = r;
}
