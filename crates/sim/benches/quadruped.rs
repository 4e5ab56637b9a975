//! Throughput of the quadruped simulator.
//!
//! `quadruped/trial_6s`: one free-swimming trial, 120 control steps of 50 ms (1200 physics
//! sub-steps of four limbs and the rigid body), driven by a thrust-making sinusoid on both
//! diagonal pairs half a cycle apart; the reset is outside the timing.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use safeswim_core::gait::SinusoidalGait;
use safeswim_core::JointPair;
use safeswim_sim::{Quadruped, QuadrupedParams, TowingTankParams};
use std::hint::black_box;

fn trial(c: &mut Criterion) {
    let limb = TowingTankParams::default();
    let g = SinusoidalGait::strong_thrust();
    let half = 0.5 / g.freq_hz;
    let setpoints: Vec<[JointPair; 4]> = (0..=120)
        .map(|k| {
            let t = k as f64 / 20.0;
            let (a, b) = (limb.limits.clamp(g.angles(t)), limb.limits.clamp(g.angles(t + half)));
            [a, b, b, a]
        })
        .collect();
    let mut group = c.benchmark_group("quadruped");
    group.throughput(Throughput::Elements(120));
    group.bench_function("trial_6s", |b| {
        b.iter_batched_ref(
            || {
                let mut q = Quadruped::new(&limb, QuadrupedParams::default()).unwrap();
                q.reset(0, setpoints[0]).unwrap();
                q
            },
            |q| {
                for s in &setpoints[1..] {
                    black_box(q.step(*s).unwrap());
                }
            },
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, trial);
criterion_main!(benches);
