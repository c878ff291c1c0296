//! The calling thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`, Linux): the
//! time the thread ran, not the time it waited on a shared machine. Used by
//! `thread_cpu_time.rs` (the criterion measurement) and by the benches that
//! time one solve themselves (each includes this file with `#[path]`).

/// CPU time of the calling thread so far, ns.
pub fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant
    // supported by Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}
