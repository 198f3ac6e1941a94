//! `CountingAlloc` as a test binary's global allocator: the per-thread count, the global
//! region, and the threads it leaves out. One test, so that no other test's thread (nor the
//! harness reporting one) allocates inside the counted regions.

use trax_testkit::alloc::{leave_this_thread_out, thread_allocations};
use trax_testkit::CountingAlloc;

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc::skipping_thread("testkit-skipped");

/// What the global count takes of one allocation made on a thread spawned from `builder`.
fn counted_in(builder: std::thread::Builder, leave_out: bool) -> u64 {
    let h = builder.spawn(move || {
        if leave_out {
            leave_this_thread_out();
        }
        GLOBAL.start();
        drop(std::hint::black_box(vec![1u8; 64]));
        GLOBAL.stop()
    });
    h.expect("spawn").join().expect("join")
}

#[test]
fn counts_per_thread_and_in_the_region_but_not_the_threads_left_out() {
    let _turn = GLOBAL.take_turn();
    GLOBAL.check_sees_this_thread();
    let before = thread_allocations();
    let v = std::hint::black_box(vec![1u8; 64]);
    let v = std::hint::black_box(v.repeat(2));
    assert_eq!(thread_allocations() - before, 2);
    drop(v);
    GLOBAL.start();
    let v = std::hint::black_box(vec![1u8; 64]);
    assert_eq!(GLOBAL.stop(), 1);
    drop(v);
    let named = std::thread::Builder::new().name("testkit-skipped".into());
    assert_eq!(counted_in(named, false), 0, "a skipped name was counted");
    let plain = std::thread::Builder::new();
    assert_eq!(counted_in(plain, true), 0, "a thread left out was counted");
    let plain = std::thread::Builder::new();
    assert_eq!(
        counted_in(plain, false),
        1,
        "another thread was not counted"
    );
}
