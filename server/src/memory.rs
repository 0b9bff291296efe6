//! Giving freed heap memory back to the system.
//!
//! glibc's allocator keeps memory a program frees for its next allocations, in one arena per
//! thread that allocated (up to eight per core), so a server whose one-off work (the tables of
//! a run's results, a burst of audits on the blocking threads) freed megabytes still holds them
//! resident. Worse, it raises the size above which an allocation gets pages of its own each time
//! such a block is freed, so after a burst of large buffers every one lands in an arena and
//! stays there: a 36-campaign run served on with 20 MiB of anonymous memory resident where 3.5
//! MB were in use (`malloc_stats` under gdb, its report then written in-process).
//! [`keep_large_allocations_mapped`] fixes that size at glibc's default 128 KiB (the same run
//! then holds 8 MiB, at the same speed), and [`give_back_freed`] asks for every free page back;
//! `pushoff-server` does the first as it starts and the second after a run's results and once a
//! minute while it runs (the report itself is written by a child process, see
//! `run::ReportIn`). Elsewhere both do nothing.

/// Gives every allocation of 128 KiB or more pages of its own, returned to the system when it
/// is freed (glibc `mallopt(M_MMAP_THRESHOLD, 128 KiB)`, which also stops the threshold from
/// rising); a no-op on other platforms.
pub fn keep_large_allocations_mapped() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    #[allow(unsafe_code)]
    // SAFETY: `mallopt` takes two integers and only sets the allocator's own parameters, under
    // its lock.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 128 * 1024);
    }
}

/// Returns the allocator's free pages to the system (glibc `malloc_trim(0)`); a no-op on other
/// platforms.
pub fn give_back_freed() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    #[allow(unsafe_code)]
    // SAFETY: `malloc_trim` takes no pointer of ours and only walks the allocator's own free
    // lists, under the allocator's locks; it is safe to call from any thread at any time.
    unsafe {
        libc::malloc_trim(0);
    }
}
