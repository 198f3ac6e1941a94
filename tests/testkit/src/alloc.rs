//! A counting global allocator, for the tests that prove a loop allocates nothing.
//!
//! Each test binary declares its own `#[global_allocator] static` of [`CountingAlloc`]
//! (a binary has one allocator, so two tests that count must be two binaries). It forwards
//! every call to the system allocator and counts allocations and reallocations two ways:
//!
//! - per thread, always: [`thread_allocations`] before and after a region run on this
//!   thread, so tests running in parallel on other threads do not disturb each other;
//! - globally, across threads, between [`CountingAlloc::start`] and [`CountingAlloc::stop`],
//!   for a region whose work spans threads (a loop and its writer thread); threads that are
//!   not part of the region opt out ([`leave_this_thread_out`], or by name at construction).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};

thread_local! {
    static THREAD_ALLOCS: Cell<u64> = const { Cell::new(0) };
    static LEFT_OUT: Cell<bool> = const { Cell::new(false) };
}

/// Forwards to the system allocator unchanged and counts allocations (see the module doc).
pub struct CountingAlloc {
    on: AtomicBool,
    count: AtomicU64,
    skip_thread: Option<&'static str>,
    turn: Mutex<()>,
}

impl CountingAlloc {
    /// An allocator whose global count, while on, takes every thread not left out.
    pub const fn new() -> Self {
        CountingAlloc {
            on: AtomicBool::new(false),
            count: AtomicU64::new(0),
            skip_thread: None,
            turn: Mutex::new(()),
        }
    }

    /// As [`Self::new`], and the global count also leaves out every thread named `name`.
    pub const fn skipping_thread(name: &'static str) -> Self {
        CountingAlloc {
            skip_thread: Some(name),
            ..Self::new()
        }
    }

    /// Holds the global count for the caller until the guard drops: tests that count
    /// globally take turns (a poisoned turn, left by a failed test, is taken over).
    pub fn take_turn(&self) -> MutexGuard<'_, ()> {
        self.turn.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Zeroes the global count and starts counting.
    pub fn start(&self) {
        self.count.store(0, Ordering::Relaxed);
        self.on.store(true, Ordering::Relaxed);
    }

    /// Stops counting and returns what was counted since [`Self::start`].
    pub fn stop(&self) -> u64 {
        self.on.store(false, Ordering::Relaxed);
        self.count.load(Ordering::Relaxed)
    }

    /// Panics unless an allocation on this thread is counted: the check that the threads
    /// left out never include the one the counted region runs on.
    pub fn check_sees_this_thread(&self) {
        self.start();
        let b = std::hint::black_box(Box::new(7u64));
        let n = self.stop();
        drop(b);
        assert_eq!(n, 1, "the counter misses the test's thread");
    }

    /// Whether an allocation now goes into the global count.
    fn counts(&self) -> bool {
        self.on.load(Ordering::Relaxed)
            && !LEFT_OUT.try_with(Cell::get).unwrap_or(true)
            && (self.skip_thread.is_none() || std::thread::current().name() != self.skip_thread)
    }

    fn note(&self) {
        let _ = THREAD_ALLOCS.try_with(|c| c.set(c.get() + 1));
        if self.counts() {
            self.count.fetch_add(1, Ordering::Relaxed);
        }
    }
}

impl Default for CountingAlloc {
    fn default() -> Self {
        Self::new()
    }
}

/// Allocations and reallocations made on this thread so far (counted always).
pub fn thread_allocations() -> u64 {
    THREAD_ALLOCS.try_with(Cell::get).unwrap_or(0)
}

/// Leaves this thread out of every global count from now on (a test's host side, say,
/// which is not part of what is measured).
pub fn leave_this_thread_out() {
    LEFT_OUT.with(|l| l.set(true));
}

// SAFETY: every call goes to the system allocator unchanged; counting touches only atomics
// and const-initialised thread-locals, which do not allocate.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        self.note();
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        self.note();
        System.realloc(ptr, layout, new_size)
    }
}
