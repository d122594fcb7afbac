//! Helpers shared by the integration tests (each test binary includes this
//! module with `mod support;`).

/// `max_i |a_i − b_i|` over the common length of two vectors.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
