//! Transparent huge pages for the arrays a search reads at random: the
//! graph's nodes, offsets and edges, the search index's records and
//! components, and each thread's best costs. A search touches a few thousand
//! nodes scattered over tens of megabytes, and with 4 KB pages nearly every
//! touch also misses the TLB (in a virtual machine a page walk is itself a
//! dozen memory reads). With 2 MB pages the same arrays take a few dozen
//! entries. Linux backs anonymous memory with huge pages where it is told to
//! (`madvise`, the default `enabled` setting); elsewhere this is a plain copy.

/// Huge pages: 2 MB on x86-64 and on arm64 with 4 KB base pages.
const HUGE: usize = 2 << 20;

/// Arrays smaller than this stay as they are: a huge page needs 2 MB aligned
/// within the allocation.
const WORTH_IT: usize = 4 * HUGE;

/// `v`, in memory advised to be backed by huge pages when it is large enough.
pub(super) fn copied<T: Clone>(v: Vec<T>) -> Vec<T> {
    if std::mem::size_of_val(v.as_slice()) < WORTH_IT {
        return v;
    }
    let mut out = Vec::with_capacity(v.len());
    advise(&out);
    out.extend_from_slice(&v);
    out
}

/// The `n` items of `items`, as [`copied`] places them; `None` if one is `None`.
pub(super) fn collected<T>(n: usize, items: impl Iterator<Item = Option<T>>) -> Option<Vec<T>> {
    let mut out = Vec::with_capacity(n);
    if n * std::mem::size_of::<T>() >= WORTH_IT {
        advise(&out);
    }
    for item in items {
        out.push(item?);
    }
    Some(out)
}

/// `n` copies of `x`, as [`copied`] places them.
pub(super) fn filled<T: Clone>(n: usize, x: T) -> Vec<T> {
    let mut out = Vec::with_capacity(n);
    if n * std::mem::size_of::<T>() >= WORTH_IT {
        advise(&out);
    }
    out.resize(n, x);
    out
}

/// Asks for huge pages over the whole 2 MB pages inside `v`'s capacity,
/// before anything is written there (pages touched first come as 4 KB ones).
fn advise<T>(v: &Vec<T>) {
    #[cfg(target_os = "linux")]
    {
        let start = v.as_ptr() as usize;
        let end = start + v.capacity() * std::mem::size_of::<T>();
        let (a, b) = (start.next_multiple_of(HUGE), end / HUGE * HUGE);
        if b > a {
            // SAFETY: the range lies inside `v`'s own allocation, and the
            // advice changes only how the kernel backs it, never its contents.
            // A refusal (a kernel without THP) leaves ordinary pages: the
            // result is ignored.
            unsafe {
                libc::madvise(a as *mut libc::c_void, b - a, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = v;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moved_arrays_keep_their_contents() {
        // Below and above the size that moves, and not a whole number of pages.
        for n in [1000, 3 * WORTH_IT / 8 + 12_345] {
            let v: Vec<u64> = (0..n as u64).map(|i| i.wrapping_mul(0x9e37_79b9_7f4a_7c15)).collect();
            assert_eq!(copied(v.clone()), v);
            let f = filled(n, (7u32, 1.5f64));
            assert_eq!(f.len(), n);
            assert!(f.iter().all(|&x| x == (7, 1.5)));
        }
    }
}
