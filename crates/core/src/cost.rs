//! The half-cycle lift cost `c_t = |Fz_t + Fz(t − P/2)|`.
//!
//! On the quadruped the two diagonal limb pairs run the same cycle half a cycle apart, so the
//! body feels `Fz(t) + Fz(t − T/2)`. A single limb's lift that cancels against itself half a
//! cycle later therefore produces no net heave on the robot; `c_t` measures what is left. Any
//! component antisymmetric over a half cycle (odd harmonics) cancels; a mean lift `L` and the
//! even harmonics add up (a constant costs `2|L|`).
//!
//! `P` is the gait's refined period in control steps ([`crate::cycle`]), the very period the
//! quadruped transfer offsets its pairs by. A stroke rarely lasts a whole number of steps, so
//! by default ([`HalfCycleLag::Interpolated`]) the lag is `P/2` itself and `Fz(t − P/2)` is
//! read between the two samples around it, linearly. The paper's integer reading, `⌊H/2⌋`
//! with `H = ⌊P⌋` ([`HalfCycleLag::Floor`]), stays selectable: it compares the lift up to one
//! step away from the pair's true offset, and its cost jumps whenever `⌊P⌋` crosses an integer
//! (docs/decisions.md, "The half-cycle lag is half the gait's own period").
//!
//! For the first `lag` steps there is no previous half cycle: the lift before the episode is
//! taken as zero (docs/decisions.md, "The CMDP"), so `c_t = |Fz_t|` for `t < ⌊lag⌋` (the step
//! that straddles the start reads a fraction of `Fz_0`): those steps are charged with the lift of
//! one limb alone, which needs no data from before the episode and keeps exactly one cost per
//! step (the rollout buffer's length).

use crate::env::JointEffort;
use serde::{Deserialize, Serialize};

/// What a constraint charges at each control step of the towing-tank limb.
///
/// | signal | per-step cost `c_t` | unit |
/// |---|---|---|
/// | `lift` | `\|Fz_t + Fz(t − P/2)\|` ([`half_cycle_costs`]; needs the episode's cycle `P`) | N |
/// | `torque_rms` | `max_j τ_rms,j / τ_stall,j` over the step, the more loaded joint | fraction of stall |
/// | `torque_peak` | `max_j max \|τ_j\| / τ_stall,j` over the step | fraction of stall |
/// | `power` | `P_hip + P_knee`, mean electrical power over the step (copper loss plus mechanical) | W |
///
/// The stall torque is the motor's at its supply voltage; ROBOTIS rates a Dynamixel's continuous
/// torque at one fifth of it, so `torque_rms ≤ 0.2` is the manufacturer's sustained-load rule
/// (the mean of per-step RMS values is at most the episode's RMS, by Jensen's inequality).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CostSignal {
    /// The half-cycle lift cost (N).
    Lift,
    /// RMS motor torque over the step over stall torque, the larger of hip and knee.
    TorqueRms,
    /// Peak motor torque over the step over stall torque, the larger of hip and knee.
    TorquePeak,
    /// Mean electrical power of both motors over the step (W).
    Power,
}

impl CostSignal {
    /// Every signal, in documentation order.
    pub const ALL: [CostSignal; 4] =
        [CostSignal::Lift, CostSignal::TorqueRms, CostSignal::TorquePeak, CostSignal::Power];

    /// The name used in configs and logs.
    pub fn name(self) -> &'static str {
        match self {
            CostSignal::Lift => "lift",
            CostSignal::TorqueRms => "torque_rms",
            CostSignal::TorquePeak => "torque_peak",
            CostSignal::Power => "power",
        }
    }

    /// The signal called `name`, if any.
    pub fn from_name(name: &str) -> Option<CostSignal> {
        CostSignal::ALL.into_iter().find(|s| s.name() == name)
    }

    /// The unit of its cost.
    pub fn unit(self) -> &'static str {
        match self {
            CostSignal::Lift => "N",
            CostSignal::TorqueRms | CostSignal::TorquePeak => "fraction of stall torque",
            CostSignal::Power => "W",
        }
    }

    /// Whether the cost comes from the motors' effort (otherwise from the lift).
    pub fn needs_effort(self) -> bool {
        self != CostSignal::Lift
    }

    /// One step's cost from what the motors did; `None` for [`CostSignal::Lift`], which needs
    /// the whole episode's cycle.
    pub fn of_effort(self, e: &JointEffort) -> Option<f64> {
        let fraction = |t: crate::JointPair| (t.hip / e.stall_torque.hip).max(t.knee / e.stall_torque.knee);
        match self {
            CostSignal::Lift => None,
            CostSignal::TorqueRms => Some(fraction(e.torque_rms)),
            CostSignal::TorquePeak => Some(fraction(e.torque_peak)),
            CostSignal::Power => Some(e.power.hip + e.power.knee),
        }
    }
}

/// How the half-cycle lag is read from the gait's period.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HalfCycleLag {
    /// Half the refined period `P/2`, at least one step, the lagged lift linearly interpolated
    /// between samples: the offset at which the quadruped's two pairs run.
    #[default]
    Interpolated,
    /// `⌊H/2⌋` whole steps with `H = ⌊P⌋` ([`crate::cycle::steps_of`]), at least one: the
    /// paper's `t − H/2` read in integers.
    Floor,
}

impl HalfCycleLag {
    /// The lag (steps, at least 1) for a cycle of `period` steps; a non-finite or smaller period
    /// gives 1, comparing neighbouring steps.
    pub fn of(self, period: f64) -> f64 {
        let p = if period.is_finite() { period.max(0.0) } else { 0.0 };
        match self {
            HalfCycleLag::Interpolated => (0.5 * p).max(1.0),
            HalfCycleLag::Floor => (crate::cycle::steps_of(p) / 2).max(1) as f64,
        }
    }
}

/// A lag split into whole steps and the weight of the next older step, read the same way by
/// the episode-level and the online cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lag {
    /// Whole steps back, `⌊lag⌋ ≥ 1`.
    pub whole: usize,
    /// Weight of the sample one step older than `whole`, in `[0, 1)`.
    pub fraction: f64,
}

impl Lag {
    /// `lag` (steps; below 1 or non-finite reads as 1) split.
    pub fn new(lag: f64) -> Lag {
        let lag = if lag.is_finite() { lag.max(1.0) } else { 1.0 };
        let whole = lag.floor();
        Lag { whole: whole as usize, fraction: lag - whole }
    }

    /// The lagged lift from the sample `whole` steps back (`newer`) and the one before it
    /// (`older`, unused when the fraction is 0); a sample from before the episode is 0.
    pub fn read(&self, newer: f64, older: f64) -> f64 {
        if self.fraction > 0.0 {
            newer + self.fraction * (older - newer)
        } else {
            newer
        }
    }

    /// The cost `|fz + Fz(t − lag)|` of a step whose lift is `fz`, with `back(k)` the lift `k`
    /// steps before it (0 before the episode): one reading for the episode-level and the online
    /// cost.
    pub fn cost(&self, fz: f64, back: impl Fn(usize) -> f64) -> f64 {
        (fz + self.read(back(self.whole), back(self.whole + 1))).abs()
    }
}

/// The cost of every step of `fz` (N) for a cycle of `period` steps read by `rule`; same length
/// as `fz`.
pub fn half_cycle_costs(fz: &[f64], period: f64, rule: HalfCycleLag) -> Vec<f64> {
    let mut out = Vec::with_capacity(fz.len());
    half_cycle_costs_into(fz, period, rule, &mut out);
    out
}

/// [`half_cycle_costs`] written into `out` (cleared first); allocates nothing when `out` already
/// has capacity for `fz.len()` values.
pub fn half_cycle_costs_into(fz: &[f64], period: f64, rule: HalfCycleLag, out: &mut Vec<f64>) {
    out.clear();
    out.extend(costs(fz, Lag::new(rule.of(period))));
}

/// The mean of [`half_cycle_costs`] over the episode (N per step); 0 for an empty signal.
/// Allocates nothing.
pub fn average_cost(fz: &[f64], period: f64, rule: HalfCycleLag) -> f64 {
    if fz.is_empty() {
        return 0.0;
    }
    costs(fz, Lag::new(rule.of(period))).sum::<f64>() / fz.len() as f64
}

fn costs(fz: &[f64], lag: Lag) -> impl Iterator<Item = f64> + '_ {
    // Before the episode the previous half cycle is zero.
    fz.iter().enumerate().map(move |(t, &f)| lag.cost(f, |k| if t >= k { fz[t - k] } else { 0.0 }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f64::consts::PI;

    const F: HalfCycleLag = HalfCycleLag::Floor;
    const I: HalfCycleLag = HalfCycleLag::Interpolated;

    #[test]
    fn lags_of_both_rules() {
        assert_eq!(F.of(44.0), 22.0);
        assert_eq!(F.of(45.9), 22.0);
        assert_eq!(F.of(3.0), 1.0);
        assert_eq!(F.of(1.0), 1.0);
        assert_eq!(F.of(0.0), 1.0);
        assert_eq!(I.of(37.6), 18.8);
        assert_eq!(I.of(44.0), 22.0);
        assert_eq!(I.of(1.5), 1.0);
        assert_eq!(I.of(f64::NAN), 1.0);
        assert_eq!(Lag::new(18.75), Lag { whole: 18, fraction: 0.75 });
        assert_eq!(Lag::new(0.2), Lag { whole: 1, fraction: 0.0 });
        assert_eq!(Lag::new(18.75).read(1.0, 3.0), 2.5);
    }

    #[test]
    fn hand_computed_short_signal() {
        let fz = [1.0, -2.0, 3.0, 0.5, -1.0];
        // Floor, H = 4 and H = 5 both give lag 2: |1|, |−2|, |3+1|, |0.5−2|, |−1+3|.
        let want = [1.0, 2.0, 4.0, 1.5, 2.0];
        assert_eq!(half_cycle_costs(&fz, 4.0, F), want);
        assert_eq!(half_cycle_costs(&fz, 5.0, F), want);
        assert_eq!(half_cycle_costs(&fz, 4.0, I), want); // P/2 = 2 whole steps
                                                         // H = 2: lag 1: |1|, |−2+1|, |3−2|, |0.5+3|, |−1+0.5|.
        assert_eq!(half_cycle_costs(&fz, 2.0, F), [1.0, 1.0, 1.0, 3.5, 0.5]);
        assert_eq!(average_cost(&fz, 4.0, F), 10.5 / 5.0);
        // Interpolated, P = 5: lag 2.5, so step t reads Fz halfway between t−2 and t−3, and a
        // sample from before the episode is 0: |1|, |−2|, |3 + (1+0)/2|, |0.5 + (−2+1)/2|,
        // |−1 + (3−2)/2|.
        assert_eq!(half_cycle_costs(&fz, 5.0, I), [1.0, 2.0, 3.5, 0.0, 0.5]);
        assert!(half_cycle_costs(&[], 4.0, I).is_empty());
        assert_eq!(average_cost(&[], 4.0, I), 0.0);
    }

    #[test]
    fn pure_sinusoid_of_period_h_costs_nothing_after_the_first_half_cycle() {
        for h in [4, 20, 44] {
            let fz: Vec<f64> = (0..360).map(|t| 0.8 * (2.0 * PI * t as f64 / h as f64 + 0.3).sin()).collect();
            for rule in [F, I] {
                let c = half_cycle_costs(&fz, h as f64, rule);
                let lag = h / 2;
                assert!(c[lag..].iter().all(|&x| x < 1e-12), "H = {h}");
                for t in 0..lag {
                    assert_eq!(c[t], fz[t].abs());
                }
            }
        }
    }

    /// A stroke of 37.6 steps: the pairs run 18.8 steps apart. Linear interpolation of a
    /// sinusoid of amplitude a and angular rate ω per step errs by at most aω²/8 (the
    /// interpolation remainder |f''|·h²/8 with h = 1); the floor's lag of 18 steps instead
    /// leaves |a(sin ωt − sin ω(t − 18 − P/2 + 18))| ≈ 2a·sin(0.4ω), an order of magnitude more.
    #[test]
    fn a_stroke_between_whole_steps_cancels_to_the_interpolation_error() {
        let (a, p) = (0.8, 37.6);
        let w = 2.0 * PI / p;
        let fz: Vec<f64> = (0..360).map(|t| a * (w * t as f64 + 0.3).sin()).collect();
        let bound = a * w * w / 8.0;
        let interpolated = half_cycle_costs(&fz, p, I);
        assert!(interpolated[19..].iter().all(|&x| x <= bound + 1e-12), "bound {bound}");
        let floor = half_cycle_costs(&fz, p, F);
        let worst = floor[18..].iter().cloned().fold(0.0, f64::max);
        assert_relative_eq!(worst, 2.0 * a * (0.5 * w * 0.8).sin(), max_relative = 1e-3);
        assert!(worst > 10.0 * bound);
    }

    /// The interpolated cost of a fixed signal moves continuously with the period, while the
    /// floor's steps where `⌊P⌋` crosses an even integer.
    #[test]
    fn the_interpolated_cost_is_continuous_in_the_period() {
        let w = 2.0 * PI / 37.9;
        // Odd harmonics only, so the half-cycle lag alone decides what is left.
        let fz: Vec<f64> = (0..360).map(|t| (w * t as f64).sin() + 0.3 * (3.0 * w * t as f64).cos()).collect();
        let (below, above) = (38.0 - 1e-6, 38.0 + 1e-6);
        let di = (average_cost(&fz, above, I) - average_cost(&fz, below, I)).abs();
        let df = (average_cost(&fz, above, F) - average_cost(&fz, below, F)).abs();
        assert!(di < 1e-5, "{di}");
        assert!(df > 0.05, "{df}");
    }

    #[test]
    fn constant_lift_costs_twice_its_size() {
        let (lift, n) = (-0.35, 100);
        for rule in [F, I] {
            let c = half_cycle_costs(&vec![lift; n], 10.0, rule);
            assert!(c[..5].iter().all(|&x| x == 0.35));
            assert!(c[5..].iter().all(|&x| x == 0.7));
            assert_relative_eq!(
                average_cost(&vec![lift; n], 10.0, rule),
                (5.0 * 0.35 + 95.0 * 0.7) / n as f64,
                max_relative = 1e-14
            );
        }
        // P = 9: lag 4.5; step 4 reads half of Fz_0 and half of the zero before the episode.
        let c = half_cycle_costs(&vec![lift; n], 9.0, I);
        assert!(c[..4].iter().all(|&x| x == 0.35));
        assert_relative_eq!(c[4], 0.35 * 1.5, max_relative = 1e-15);
        assert!(c[5..].iter().all(|&x| (x - 0.7).abs() < 1e-15));
    }

    #[test]
    fn sinusoid_plus_offset_costs_twice_the_offset() {
        let (lift, h) = (0.25, 36);
        let fz: Vec<f64> = (0..360).map(|t| lift + 1.5 * (2.0 * PI * t as f64 / h as f64).sin()).collect();
        let c = half_cycle_costs(&fz, h as f64, I);
        for &x in &c[h / 2..] {
            assert_relative_eq!(x, 2.0 * lift, epsilon = 1e-12);
        }
    }

    #[test]
    fn effort_signals_are_fractions_of_stall_and_summed_power() {
        use crate::JointPair;
        let e = JointEffort {
            torque: JointPair::new(0.1, -0.2),
            torque_peak: JointPair::new(2.0, 0.4),
            torque_rms: JointPair::new(0.82, 0.5),
            power: JointPair::new(1.5, -0.25),
            stall_torque: JointPair::new(4.1, 1.0),
        };
        // Hip 0.82/4.1 = 0.2 against knee 0.5/1 = 0.5: the knee is the more loaded joint.
        assert_eq!(CostSignal::TorqueRms.of_effort(&e), Some(0.5));
        // Peaks: hip 2/4.1 ≈ 0.488 against knee 0.4: the hip.
        assert_relative_eq!(CostSignal::TorquePeak.of_effort(&e).unwrap(), 2.0 / 4.1, max_relative = 1e-15);
        assert_eq!(CostSignal::Power.of_effort(&e), Some(1.25));
        assert_eq!(CostSignal::Lift.of_effort(&e), None);
        for s in CostSignal::ALL {
            assert_eq!(CostSignal::from_name(s.name()), Some(s));
        }
        assert_eq!(CostSignal::from_name("heave"), None);
    }

    #[test]
    fn into_reuses_the_buffer() {
        let fz: Vec<f64> = (0..50).map(|t| t as f64).collect();
        let mut out = Vec::with_capacity(64);
        out.push(99.0);
        let ptr = out.as_ptr();
        half_cycle_costs_into(&fz, 10.0, I, &mut out);
        assert_eq!(out.as_ptr(), ptr);
        assert_eq!(out, half_cycle_costs(&fz, 10.0, I));
        assert_eq!(out[3], 3.0); // before the lag of 5: |Fz_3|
        assert_eq!(out[7], (7 + 2) as f64); // |Fz_7 + Fz_2|
    }
}
