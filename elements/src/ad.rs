//! Automatic differentiation — the only module that names num-dual.
//!
//! Two ways to differentiate are offered, both allocation-free:
//!
//! * [`full_hessian`]: forward AD of a whole local energy with one hyper-dual
//!   evaluation per DOF pair (`n(n+1)/2` of them). Works for any element, any
//!   size up to [`MAX_DOFS`]; the cost grows like `n²` evaluations, so it is
//!   the reference, not the fast path.
//! * [`scalar_derivatives`] + [`compose_in_place`]: the chain rule through a scalar
//!   piece. Most energies are `W = ψ(s(u))` with `s` a geometric measure (a
//!   length, an area) whose derivatives are exact and cheap, and `ψ` the
//!   constitutive part (a bar law, a penalty). Differentiating only `ψ` — one
//!   variable, a second-order dual number — costs a few nanoseconds, and
//!   `g = ψ' ∇s`, `H = ψ'' ∇s ∇sᵀ + ψ' ∇²s` gives the rest.

use num_dual::{Dual2_64, Dual64, DualNum, HyperDual64};

/// The largest number of local DOFs an element may have (a cell area over a
/// ring of 12 neighbours with every ring vertex relaxed has 2·13 + 2·12 = 50).
/// Local evaluations use stack buffers of this size: no heap allocation.
pub const MAX_DOFS: usize = 64;

/// A scalar an energy can be evaluated with: `f64` or any num-dual number
/// over `f64`. Write energies as `fn energy<S: Scalar>(&self, u: &[S]) -> S`.
/// Every such scalar is a nalgebra `RealField`, so energies may use
/// nalgebra's fixed-size vectors and matrices (`SVector<S, 3>`, `norm()`,
/// `cross()`, …).
pub trait Scalar: DualNum<Primitive = f64> + nalgebra::RealField + Copy + Send + Sync {}
impl<T: DualNum<Primitive = f64> + nalgebra::RealField + Copy + Send + Sync> Scalar for T {}

/// Energy, gradient and Hessian at `u` of the local energy `energy` (an
/// element's [`crate::Element::energy`]) by forward AD: one hyper-dual
/// evaluation per pair `(i, j ≥ i)`. (A second-order
/// dual vector, num-dual's `hessian`, carries the whole `n × n` Hessian
/// through every operation and measured slower here even for `n = 2`.)
/// Writes `g`
/// (length `n`) and `h` (row-major `n × n`, both triangles). Panics only if
/// `u.len() > MAX_DOFS`, a programming error of the element.
pub fn full_hessian<F>(energy: F, u: &[f64], g: &mut [f64], h: &mut [f64]) -> f64
where
    F: Fn(&[HyperDual64]) -> HyperDual64,
{
    // Size the stack buffer to the element: initialising MAX_DOFS hyper-duals
    // (2 KiB) would cost more than a small element's whole evaluation.
    match u.len() {
        0..=4 => full_hessian_sized::<4, _>(energy, u, g, h),
        5..=8 => full_hessian_sized::<8, _>(energy, u, g, h),
        9..=16 => full_hessian_sized::<16, _>(energy, u, g, h),
        17..=32 => full_hessian_sized::<32, _>(energy, u, g, h),
        _ => full_hessian_sized::<MAX_DOFS, _>(energy, u, g, h),
    }
}

fn full_hessian_sized<const N: usize, F>(f: F, u: &[f64], g: &mut [f64], h: &mut [f64]) -> f64
where
    F: Fn(&[HyperDual64]) -> HyperDual64,
{
    let n = u.len();
    assert!(
        n <= N,
        "element has {n} local DOFs, more than MAX_DOFS = {MAX_DOFS}"
    );
    let mut x = [HyperDual64::from_re(0.0); N];
    for (xi, &ui) in x.iter_mut().zip(u) {
        *xi = HyperDual64::from_re(ui);
    }
    if n == 0 {
        return f(&x[..0]).re;
    }
    let mut w = 0.0;
    for i in 0..n {
        x[i].eps1 = 1.0;
        for j in i..n {
            x[j].eps2 = 1.0;
            let r = f(&x[..n]);
            x[j].eps2 = 0.0;
            if i == j {
                g[i] = r.eps1;
                w = r.re;
            }
            h[i * n + j] = r.eps1eps2;
            h[j * n + i] = r.eps1eps2;
        }
        x[i].eps1 = 0.0;
    }
    w
}

/// Value, first and second derivative of a scalar function of one variable
/// by a second-order dual number.
#[inline]
pub fn scalar_derivatives<F>(f: F, s: f64) -> (f64, f64, f64)
where
    F: Fn(Dual2_64) -> Dual2_64,
{
    let r = f(Dual2_64::from_re(s).derivative());
    (r.re, r.v1, r.v2)
}

/// The chain rule for `W = ψ(s(u))`, in place: on entry `g` holds the
/// piece's gradient `∇s` (length `n`) and `h` its Hessian `∇²s` (row-major
/// `n × n`); on exit `g = ψ' ∇s` and `h = ψ'' ∇s ∇sᵀ + ψ' ∇²s`. Working in
/// the caller's buffers keeps the evaluation free of any scratch memory.
#[inline]
pub fn compose_in_place(dpsi: f64, d2psi: f64, g: &mut [f64], h: &mut [f64]) {
    let n = g.len();
    for i in 0..n {
        let a = d2psi * g[i];
        let row = &mut h[i * n..(i + 1) * n];
        for (hij, &gj) in row.iter_mut().zip(g.iter()) {
            *hij = a * gj + dpsi * *hij;
        }
    }
    g.iter_mut().for_each(|gi| *gi *= dpsi);
}

/// The most history values an element may carry for sensitivities
/// ([`crate::Element::history_len`]).
pub const MAX_HISTORY: usize = 8;

/// The mixed derivatives `∂²W/∂u_i∂ε` (into `g_dot`, length `n`) and
/// `∂W/∂ε` (returned) of an energy `energy(u, ε)` whose second argument is
/// the dual unit of a parameter (and history) direction ([`crate::Seed`]):
/// one hyper-dual evaluation per DOF, `eps1` on `u_i`, `eps2` the direction.
/// Panics only if `u.len() > MAX_DOFS`, a programming error of the element.
pub fn seeded_residual<F, E>(energy: F, u: &[f64], g_dot: &mut [f64]) -> Result<f64, E>
where
    F: Fn(&[HyperDual64], HyperDual64) -> Result<HyperDual64, E>,
{
    let n = u.len();
    assert!(
        n <= MAX_DOFS,
        "element has {n} local DOFs, more than MAX_DOFS"
    );
    let dir = HyperDual64::new(0.0, 0.0, 1.0, 0.0);
    let mut x = [HyperDual64::from_re(0.0); MAX_DOFS];
    for (xi, &ui) in x.iter_mut().zip(u) {
        *xi = HyperDual64::from_re(ui);
    }
    if n == 0 {
        return Ok(energy(&x[..0], dir)?.eps2);
    }
    let mut dw = 0.0;
    for i in 0..n {
        x[i].eps1 = 1.0;
        let r = energy(&x[..n], dir)?;
        x[i].eps1 = 0.0;
        g_dot[i] = r.eps1eps2;
        dw = r.eps2;
    }
    Ok(dw)
}

/// For `W = ψ(s)` with a scalar piece `s`: `(ψ', ∂ψ/∂ε, ∂ψ'/∂ε)` at `s` of
/// `psi(s, ε)` (ε the direction's dual unit), by one hyper-dual evaluation.
pub fn seeded_scalar<F, E>(psi: F, s: f64) -> Result<(f64, f64, f64), E>
where
    F: Fn(HyperDual64, HyperDual64) -> Result<HyperDual64, E>,
{
    let r = psi(
        HyperDual64::new(s, 1.0, 0.0, 0.0),
        HyperDual64::new(0.0, 0.0, 1.0, 0.0),
    )?;
    Ok((r.eps1, r.eps2, r.eps1eps2))
}

/// The directional derivative of `out = f(u, ε)` (a vector of at most
/// [`MAX_HISTORY`] values) along `u + ε u̇` and the direction ε: the
/// derivative parts go into `out` (its length is the output's). One dual
/// evaluation.
pub fn seeded_directional<F, E>(f: F, u: &[f64], u_dot: &[f64], out: &mut [f64]) -> Result<(), E>
where
    F: Fn(&[Dual64], Dual64, &mut [Dual64]) -> Result<(), E>,
{
    let n = u.len();
    assert!(n <= MAX_DOFS && out.len() <= MAX_HISTORY);
    let mut x = [Dual64::from_re(0.0); MAX_DOFS];
    for ((xi, &ui), &di) in x.iter_mut().zip(u).zip(u_dot) {
        *xi = Dual64::new(ui, di);
    }
    let mut y = [Dual64::from_re(0.0); MAX_HISTORY];
    let m = out.len();
    f(&x[..n], Dual64::new(0.0, 1.0), &mut y[..m])?;
    for (o, yi) in out.iter_mut().zip(&y[..m]) {
        *o = yi.eps;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::{abs_diff_eq, assert_abs_diff_eq};

    /// f = x0² x1 + sin(x2) x0.
    fn known<D: Scalar>(x: &[D]) -> D {
        x[0] * x[0] * x[1] + x[2].sin() * x[0]
    }

    #[test]
    fn full_hessian_of_a_known_function() {
        let u = [1.5, -0.5, 0.3];
        let mut g = [0.0; 3];
        let mut h = [0.0; 9];
        let w = full_hessian(known, &u, &mut g, &mut h);
        let (s, c) = (0.3f64.sin(), 0.3f64.cos());
        assert_abs_diff_eq!(w, 1.5 * 1.5 * -0.5 + s * 1.5, epsilon = 1e-15);
        let ge = [2.0 * 1.5 * -0.5 + s, 1.5 * 1.5, c * 1.5];
        let he = [-1.0, 3.0, c, 3.0, 0.0, 0.0, c, 0.0, -s * 1.5];
        for k in 0..3 {
            assert_abs_diff_eq!(g[k], ge[k], epsilon = 1e-14);
        }
        for k in 0..9 {
            assert!(abs_diff_eq!(h[k], he[k], epsilon = 1e-14), "h[{k}]");
        }
    }

    #[test]
    fn scalar_derivatives_of_a_cubic() {
        let (f, d1, d2) = scalar_derivatives(|x| x * x * x, 2.0);
        assert_eq!((f, d1, d2), (8.0, 12.0, 12.0));
    }
}
