//! The per-sample and per-episode signal processing must not allocate once warmed up: the
//! Kalman filter runs 6 × 1000 times per simulated second, decimation as often, and cycle
//! detection plus the cost run on every episode of training.
//!
//! A counting global allocator records allocations per thread (tests run in parallel threads);
//! each test warms the code up, then asserts that a second pass allocates nothing. A stray
//! `Vec` or `format!` on these paths makes the count non-zero and the test fail.

use safeswim_core::cost::{average_cost, half_cycle_costs_into, HalfCycleLag};
use safeswim_core::decimate::{DecimationMode, Decimator};
use safeswim_core::kalman::{KalmanConfig, ScalarKalman, WrenchKalman};
use safeswim_core::spectrum::{CycleDetectionConfig, CycleDetector};
use safeswim_core::Wrench;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `f` on this thread.
fn allocations(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    f();
    ALLOCATIONS.with(Cell::get) - before
}

fn lift(n: usize) -> Vec<f64> {
    (0..n).map(|t| 0.1 + (2.0 * std::f64::consts::PI * 0.45 * t as f64 / 20.0).sin()).collect()
}

#[test]
fn kalman_and_decimation_allocate_nothing() {
    let cfg = KalmanConfig::from_cutoff(5.0, 1000.0, 0.02);
    let mut scalar = ScalarKalman::new(cfg);
    let mut wrench = WrenchKalman::new(cfg, cfg);
    let mut dec = Decimator::new(50, DecimationMode::Mean);
    let mut outputs = 0;
    let n = allocations(|| {
        for k in 0..10_000 {
            let z = Wrench { fx: (k as f64 * 1e-3).sin(), fz: 0.3, ..Wrench::ZERO };
            scalar.update(z.fx);
            if dec.push(wrench.update(z)).is_some() {
                outputs += 1;
            }
        }
        wrench.reset(Wrench::ZERO);
    });
    assert_eq!(outputs, 200);
    assert_eq!(n, 0, "Kalman/decimation allocated {n} times");
}

#[test]
fn cycle_detection_allocates_only_on_the_first_call_for_a_length() {
    let fz = lift(360);
    let mut det = CycleDetector::new(CycleDetectionConfig::default());
    let first = allocations(|| {
        det.detect(&fz).unwrap();
    });
    assert!(first > 0, "the first call plans the FFT; the counter must see it");
    let mut h = 0;
    let again = allocations(|| {
        for _ in 0..5 {
            h = det.detect(&fz).unwrap().period_steps;
        }
    });
    assert_eq!(h, 44);
    assert_eq!(again, 0, "repeated detection allocated {again} times");
}

#[test]
fn episode_cost_allocates_nothing_with_a_reused_buffer() {
    let fz = lift(360);
    let mut costs = Vec::with_capacity(360);
    let mut mean = 0.0;
    let n = allocations(|| {
        half_cycle_costs_into(&fz, 44.4, HalfCycleLag::Interpolated, &mut costs);
        mean = average_cost(&fz, 44.4, HalfCycleLag::Interpolated);
    });
    assert_eq!(n, 0, "cost allocated {n} times");
    assert_eq!(costs.len(), 360);
    assert!((mean - costs.iter().sum::<f64>() / 360.0).abs() < 1e-15);
}
