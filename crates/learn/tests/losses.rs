//! The actor losses against hand-computed cases, a finite-difference check of the cycle loss's
//! autodiff gradient, and the paper's sign property of that gradient.

use burn::tensor::{Device, Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safeswim_learn::config::{CycleClip, StepClip};
use safeswim_learn::ppo::loss::{constant, cycle_surrogate, step_surrogate, upper_bounds};

fn t1(v: &[f64], dev: &Device) -> Tensor<1> {
    constant(v, dev)
}

fn scalar(t: Tensor<1>) -> f64 {
    t.into_scalar::<f32>() as f64
}

fn step_loss(ratios: &[f64], adv: &[f64], eps: f64, upper: &[f64]) -> f64 {
    let dev = Device::flex();
    let logp: Vec<f64> = ratios.iter().map(|r| r.ln()).collect();
    scalar(step_surrogate(t1(&logp, &dev), t1(&vec![0.0; ratios.len()], &dev), t1(adv, &dev), eps, t1(upper, &dev)))
}

#[test]
fn step_surrogate_with_equal_bounds_is_ppo_by_hand() {
    // ρ = 0.5, A = +1: min(0.5, clip→0.8) = 0.5      ρ = 0.9, A = −1: −0.9
    // ρ = 1.1, A = +1: 1.1                             ρ = 1.5, A = −1: min(−1.5, −1.2) = −1.5
    // ρ = 1.5, A = +1: min(1.5, 1.2) = 1.2             ρ = 0.5, A = −1: min(−0.5, −0.8) = −0.8
    let ratios = [0.5, 0.9, 1.1, 1.5, 1.5, 0.5];
    let adv = [1.0, -1.0, 1.0, -1.0, 1.0, -1.0];
    let want = -(0.5 - 0.9 + 1.1 - 1.5 + 1.2 - 0.8) / 6.0;
    // ε_hi = ε through the conditional rule gives PPO's symmetric bounds everywhere.
    let up = upper_bounds(StepClip::Conditional, 0.2, 0.2, 50, 10, &[1.0; 6], &[&[-1.0; 6]]);
    assert!(up.iter().all(|&u| (u - 1.2).abs() < 1e-15));
    assert!((step_loss(&ratios, &adv, 0.2, &up) - want).abs() < 1e-6);
}

#[test]
fn widened_upper_bound_lets_a_positive_advantage_ratio_grow_further() {
    // ρ = 1.25, A = +1: symmetric clips to 1.2; with 1 + ε_hi = 1.28 it is not clipped.
    assert!((step_loss(&[1.25], &[1.0], 0.2, &[1.2]) + 1.2).abs() < 1e-6);
    assert!((step_loss(&[1.25], &[1.0], 0.2, &[1.28]) + 1.25).abs() < 1e-6);
    assert!((step_loss(&[1.4], &[1.0], 0.2, &[1.28]) + 1.28).abs() < 1e-6);
    // With a negative advantage the upper bound never binds.
    assert!((step_loss(&[1.25], &[-1.0], 0.2, &[1.28]) - 1.25).abs() < 1e-6);
}

#[test]
fn asymmetric_bound_applies_exactly_under_its_condition() {
    let ar = [0.5, 0.5, -0.5, 0.0, 0.5, -0.5];
    let ac = [-0.1, 0.0, -0.1, -0.1, 0.2, 0.2];
    // Only A^r > 0 ∧ A^c ≤ 0: entries 0 and 1.
    let after = upper_bounds(StepClip::Conditional, 0.2, 0.28, 10, 10, &ar, &[&ac]);
    assert_eq!(after, vec![1.28, 1.28, 1.2, 1.2, 1.2, 1.2]);
    // Before ep_warm nothing widens.
    let before = upper_bounds(StepClip::Conditional, 0.2, 0.28, 9, 10, &ar, &[&ac]);
    assert_eq!(before, vec![1.2; 6]);
    assert_eq!(upper_bounds(StepClip::FixedHigh, 0.2, 0.28, 0, 10, &ar, &[&ac]), vec![1.28; 6]);
    assert_eq!(upper_bounds(StepClip::Symmetric, 0.2, 0.28, 99, 10, &ar, &[&ac]), vec![1.2; 6]);
}

#[test]
fn with_several_constraints_the_bound_widens_only_where_no_cost_advantage_is_positive() {
    let ar = [0.5, 0.5, 0.5, 0.5, -0.5];
    let lift = [-0.1, 0.1, -0.1, 0.0, -0.1];
    let load = [-0.2, -0.2, 0.3, 0.0, -0.2];
    // Entry 0: both ≤ 0; 1: the lift's is positive; 2: the load's; 3: both exactly 0; 4: A^r < 0.
    let up = upper_bounds(StepClip::Conditional, 0.2, 0.28, 10, 10, &ar, &[&lift, &load]);
    assert_eq!(up, vec![1.28, 1.2, 1.2, 1.28, 1.2]);
    // No active constraint at all: the rule is the reward's sign alone.
    let none: [&[f64]; 0] = [];
    assert_eq!(upper_bounds(StepClip::Conditional, 0.2, 0.28, 10, 10, &ar, &none), vec![1.28, 1.28, 1.28, 1.28, 1.2]);
}

fn cycle_loss_in(form: CycleClip, log_ratio: &[f64], adv: &[f64], h: usize, eps_p: f64) -> Option<f64> {
    let dev = Device::flex();
    cycle_surrogate(t1(log_ratio, &dev), t1(&vec![0.0; adv.len()], &dev), adv, h, eps_p, form).map(scalar)
}

fn cycle_loss(log_ratio: &[f64], adv: &[f64], h: usize, eps_p: f64) -> Option<f64> {
    cycle_loss_in(CycleClip::Literal, log_ratio, adv, h, eps_p)
}

#[test]
fn geometric_ratio_of_identical_ratios_is_that_ratio_clipped_in_the_log_domain() {
    let eps_p: f64 = 0.4;
    let h = 5;
    for (rho, a, want_rho) in [
        (1.2, 0.5, 1.2),             // |log ρ| < ε_p: unchanged
        (2.0, 0.5, eps_p.exp()),     // moved too far up with A > 0: capped at e^{ε_p}
        (0.5, 0.5, 0.5),             // down with A > 0: pessimistic, not clipped
        (0.5, -0.5, (-eps_p).exp()), // down with A < 0: floored at e^{−ε_p}
        (2.0, -0.5, 2.0),            // up with A < 0: not clipped
    ] {
        let lr = vec![f64::ln(rho); h];
        let got = cycle_loss(&lr, &vec![a; h], h, eps_p).unwrap();
        let want = -want_rho * a;
        assert!((got - want).abs() < 1e-5, "ρ = {rho}, A = {a}: {got} vs {want}");
    }
}

#[test]
fn cycle_loss_averages_whole_cycles_and_ignores_the_partial_tail() {
    // Two cycles of 2 steps and one leftover step; log ratios inside the clip.
    // Cycle 1: ρ̃ = exp(mean(0.1, 0.3)) = e^{0.2}, Ā = 1.5. Cycle 2: signs −, + on 0.1, −0.1:
    // s·min(s·ι, ε)= ι for |ι| < ε, so ρ̃ = exp(0) = 1, Ā = (−1 + 2)/2 = 0.5.
    let got = cycle_loss(&[0.1, 0.3, 0.1, -0.1, 5.0], &[1.0, 2.0, -1.0, 2.0, 100.0], 2, 0.4).unwrap();
    let want = -(0.2f64.exp() * 1.5 + 1.0 * 0.5) / 2.0;
    assert!((got - want).abs() < 1e-5, "{got} vs {want}");
    assert!(cycle_loss(&[0.0; 3], &[1.0; 3], 4, 0.4).is_none(), "no whole cycle");
}

fn cycle_loss_and_grad(x: &[f64], adv: &[f64], h: usize) -> (f64, Vec<f64>) {
    cycle_loss_and_grad_in(CycleClip::Literal, x, adv, h)
}

fn cycle_loss_and_grad_in(form: CycleClip, x: &[f64], adv: &[f64], h: usize) -> (f64, Vec<f64>) {
    let dev = Device::flex().autodiff();
    let xs: Vec<f32> = x.iter().map(|&v| v as f32).collect();
    let leaf = Tensor::<1>::from_data(TensorData::new(xs, [x.len()]), &dev).require_grad();
    let old = Tensor::<1>::zeros([x.len()], &dev);
    let loss = cycle_surrogate(leaf.clone(), old, adv, h, 0.4, form).unwrap();
    let value = loss.clone().into_scalar::<f32>() as f64;
    let grads = loss.backward();
    let g = leaf.grad(&grads).unwrap().into_data().convert::<f32>().try_to_vec::<f32>().unwrap();
    (value, g.into_iter().map(f64::from).collect())
}

#[test]
fn autodiff_gradient_of_the_cycle_loss_matches_finite_differences() {
    // Log-ratios chosen away from the clip kinks at ±0.4 (FD step 1e-2), including clipped
    // (ι > ε_p) and unclipped-below (ι < −ε_p) steps.
    let x = [0.05, -0.12, 0.6, 0.2, -0.7, 0.31, 0.02, -0.25, 0.15];
    let adv = [0.8, -0.3, 1.1, -0.6, 0.4, 0.9, -1.2, 0.2, 0.5];
    let (_, grad) = cycle_loss_and_grad(&x, &adv, 3);
    let h = 1e-2;
    for i in 0..x.len() {
        let mut up = x;
        let mut dn = x;
        up[i] += h;
        dn[i] -= h;
        let fd = (cycle_loss_and_grad(&up, &adv, 3).0 - cycle_loss_and_grad(&dn, &adv, 3).0) / (2.0 * h);
        assert!((fd - grad[i]).abs() < 2e-4 + 1e-3 * fd.abs(), "step {i}: autodiff {} vs FD {fd}", grad[i]);
    }
    // ι = sign(A)·x: step 2 has ι = 0.6 > ε_p (clipped, zero gradient); step 4 has
    // ι = −0.7 < −ε_p (kept: the clip is one-sided).
    assert_eq!(grad[2], 0.0);
    assert!(grad[4].abs() > 1e-3);
}

#[test]
fn descent_direction_of_the_cycle_loss_agrees_with_the_cycle_advantage() {
    // log π(a_t) = φ_t·θ for random features; at θ = θ_old all ratios are 1 (inside the clip).
    // −∇_θ L_cyc · Σ_t φ_t must equal ρ̃ Ā ‖Σ φ‖² / H: its sign is that of Ā.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (h, d) = (6, 5);
    let dev = Device::flex().autodiff();
    for case in 0..40 {
        let phi: Vec<f32> = (0..h * d).map(|_| rng.random_range(-1.0..1.0)).collect();
        let adv: Vec<f64> = (0..h).map(|_| rng.random_range(-1.0..1.0)).collect();
        let theta0: Vec<f32> = (0..d).map(|_| rng.random_range(-0.5..0.5)).collect();
        let features = Tensor::<2>::from_data(TensorData::new(phi.clone(), [h, d]), &dev);
        let theta = Tensor::<1>::from_data(TensorData::new(theta0.clone(), [d]), &dev).require_grad();
        let logp = features.clone().matmul(theta.clone().reshape([d, 1])).reshape([h]);
        let logp_old = features.matmul(Tensor::<1>::from_data(TensorData::new(theta0, [d]), &dev).reshape([d, 1]));
        let form = [CycleClip::TwoSided, CycleClip::CycleSign, CycleClip::Literal][case % 3];
        let loss = cycle_surrogate(logp, logp_old.reshape([h]).detach(), &adv, h, 0.4, form).unwrap();
        let grads = loss.backward();
        let g_theta = theta.grad(&grads).unwrap().into_data().convert::<f32>().try_to_vec::<f32>().unwrap();
        let g_sum: Vec<f64> = (0..d).map(|j| (0..h).map(|t| phi[t * d + j] as f64).sum()).collect();
        let proj: f64 = -g_theta.iter().zip(&g_sum).map(|(a, b)| *a as f64 * b).sum::<f64>();
        let mean_adv = adv.iter().sum::<f64>() / h as f64;
        let norm2: f64 = g_sum.iter().map(|v| v * v).sum();
        let want = mean_adv * norm2 / h as f64; // ρ̃ = 1 at θ_old
        assert!((proj - want).abs() < 1e-4 * (1.0 + want.abs()), "case {case}: {proj} vs {want}");
        if mean_adv.abs() > 1e-3 {
            assert_eq!(proj.signum(), mean_adv.signum(), "case {case}");
        }
    }
}

#[test]
fn every_forms_autodiff_gradient_matches_finite_differences_and_holds_the_right_steps() {
    // Three cycles of 3 steps, log-ratios away from the kinks at ±0.4. Cycle means of the
    // advantage: +0.533, +0.233, −0.167 (signs +, +, −).
    let x = [0.05, -0.12, 0.6, 0.2, -0.7, 0.31, 0.02, -0.25, 0.55];
    let adv = [0.8, -0.3, 1.1, -0.6, 0.4, 0.9, -1.2, 0.2, 0.5];
    // Which steps are held (zero gradient), by hand: two-sided where |x| > 0.4; cycle-sign where
    // S_p·x > 0.4 with S_p the cycle's sign; literal where sign(A_t)·x > 0.4.
    let held =
        [(CycleClip::TwoSided, vec![2, 4, 8]), (CycleClip::CycleSign, vec![2]), (CycleClip::Literal, vec![2, 8])];
    for (form, held) in held {
        let (_, grad) = cycle_loss_and_grad_in(form, &x, &adv, 3);
        let h = 1e-2;
        for i in 0..x.len() {
            let (mut up, mut dn) = (x, x);
            up[i] += h;
            dn[i] -= h;
            let fd = (cycle_loss_and_grad_in(form, &up, &adv, 3).0 - cycle_loss_and_grad_in(form, &dn, &adv, 3).0)
                / (2.0 * h);
            assert!(
                (fd - grad[i]).abs() < 2e-4 + 1e-3 * fd.abs(),
                "{form:?} step {i}: autodiff {} vs FD {fd}",
                grad[i]
            );
            assert_eq!(grad[i] == 0.0, held.contains(&i), "{form:?} step {i}: gradient {}", grad[i]);
        }
    }
}

#[test]
fn a_step_against_its_cycles_sign_is_released_by_the_sources_forms_only() {
    // One cycle of two steps, Ā_p = (1 − 0.5)/2 = 0.25 > 0. Step 1 has A < 0 but moved up by
    // 0.5 > ε_p. The literal form holds a step by its own sign: s = −1, s·x = −0.5 < ε_p, so
    // it keeps pulling step 1 up (kept −1·min(−0.5, 0.4) = 0.5). GMPO's cycle sign (S = +1,
    // 0.5 ≥ ε_p) and the two-sided clip (|0.5| > ε_p) both release it at 0.4.
    let (x, adv) = ([0.1, 0.5], [1.0, -0.5]);
    let loss = |form| cycle_loss_and_grad_in(form, &x, &adv, 2);
    let (lit, g_lit) = loss(CycleClip::Literal);
    assert!((lit + 0.25 * (0.3f64).exp()).abs() < 1e-6, "literal: ρ̃ = exp((0.1 + 0.5)/2): {lit}");
    assert!(g_lit[1] < 0.0, "literal keeps pushing step 1 up: {}", g_lit[1]);
    for form in [CycleClip::CycleSign, CycleClip::TwoSided] {
        let (l, g) = loss(form);
        assert!((l + 0.25 * (0.25f64).exp()).abs() < 1e-6, "{form:?}: ρ̃ = exp((0.1 + 0.4)/2): {l}");
        assert_eq!(g[1], 0.0, "{form:?} releases step 1");
        // Step 0 still pulls: −Ā ρ̃ / H.
        assert!((g[0] + 0.25 * (0.25f64).exp() / 2.0).abs() < 1e-6, "{form:?}: {}", g[0]);
    }
}
