//! Cache hints for the search's scattered reads. A* over a graph of half a
//! million nodes is bound by memory, not arithmetic: each state it touches is
//! read from four arrays (its edges, its best cost, its component, its bound
//! record) that are cold in cache, and a search touches a few thousand. Asking
//! for all of one node's neighbours at once lets the misses overlap instead of
//! waiting on each other (`perf annotate` put 55 % of the search's own time on
//! three loads).

/// Asks the CPU to bring the cache line holding `*p` in (no effect on
/// architectures without the hint). Never faults, whatever `p` points at.
#[inline(always)]
pub(super) fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is a hint: it reads nothing into the program and
    // cannot fault, even on an address outside any allocation.
    #[allow(unused_unsafe)]
    unsafe {
        core::arch::x86_64::_mm_prefetch::<{ core::arch::x86_64::_MM_HINT_T0 }>(p.cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// [`prefetch`] of `slice[i]`, when it exists.
#[inline(always)]
pub(super) fn prefetch_at<T>(slice: &[T], i: usize) {
    if let Some(x) = slice.get(i) {
        prefetch(x as *const T);
    }
}
