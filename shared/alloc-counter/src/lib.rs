//! A counting global allocator, so that tests can prove that a per-frame code
//! path allocates nothing after start-up.
//!
//! Counts are kept per thread, so tests running in parallel threads of one
//! test binary do not see each other's allocations.
//!
//! ```
//! use alloc_counter::{allocations_during, CountingAllocator};
//!
//! #[global_allocator]
//! static ALLOCATOR: CountingAllocator = CountingAllocator;
//!
//! let mut buffer = Vec::with_capacity(16);
//! let counted = allocations_during(|| buffer.extend_from_slice(&[1u8, 2, 3]));
//! assert_eq!(counted, 0);
//! let counted = allocations_during(|| drop(vec![0u8; 64]));
//! assert_eq!(counted, 1);
//! ```

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    static ALLOCATIONS_ON_THIS_THREAD: Cell<u64> = const { Cell::new(0) };
}

/// A global allocator that forwards to the system allocator and counts, per
/// thread, every allocation and reallocation (frees are not counted).
pub struct CountingAllocator;

// SAFETY: every call is forwarded unchanged to `System`, which upholds the
// `GlobalAlloc` contract; the counter is a const-initialised thread-local
// `Cell`, which needs no allocation to access.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        // SAFETY: the caller upholds `GlobalAlloc::alloc`'s contract.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count_one();
        // SAFETY: the caller upholds `GlobalAlloc::alloc_zeroed`'s contract.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller upholds `GlobalAlloc::dealloc`'s contract.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        // SAFETY: the caller upholds `GlobalAlloc::realloc`'s contract.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

fn count_one() {
    // `try_with` fails only while the thread is being torn down; such
    // allocations belong to no measured region.
    let _ = ALLOCATIONS_ON_THIS_THREAD.try_with(|count| count.set(count.get() + 1));
}

/// Allocations made so far by the calling thread (meaningful only when
/// [`CountingAllocator`] is the global allocator).
pub fn allocations_on_this_thread() -> u64 {
    ALLOCATIONS_ON_THIS_THREAD.with(Cell::get)
}

/// Runs `f` and returns how many allocations the calling thread made during it.
pub fn allocations_during(f: impl FnOnce()) -> u64 {
    let before = allocations_on_this_thread();
    f();
    allocations_on_this_thread() - before
}
