//! A counting global allocator for the tests that hold a hot path to zero
//! allocations, shared by the test binaries of robot-urdf, lpv-model,
//! blas-faer, the controller crates and the C ABI (each includes this file
//! with `#[path]`; it installs itself as the binary's global allocator).
//!
//! It counts the allocations and reallocations of the current thread, so
//! tests that run in parallel in one binary do not see each other's.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Forwards to the system allocator and counts, per thread.
pub struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // A thread-local already destroyed (thread exit) is not counted.
    ALLOCATIONS.try_with(|n| n.set(n.get() + 1)).unwrap_or(());
}

// SAFETY: forwards every call unchanged to the system allocator; the counter
// is a const-initialised thread-local `Cell` (touching it does not allocate).
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: the caller's contract, forwarded.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract, forwarded.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: the caller's contract, forwarded.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations (and reallocations) of the current thread so far.
pub fn allocations() -> usize {
    ALLOCATIONS.with(|n| n.get())
}

/// Allocations of the current thread while `f` runs.
#[allow(dead_code)]
pub fn allocations_during(f: impl FnOnce()) -> usize {
    let before = allocations();
    f();
    allocations() - before
}
