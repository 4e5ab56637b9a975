//! The cycle on the simulator's own records: for the highest-thrust gaits of an LHS search
//! (what the brute-force search ranks and the demonstrations come from) the cycle the search's
//! metrics use must be the gait's period `f_s / f_gait`, the truth the gait itself states. Many
//! of these gaits put most of their lift at the stroke's second harmonic, which is why the
//! lift-only rules are counted too: the paper's largest-peak rule halves their cycle, and the
//! test says how often.

use safeswim_core::gait::GaitSpace;
use safeswim_core::spectrum::{CycleDetectionConfig, CycleDetector, CycleMethod};
use safeswim_sim::{evaluate_gait, run_gait, TowingTankParams};

/// Gaits sampled; the top 50 by thrust are checked, as the search's `top = 50`.
const SAMPLES: usize = 600;
const TOP: usize = 50;
const SECONDS: f64 = 20.0;

#[test]
fn the_top_thrust_gaits_have_their_own_period_as_cycle() {
    let params = TowingTankParams::default();
    let rate = params.timing.control_rate_hz as f64;
    let steps = (SECONDS * rate) as usize;
    let gaits = GaitSpace::paper().sample_lhs(SAMPLES, 0);

    // Two workers, the CI machine's cores; each gait's env seed is its index, as in the search.
    let mut thrust: Vec<(f64, usize)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..2)
            .map(|w| {
                let (params, gaits) = (&params, &gaits);
                s.spawn(move || {
                    (w..gaits.len())
                        .step_by(2)
                        .map(|i| (evaluate_gait(params, &gaits[i], steps, i as u64).unwrap().mean_thrust, i))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    thrust.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));

    let detect = |method, fz: &[f64]| {
        let cfg = CycleDetectionConfig { method, sample_rate_hz: rate, ..Default::default() };
        CycleDetector::new(cfg).detect(fz).map(|e| e.period_steps).unwrap_or(0)
    };
    let (mut gait_ok, mut fundamental_ok, mut dominant_ok) = (0, 0, 0);
    let mut misses = Vec::new();
    for &(_, i) in &thrust[..TOP] {
        let gait = &gaits[i];
        let rec = run_gait(&params, gait, steps, i as u64).unwrap();
        let fz: Vec<f64> = rec.filtered.iter().map(|w| w.fz).collect();
        let truth = rate / gait.freq_hz;
        // The metrics the search writes use the default rule: the gait's cycle of the commands.
        let h = rec.metrics(rate, gait.freq_hz).period_steps;
        if (h as f64 - truth).abs() <= 1.0 {
            gait_ok += 1;
        } else {
            misses.push((i, gait.freq_hz, truth, h));
        }
        if (detect(CycleMethod::Fundamental, &fz) as f64 - truth).abs() <= 1.0 {
            fundamental_ok += 1;
        }
        if (detect(CycleMethod::Dominant, &fz) as f64 - truth).abs() <= 1.0 {
            dominant_ok += 1;
        }
    }
    println!(
        "gait's cycle: {gait_ok}/{TOP} within one step; lift-only fundamental: {fundamental_ok}/{TOP}; \
         dominant (the paper's rule): {dominant_ok}/{TOP}"
    );
    assert_eq!(gait_ok, TOP, "misses {misses:?}");
    assert!(fundamental_ok * 100 >= 90 * TOP, "the lift-only rule fell to {fundamental_ok}/{TOP}");
}
