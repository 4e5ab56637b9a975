//! Comparing gradients of the native engine with burn's: norms and relative differences.

use safeswim_learn::nets::NamedTensor;

/// The Euclidean norm, summed in `f64`.
pub fn norm(v: &[f32]) -> f64 {
    v.iter().map(|&x| f64::from(x) * f64::from(x)).sum::<f64>().sqrt()
}

/// `‖a − b‖ / ‖b‖` of one tensor.
pub fn rel_diff(a: &NamedTensor, b: &NamedTensor) -> f64 {
    assert_eq!(a.shape, b.shape);
    let d: Vec<f32> = a.data.iter().zip(&b.data).map(|(x, y)| x - y).collect();
    norm(&d) / norm(&b.data).max(1e-30)
}
