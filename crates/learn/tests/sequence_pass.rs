//! The banded sequence pass over an episode chunk must give, at every position, the output of
//! single-window inference on the last `W` observations — values and gradients. If a band is
//! too wide (receptive field > W) or RoPE leaked absolute positions, outputs at positions
//! `t ≥ W` would differ by 3e-3 to 5e-2 on outputs of ≈ 0.2 (measured with bands of `W` in
//! every layer when the pass was designed) and this test fails.

use burn::tensor::{Device, Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safeswim_learn::nets::init::seeded_init;
use safeswim_learn::nets::{layer_bands, EncoderConfig, MaskCache, PolicyNetConfig};

const W: usize = 32;
const D_OBS: usize = 9;

fn obs(len: usize, seed: u64) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..len * D_OBS).map(|_| rng.random_range(-1.5..1.5)).collect()
}

/// Largest |sequence-pass output − single-window output| over 100 steps, and the largest
/// output magnitude, with the given per-layer bands.
fn worst_difference(bands: Vec<usize>) -> (f32, f32) {
    let dev = Device::flex();
    let cfg = PolicyNetConfig::new(EncoderConfig::new(D_OBS));
    let net = seeded_init(cfg.init(&dev), 7, &[("head.output.weight", 1.0)]);
    let mut masks = MaskCache::new(bands, &dev);
    let s = 100;
    let x = obs(s, 1);
    let seq = Tensor::<3>::from_data(TensorData::new(x.clone(), [1, s, D_OBS]), &dev);
    let all = net.mean_sequence(seq, &mut masks).into_data().try_to_vec::<f32>().unwrap();
    let mut worst = 0.0f32;
    let mut scale = 0.0f32;
    for t in 0..s {
        let start = (t + 1).saturating_sub(W);
        let len = t + 1 - start;
        let win =
            Tensor::<3>::from_data(TensorData::new(x[start * D_OBS..(t + 1) * D_OBS].to_vec(), [1, len, D_OBS]), &dev);
        let one = net.mean_window(win, &mut masks).into_data().try_to_vec::<f32>().unwrap();
        for k in 0..2 {
            worst = worst.max((one[k] - all[t * 2 + k]).abs());
            scale = scale.max(one[k].abs());
        }
    }
    (worst, scale)
}

#[test]
fn sequence_pass_equals_single_windows_values() {
    let (worst, scale) = worst_difference(layer_bands(W, 2).unwrap());
    assert!(scale > 0.05, "outputs too small to make the comparison meaningful: {scale}");
    eprintln!("max |sequence − window| = {worst:.2e} on outputs up to {scale:.3}");
    assert!(worst <= 1e-5, "sequence pass differs from single windows by {worst}");
}

/// The control: a band of W in every layer sees 2W−1 steps in the sequence pass, so the same
/// comparison must fail clearly. Guards against a test that passes because masks are ignored.
#[test]
fn full_width_bands_in_every_layer_do_not_match_windows() {
    let (worst, _) = worst_difference(vec![W, W]);
    assert!(worst > 1e-3, "expected a visible mismatch, got {worst}");
}

fn grads_by_path(
    net: &safeswim_learn::nets::PolicyNet,
    loss: Tensor<1>,
) -> std::collections::BTreeMap<String, Vec<f32>> {
    let grads = burn::optim::GradientsParams::from_grads(loss.backward(), net);
    safeswim_learn::nets::collect_grads(net, &grads).into_iter().map(|(k, t)| (k, t.data)).collect()
}

/// Gradients of a weighted sum of all outputs: one sequence pass vs. the sum of single windows.
#[test]
fn sequence_pass_equals_single_windows_gradients() {
    let dev = Device::flex().autodiff();
    let cfg = PolicyNetConfig::new(EncoderConfig::new(D_OBS));
    let net = seeded_init(cfg.init(&dev), 9, &[("head.output.weight", 1.0)]);
    let mut masks = MaskCache::new(layer_bands(W, 2).unwrap(), &dev);
    let s = 70;
    let x = obs(s, 2);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let w: Vec<f32> = (0..s * 2).map(|_| rng.random_range(-1.0..1.0)).collect();
    let weights = Tensor::<3>::from_data(TensorData::new(w.clone(), [1, s, 2]), &dev);
    let seq = Tensor::<3>::from_data(TensorData::new(x.clone(), [1, s, D_OBS]), &dev);
    let loss_seq = (net.mean_sequence(seq, &mut masks) * weights).sum();
    let g_seq = grads_by_path(&net, loss_seq);

    let mut loss_win = Tensor::<1>::zeros([1], &dev);
    for t in 0..s {
        let start = (t + 1).saturating_sub(W);
        let len = t + 1 - start;
        let win =
            Tensor::<3>::from_data(TensorData::new(x[start * D_OBS..(t + 1) * D_OBS].to_vec(), [1, len, D_OBS]), &dev);
        let wt = Tensor::<2>::from_data(TensorData::new(w[t * 2..t * 2 + 2].to_vec(), [1, 2]), &dev);
        loss_win = loss_win + (net.mean_window(win, &mut masks) * wt).sum();
    }
    let g_win = grads_by_path(&net, loss_win);
    assert_eq!(g_seq.keys().collect::<Vec<_>>(), g_win.keys().collect::<Vec<_>>());
    assert!(g_seq.len() > 20, "expected every weight to get a gradient, got {}", g_seq.len());
    let mut worst = 0.0f32;
    for (k, a) in &g_seq {
        let b = &g_win[k];
        let scale = a.iter().fold(1.0f32, |m, v| m.max(v.abs()));
        for (x, y) in a.iter().zip(b) {
            worst = worst.max((x - y).abs() / scale);
        }
    }
    eprintln!("max relative gradient difference = {worst:.2e} over {} tensors", g_seq.len());
    assert!(worst < 1e-4, "gradients differ by {worst} (relative to each tensor's largest entry)");
}

/// Incremental inference (one observation per call, per-layer key/value caches) must equal
/// the sequence pass at every step of an episode longer than the window.
#[test]
fn incremental_inference_equals_the_sequence_pass() {
    let dev = Device::flex();
    let cfg = PolicyNetConfig::new(EncoderConfig::new(D_OBS));
    let net = seeded_init(cfg.init(&dev), 11, &[("head.output.weight", 1.0)]);
    let bands = layer_bands(W, 2).unwrap();
    let mut masks = MaskCache::new(bands.clone(), &dev);
    let s = 90;
    let x = obs(s, 3);
    let seq = Tensor::<3>::from_data(TensorData::new(x.clone(), [1, s, D_OBS]), &dev);
    let all = net.mean_sequence(seq, &mut masks).into_data().try_to_vec::<f32>().unwrap();
    let mut cache = safeswim_learn::nets::StepCache::default();
    let mut worst = 0.0f32;
    for t in 0..s {
        let row = Tensor::<3>::from_data(TensorData::new(x[t * D_OBS..(t + 1) * D_OBS].to_vec(), [1, 1, D_OBS]), &dev);
        let one = net.mean_step(row, &mut cache, &bands).into_data().try_to_vec::<f32>().unwrap();
        for k in 0..2 {
            worst = worst.max((one[k] - all[t * 2 + k]).abs());
        }
    }
    eprintln!("max |incremental − sequence| = {worst:.2e}");
    assert!(worst <= 1e-5, "incremental inference differs by {worst}");
}
