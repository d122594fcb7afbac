//! Insertion order: a biased randomised insertion order (BRIO, Amenta,
//! Choi & Rote 2003) whose rounds are each sorted along a Hilbert curve.
//!
//! Randomness between rounds keeps the expected cavity sizes of a random
//! insertion order; the Hilbert order inside a round makes consecutive
//! points close, so the walk that locates the next point is short and the
//! memory it touches is hot. The shuffle uses a fixed seed: the order, and
//! so the output on degenerate input, is a function of the input alone.

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;

/// Bits per axis of the Hilbert key (3 × 21 = 63 bits).
const BITS: u32 = 21;

/// Rounds shrink by this factor: round `r` is the last `7/8` of the points
/// not in rounds `< r`, as in CGAL's multiscale spatial sort.
const RATIO_DEN: usize = 8;

/// Below this many points a round is not split further.
const SMALLEST_ROUND: usize = 32;

/// The index along a 3D Hilbert curve of a point with integer coordinates
/// below `2^BITS` (Skilling 2004, "Programming the Hilbert curve").
fn hilbert_key(mut x: [u32; 3]) -> u64 {
    let m = 1u32 << (BITS - 1);
    // inverse undo
    let mut q = m;
    while q > 1 {
        let p = q - 1;
        for i in 0..3 {
            if x[i] & q != 0 {
                x[0] ^= p;
            } else {
                let t = (x[0] ^ x[i]) & p;
                x[0] ^= t;
                x[i] ^= t;
            }
        }
        q >>= 1;
    }
    // Gray encode
    x[1] ^= x[0];
    x[2] ^= x[1];
    let mut t = 0;
    q = m;
    while q > 1 {
        if x[2] & q != 0 {
            t ^= q - 1;
        }
        q >>= 1;
    }
    for xi in &mut x {
        *xi ^= t;
    }
    // interleave the transposed bits, most significant first
    let mut key = 0u64;
    for b in (0..BITS).rev() {
        for xi in &x {
            key = (key << 1) | u64::from((xi >> b) & 1);
        }
    }
    key
}

/// Hilbert keys of finite points, quantised on their bounding box (the
/// same scale on every axis, so the curve is not distorted).
fn hilbert_keys(points: &[[f64; 3]]) -> Vec<u64> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for i in 0..3 {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    }
    let extent = (0..3).map(|i| hi[i] - lo[i]).fold(0.0, f64::max);
    let top = f64::from((1u32 << BITS) - 1);
    let scale = if extent > 0.0 && extent.is_finite() {
        top / extent
    } else {
        0.0
    };
    points
        .iter()
        .map(|p| {
            let q = |i: usize| ((p[i] - lo[i]) * scale).clamp(0.0, top) as u32;
            hilbert_key([q(0), q(1), q(2)])
        })
        .collect()
}

/// The insertion order of `points` (finite): a permutation of
/// `0..points.len()`.
pub(super) fn brio(points: &[[f64; 3]]) -> Vec<u32> {
    let n = points.len();
    let keys = hilbert_keys(points);
    let mut order: Vec<u32> = (0..n as u32).collect();
    // StdRng's stream is reproducible for the rand version Cargo.lock pins
    // (rand documents it as not portable across versions): the order, and
    // so the tetrahedralisation of a cospherical lattice, is fixed by it.
    let mut rng = StdRng::seed_from_u64(0x5EED_DE1A_0A1E_3D00 ^ n as u64);
    order.shuffle(&mut rng);
    let mut end = n;
    while end > 0 {
        let start = if end <= SMALLEST_ROUND {
            0
        } else {
            end / RATIO_DEN
        };
        if let Some(round) = order.get_mut(start..end) {
            round.sort_unstable_by_key(|&i| keys.get(i as usize).copied().unwrap_or(0));
        }
        end = start;
    }
    order
}
