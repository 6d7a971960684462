//! `JointFriction::torque_into`, the per-tick friction evaluation, allocates nothing: a counting
//! global allocator around 10,000 evaluations (with and without the Stribeck term) must see
//! zero allocations. Its own test binary, since the allocator is global.

// A counting allocator needs `unsafe impl GlobalAlloc`; this test binary is the only unsafe code.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use phri_core::JointFriction;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn torque_into_allocates_nothing() {
    let plain = JointFriction::try_new(3, &[0.5, 0.1, 0.05], &[0.5, 0.2, 0.1], &[0.02]).unwrap();
    let stribeck = plain
        .clone()
        .with_stribeck(&[0.6, 0.3, 0.1], &[0.05])
        .unwrap();
    let mut qd = [0.0; 3];
    let mut out = [0.0; 3];
    let mut sum = 0.0;
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for k in 0..10_000 {
        let v = (k as f64 * 1e-3).sin();
        qd = [v, -0.5 * v, 0.01 * v];
        plain.torque_into(&qd, &mut out);
        sum += out[0];
        stribeck.torque_into(&qd, &mut out);
        sum += out[1];
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(sum.is_finite() && qd[0].is_finite());
    assert_eq!(
        after - before,
        0,
        "torque_into allocated {} times",
        after - before
    );
}
