//! A counting global allocator for hot-path tests. Each test binary installs it with
//! `#[global_allocator] static ALLOCATOR: Counting = Counting;` (a library cannot).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

/// Counts allocations made on the current thread while [`counted`] runs.
pub struct Counting;

fn note() {
    // `try_with`: the allocator may run while thread-locals are being torn down.
    let _ = COUNTING.try_with(|c| {
        if c.get() {
            let _ = COUNT.try_with(|n| n.set(n.get() + 1));
        }
    });
}

// SAFETY: every method forwards to the system allocator with the caller's arguments
// unchanged, so the GlobalAlloc contract is System's; the counting touches only
// const-initialised thread-locals, which never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: forwarded as received (see the impl).
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: forwarded as received.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: forwarded as received.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded as received.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Runs `f` with counting on.
pub fn counted<R>(f: impl FnOnce() -> R) -> R {
    COUNTING.with(|c| c.set(true));
    let r = f();
    COUNTING.with(|c| c.set(false));
    r
}

/// Runs `f` with counting off, restoring the previous setting: for the importer's side of a
/// counted call (the recording logger callback), whose allocations are not the FMU's.
pub fn uncounted<R>(f: impl FnOnce() -> R) -> R {
    let was = COUNTING.try_with(|c| c.replace(false)).unwrap_or(false);
    let r = f();
    let _ = COUNTING.try_with(|c| c.set(was));
    r
}

/// Allocations counted so far on this thread.
pub fn allocations() -> u64 {
    COUNT.with(Cell::get)
}

/// Panics unless this binary's global allocator is [`Counting`]: without it every count is 0,
/// and a test that asserts 0 allocations could not fail. Call it in each such test.
pub fn assert_counting_installed() {
    let before = allocations();
    let v = counted(|| std::hint::black_box(vec![1u8; 100]));
    assert_eq!(v.len(), 100);
    assert_eq!(
        allocations() - before,
        1,
        "install the counter: #[global_allocator] static ALLOCATOR: Counting = Counting;"
    );
}
