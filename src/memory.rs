//! How the process uses the allocator: one heap for every thread, freed memory kept for the next tensor while
//! requests run, and handed back to the system once the server is quiet.
//!
//! A vision pass on a 1080p screenshot allocates and frees tensors of 20–150 MB hundreds of times. glibc serves
//! every block above its mmap threshold (at most 32 MiB) with a fresh `mmap`, unmaps it on free, and trims the
//! top of its heap past 128 KiB free, so such tensors paid a page fault and a page clear per 4 KiB again and
//! again: 40–75 % of the window-attention, SiLU·up and rotary passes (AMD EPYC, 2 threads), 2 s of a 1080p call.
//! With mmap and trimming off, freed blocks stay in the heap and are reused; [`release_free_memory`] returns
//! them when the server is idle. It can only return what lies in the main heap (`malloc_trim` cannot shrink the
//! top of a thread arena's heap), hence one arena.

/// One allocator arena for every thread. Must run first in `main`, before other threads allocate (a thread keeps
/// the arena it first allocated from). Allocation is rare and large here, so the shared lock costs nothing
/// measurable. glibc only; a no-op elsewhere.
pub fn one_heap_for_all_threads() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator parameters; 1 is a valid arena count.
    unsafe {
        libc::mallopt(libc::M_ARENA_MAX, 1);
    }
}

/// Keeps freed memory for reuse: no `mmap` per large block, no automatic trim of the heap's top.
///
/// Called once the weights are loaded (`Grounder::load`): the loader's large temporary copies are better
/// unmapped as they are freed (kept, they raised the peak RSS of the 7B shapes by 1.7 GB). glibc only.
pub fn keep_freed_memory_for_reuse() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: as above; both values are valid for their parameters.
    unsafe {
        libc::mallopt(libc::M_MMAP_MAX, 0);
        libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX);
    }
}

/// Hands the allocator's free pages back to the system (after a burst the process returns to its idle size).
pub fn release_free_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only returns free pages; it is safe to call at any time from any thread.
    unsafe {
        libc::malloc_trim(0);
    }
}
