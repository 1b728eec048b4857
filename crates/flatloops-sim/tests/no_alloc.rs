//! The hot loop allocates nothing: a counting global allocator watches a
#![allow(unsafe_code)] // a counting allocator is the only way to observe allocations
//! controller evaluation plus an RK4 step, repeated, and a whole flight run
//! (whose sink does not allocate).

use flatloops_sim::bench::{paper_setup, PaperSetup};
use flatloops_sim::integrate::rk4_step;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only this test's thread is watched: the harness's own threads allocate.
    static WATCHED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if WATCHED.with(|w| w.get()) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn control_step_and_flight_allocate_nothing() {
    let PaperSetup {
        flight, mut x, sp, ..
    } = paper_setup();
    WATCHED.with(|w| w.set(true));
    let before = ALLOCS.load(Ordering::SeqCst);
    for _ in 0..1000 {
        let u = flight.controller.control(&x, &sp).unwrap().u;
        x = rk4_step(&mut |_, s| flight.plant.derivative(s, &u), 0.0, &x, 1e-3).unwrap();
    }
    let mut n = 0usize;
    flight.run(|_| n += 1).unwrap();
    let after = ALLOCS.load(Ordering::SeqCst);
    WATCHED.with(|w| w.set(false));
    assert!(n > 0);
    assert_eq!(after - before, 0, "allocations in the hot loop");
}
