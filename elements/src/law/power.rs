//! The power-law rest-length law and its held-bar closed form.

use super::{
    BarLaw, LawError, Validate, stored_dt, strain_energy, strain_energy_derivatives,
    strain_energy_with,
};
use crate::ad::Scalar;
use crate::sensitivity::{Seed, SensitivityError};

/// At most this many iterations of the local (safeguarded Newton) solve.
const MAX_LOCAL_ITERATIONS: usize = 200;

/// Power-law bar: the rest length evolves by
///
/// ```text
/// L̇/L = γ/(ε+1) · s(ε − ε_c),   s(z) = sign(z)|z|^n,   ε = l/L − 1,
/// i.e.  L̇ = f(L, l) = γ L² s(l/L − 1 − ε_c) / l,
/// ```
///
/// built so that a bar held at fixed `l` relaxes as `σ(t) = A t^(−α) + B`
/// exactly (`σ = k ε`; see [`Relaxation`]). The θ-scheme gives a scalar
/// nonlinear equation for `L = L_(n+1)`:
///
/// ```text
/// R(L; l) = L − C − θ Δt f(L, l) = 0,   C = L_n + (1−θ) Δt f(L_n, l_n),
/// ```
///
/// solved in `f64` by a safeguarded Newton iteration
/// ([`PowerLaw::solve_rest`]). Its root lies between `C` and the
/// homeostatic length `l/(1+ε_c)` (where `f = 0`), which brackets it
/// whenever `C > 0` — always for `θ = 1`. The exact derivatives of
/// `L_(n+1)(l)` for the AD path come from the implicit-function theorem by
/// iterating the same equation in dual arithmetic from the converged root:
/// with the real slope `J = ∂R/∂L` each step `L ← L − R(L; l)/J` multiplies
/// the error of the dual parts by `O(l − l*)`, so the first step makes `L'`
/// exact (the residual) and the second `L''` (the tangent). The hand path
/// uses the implicit-function formulas
/// `L' = −R_l/R_L`, `L'' = −(R_ll + 2 R_lL L' + R_LL L'²)/R_L`.
///
/// The step's energy is `W(l) = ½ k (l/L_(n+1)(l) − 1)²`. Units: `k`
/// energy, `γ` 1/time, `ε_c` and `n` dimensionless. If the local equation
/// has no admissible root (`C ≤ 0`: `θ < 1` with too large a `Δt`) the
/// energy is NaN: the step fails and can be retried with a smaller `Δt`.
/// `s` is evaluated sign-safely (`|z|^n` with `z → 0` is 0; at exactly
/// `z = 0` the one-sided derivatives `s' = [n = 1]`, `s'' = 0` are used,
/// which for `n < 2` stand for infinite ones). For `n < 2` the tangent is
/// singular at the homeostatic strain (`s'' ∝ |ε − ε_c|^(n−2)`); the
/// source's fits use `n = 4` and `n = 6.4`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowerLaw {
    /// Stiffness `k ≥ 0` (energy).
    pub k: f64,
    /// Rate `γ ≥ 0` (1/time).
    pub gamma: f64,
    /// Homeostatic strain `ε_c > −1`.
    pub eps_c: f64,
    /// Exponent `n > 0` (fractional allowed).
    pub n: f64,
    /// θ of the θ-scheme, in `(0, 1]`.
    pub theta: f64,
    /// Time step `Δt > 0` of the step under way.
    pub dt: f64,
    /// History: the committed rest length `L_n > 0`.
    pub rest: f64,
    /// History: the committed current length `l_n > 0`.
    pub length: f64,
}

impl PowerLaw {
    /// A power law with stiffness `k`, rate `gamma`, homeostatic strain
    /// `eps_c`, exponent `n`, scheme parameter `theta`, time step `dt` and
    /// initial rest length `rest` (history `L_n = l_n = rest`; see
    /// [`PowerLaw::with_history`]).
    pub fn new(
        k: f64,
        gamma: f64,
        eps_c: f64,
        n: f64,
        theta: f64,
        dt: f64,
        rest: f64,
    ) -> Result<Self, LawError> {
        let law = Self {
            k,
            gamma,
            eps_c,
            n,
            theta,
            dt,
            rest,
            length: rest,
        };
        law.validate()?;
        Ok(law)
    }

    /// The same law with history `L_n = rest`, `l_n = length`.
    pub fn with_history(mut self, rest: f64, length: f64) -> Result<Self, LawError> {
        (self.rest, self.length) = (rest, length);
        self.validate()?;
        Ok(self)
    }

    /// Checks every parameter and the history.
    pub fn validate(&self) -> Result<(), LawError> {
        let c = Validate("power");
        c.non_negative("k", self.k)?;
        c.non_negative("gamma", self.gamma)?;
        c.strain("eps_c", self.eps_c)?;
        c.positive("n", self.n)?;
        c.theta(self.theta)?;
        c.positive("dt", self.dt)?;
        c.positive("rest", self.rest)?;
        c.positive("length", self.length)?;
        Ok(())
    }

    /// The rate `L̇ = f(L, l)` and its slope `∂f/∂L = γ (2 L s/l − s')`.
    fn rate_and_slope(&self, rest: f64, l: f64) -> (f64, f64) {
        let (s, ds, _) = signed_pow(l / rest - 1.0 - self.eps_c, self.n);
        (
            self.gamma * rest * rest * s / l,
            self.gamma * (2.0 * rest * s / l - ds),
        )
    }

    /// The known part `C = L_n + (1−θ) Δt f(L_n, l_n)` of the update.
    fn explicit_part(&self) -> f64 {
        let (f, _) = self.rate_and_slope(self.rest, self.length);
        self.rest + (1.0 - self.theta) * self.dt * f
    }

    /// Solves the local equation `R(L; l) = 0` for `L_(n+1)` in `f64`:
    /// Newton's iteration from `C`, kept inside the bracket between `C` and
    /// `l/(1+ε_c)` and replaced by bisection whenever it would leave it or
    /// not halve the step (Numerical Recipes' `rtsafe`).
    pub fn solve_rest(&self, l: f64) -> Result<f64, LawError> {
        let fail = |reason| Err(LawError::LocalSolve { length: l, reason });
        if !(l > 0.0 && l.is_finite()) {
            return fail("the current length is not finite and positive");
        }
        let c = self.explicit_part();
        if !(c > 0.0 && c.is_finite()) {
            return fail("L_n + (1−θ) Δt L̇_n ≤ 0 (Δt too large for θ < 1) or not finite");
        }
        let home = l / (1.0 + self.eps_c);
        let kappa = self.theta * self.dt;
        let residual = |x: f64| {
            let (f, df) = self.rate_and_slope(x, l);
            (x - c - kappa * f, 1.0 - kappa * df)
        };
        // R(lo) ≤ 0 ≤ R(hi): f > 0 below the homeostatic length, < 0 above.
        let (mut lo, mut hi) = if c <= home { (c, home) } else { (home, c) };
        let mut x = c;
        let (mut r, mut dr) = residual(x);
        let (mut dx, mut dx_old) = (hi - lo, hi - lo);
        for _ in 0..MAX_LOCAL_ITERATIONS {
            if r == 0.0 {
                return Ok(x);
            }
            if r < 0.0 {
                lo = x;
            } else {
                hi = x;
            }
            let newton = x - r / dr;
            let take_newton = dr.is_finite()
                && dr != 0.0
                && newton > lo
                && newton < hi
                && (r / dr).abs() < 0.5 * dx_old.abs();
            dx_old = dx;
            let next = if take_newton { newton } else { 0.5 * (lo + hi) };
            dx = next - x;
            x = next;
            if dx.abs() <= 2.0 * f64::EPSILON * x {
                return Ok(x);
            }
            (r, dr) = residual(x);
            if !r.is_finite() {
                return fail("the local residual is not finite");
            }
        }
        fail("the local iteration did not converge")
    }

    /// `(L_(n+1), ∂L_(n+1)/∂l, ∂²L_(n+1)/∂l²)` at current length `l` by the
    /// implicit-function theorem on `R(L; l) = 0` (closed-form partials).
    pub fn rest_derivatives(&self, l: f64) -> Result<(f64, f64, f64), LawError> {
        let rest = self.solve_rest(l)?;
        let (s, s1, s2) = signed_pow(l / rest - 1.0 - self.eps_c, self.n);
        // φ = P s(z), P = L²/l, z = l/L − 1 − ε_c; R = L − C − κ φ.
        let (lr, kappa) = (rest, self.theta * self.dt * self.gamma); // lr: L_(n+1)
        let (p, p_l, p_x) = (lr * lr / l, 2.0 * lr / l, -lr * lr / (l * l));
        let (p_ll, p_lx, p_xx) = (2.0 / l, -2.0 * lr / (l * l), 2.0 * lr * lr / (l * l * l));
        let (z_l, z_x) = (-l / (lr * lr), 1.0 / lr);
        let (z_ll, z_lx) = (2.0 * l / (lr * lr * lr), -1.0 / (lr * lr));
        // subscripts: l = ∂/∂L (rest), x = ∂/∂l (current)
        let phi_l = p_l * s + p * s1 * z_l;
        let phi_x = p_x * s + p * s1 * z_x;
        let phi_ll = p_ll * s + 2.0 * p_l * s1 * z_l + p * (s2 * z_l * z_l + s1 * z_ll);
        let phi_lx = p_lx * s + p_l * s1 * z_x + p_x * s1 * z_l + p * (s2 * z_l * z_x + s1 * z_lx);
        let phi_xx = p_xx * s + 2.0 * p_x * s1 * z_x + p * s2 * z_x * z_x;
        let r_l = 1.0 - kappa * phi_l;
        let d = kappa * phi_x / r_l;
        let d2 = kappa * (phi_xx + 2.0 * phi_lx * d + phi_ll * d * d) / r_l;
        Ok((rest, d, d2))
    }

    /// The update `L_(n+1)(l)` for any scalar: the `f64` root, then two
    /// chord steps of the local equation in the scalar's arithmetic.
    fn update<D: Scalar>(&self, l: D) -> D {
        let l0 = l.re();
        let Ok(root) = self.solve_rest(l0) else {
            return D::from(f64::NAN);
        };
        let c = self.explicit_part();
        let kappa = self.theta * self.dt;
        let (_, df) = self.rate_and_slope(root, l0);
        let inv_slope = (1.0 - kappa * df).recip();
        let mut rest = D::from(root);
        for _ in 0..2 {
            let z = l / rest - 1.0 - self.eps_c;
            let f = rest * rest / l * signed_pow_scalar(z, self.n) * self.gamma;
            let r = rest - c - f * kappa;
            rest -= r * inv_slope;
        }
        rest
    }
}

impl PowerLaw {
    /// The rate `f(L, l) = γ L² s(l/L − 1 − ε_c)/l` for any scalar, `γ`,
    /// `ε_c` and `n` read through `seed` (the sensitivities' path).
    fn rate_with<D: Scalar>(&self, seed: &Seed<'_, D>, rest: D, l: D) -> D {
        let z = l / rest - seed.param("eps_c", self.eps_c) - 1.0;
        rest * rest / l * signed_pow_seeded(seed, z, self.n) * seed.param("gamma", self.gamma)
    }

    /// [`PowerLaw::update`] with the parameters and the history `L_n, l_n`
    /// read through `seed`: the `f64` root, then two chord steps of the
    /// local equation `R(L; l, p, L_n, l_n) = 0` in the scalar's arithmetic
    /// with the real slope `J = ∂R/∂L` — the implicit-function theorem by
    /// iteration: the first step makes the first-order parts
    /// (`dL_(n+1)/dp` along the seed, `∂L_(n+1)/∂l`) exact, the second the
    /// mixed one (`∂²L_(n+1)/∂l∂p`, which the residual's sensitivity needs).
    fn update_with<D: Scalar>(&self, seed: &Seed<'_, D>, l: D) -> D {
        let l0 = l.re();
        let Ok(root) = self.solve_rest(l0) else {
            return D::from(f64::NAN);
        };
        let (rest_n, length_n) = (seed.history(0, self.rest), seed.history(1, self.length));
        let c = rest_n + self.rate_with(seed, rest_n, length_n) * ((1.0 - self.theta) * self.dt);
        let kappa = self.theta * self.dt;
        let (_, df) = self.rate_and_slope(root, l0);
        let inv_slope = (1.0 - kappa * df).recip();
        let mut rest = D::from(root);
        for _ in 0..2 {
            let r = rest - c - self.rate_with(seed, rest, l) * kappa;
            rest -= r * inv_slope;
        }
        rest
    }
}

impl BarLaw for PowerLaw {
    crate::state::fields_state!(PowerLaw {
        k,
        gamma,
        eps_c,
        n,
        theta,
        dt,
        rest,
        length
    });

    fn name(&self) -> &'static str {
        "power"
    }

    #[inline]
    fn energy<D: Scalar>(&self, l: D) -> D {
        strain_energy(self.k, l, self.update(l))
    }

    fn derivatives_hand(&self, l: f64) -> Option<(f64, f64, f64)> {
        Some(match self.rest_derivatives(l) {
            Ok((rest, d, d2)) => strain_energy_derivatives(self.k, l, rest, d, d2),
            Err(_) => (f64::NAN, f64::NAN, f64::NAN),
        })
    }

    fn rest_length(&self, l: f64) -> f64 {
        self.solve_rest(l).unwrap_or(f64::NAN)
    }

    fn energy_with<D: Scalar>(&self, seed: &Seed<'_, D>, l: D) -> Result<D, SensitivityError> {
        let k = seed.param("k", self.k);
        Ok(strain_energy_with(k, l, self.update_with(seed, l)))
    }

    /// `L_n, l_n`.
    fn history_len(&self) -> usize {
        2
    }

    fn next_history_with<D: Scalar>(
        &self,
        seed: &Seed<'_, D>,
        l: D,
        out: &mut [D],
    ) -> Result<(), SensitivityError> {
        out[0] = self.update_with(seed, l);
        out[1] = l;
        Ok(())
    }

    fn commit(&mut self, l: f64) {
        self.rest = self.rest_length(l);
        self.length = l;
    }

    fn set_time_step(&mut self, dt: f64) {
        self.dt = stored_dt(dt);
    }
}

/// `s(z) = sign(z)|z|^n` and its first two derivatives, sign-safe: no
/// `powf` of a negative base, `|z|^n → 0` at `z = 0` (where the one-sided
/// derivatives `s' = [n = 1]`, `s'' = 0` are returned).
fn signed_pow(z: f64, n: f64) -> (f64, f64, f64) {
    let a = z.abs();
    if a == 0.0 {
        return (0.0, if n == 1.0 { 1.0 } else { 0.0 }, 0.0);
    }
    let sign = z.signum();
    let p = a.powf(n - 2.0); // |z|^(n−2), so that s = sign·p·a², s' = n p a
    let (s1, s2) = (n * a.powf(n - 1.0), n * (n - 1.0) * sign * p);
    (sign * a.powf(n), s1, s2)
}

/// `s(z)` for any (at most second-order) scalar, by its Taylor polynomial
/// about the real part: `s0 + s1 dz + ½ s2 dz²` with `dz = z − re(z)`,
/// exact in value, first and second derivatives.
fn signed_pow_scalar<D: Scalar>(z: D, n: f64) -> D {
    let z0 = z.re();
    let (s0, s1, s2) = signed_pow(z0, n);
    let dz = z - z0;
    dz * (dz * (0.5 * s2) + s1) + s0
}

/// `s(z)` with the exponent read through `seed`: [`signed_pow_scalar`]
/// unless `n` is the parameter differentiated, then `sign(z) |z|^n` with
/// `n` a scalar too (`∂s/∂n = s ln|z|`; 0 at `z = 0`).
fn signed_pow_seeded<D: Scalar>(seed: &Seed<'_, D>, z: D, n: f64) -> D {
    if !seed.is("n") {
        return signed_pow_scalar(z, n);
    }
    let n = seed.param("n", n);
    let z0 = z.re();
    if z0 == 0.0 {
        return D::zero();
    }
    (z * z0.signum()).powd(n) * z0.signum()
}

/// The held-bar relaxation the power law reproduces exactly:
/// `σ(t) = A t^(−α) + B` (`σ = k ε`, energy units) with
/// `n = 1 + 1/α`, `γ = α (k/A)^(1/α)`, `ε_c = B/k`, and the rest length of
/// a bar held at `l`, `L(t) = k l / (A t^(−α) + B + k)` (MODEL.md §4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Relaxation {
    /// Stiffness `k > 0`.
    pub k: f64,
    /// Amplitude `A > 0` of the decaying part (energy units).
    pub a: f64,
    /// Decay exponent `α > 0`.
    pub alpha: f64,
    /// Plateau stress `B` (energy units), `B/k > −1`.
    pub b: f64,
}

impl Relaxation {
    /// The power-law exponent `n = 1 + 1/α`.
    pub fn exponent(&self) -> f64 {
        1.0 + 1.0 / self.alpha
    }

    /// The rate `γ = α (k/A)^(1/α)`.
    pub fn gamma(&self) -> f64 {
        self.alpha * (self.k / self.a).powf(1.0 / self.alpha)
    }

    /// The homeostatic strain `ε_c = B/k`.
    pub fn eps_c(&self) -> f64 {
        self.b / self.k
    }

    /// The held bar's stress `σ(t) = A t^(−α) + B`.
    pub fn stress(&self, t: f64) -> f64 {
        self.a * t.powf(-self.alpha) + self.b
    }

    /// The held bar's rest length `L(t) = k l / (σ(t) + k)` at length `l`.
    pub fn rest_length(&self, l: f64, t: f64) -> f64 {
        self.k * l / (self.stress(t) + self.k)
    }

    /// A power law for a bar held at length `l` from time `t0 > 0`: its
    /// parameters from `(k, A, α, B)`, history `L_n = L(t0)`, `l_n = l`.
    pub fn law(&self, theta: f64, dt: f64, l: f64, t0: f64) -> Result<PowerLaw, LawError> {
        let c = Validate("power");
        c.positive("k", self.k)?;
        c.positive("a", self.a)?;
        c.positive("alpha", self.alpha)?;
        c.check("b", self.b, self.b / self.k > -1.0, "finite with B/k > −1")?;
        c.positive("t0", t0)?;
        c.positive("length", l)?;
        PowerLaw::new(
            self.k,
            self.gamma(),
            self.eps_c(),
            self.exponent(),
            theta,
            dt,
            self.rest_length(l, t0),
        )?
        .with_history(self.rest_length(l, t0), l)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ad::scalar_derivatives;
    use approx::{abs_diff_eq, assert_abs_diff_eq, relative_eq};

    fn laws() -> Vec<PowerLaw> {
        let mut v = Vec::new();
        for (n, theta, gamma_dt, eps_n, eps_c) in [
            (6.4, 0.5, 0.3, 0.02, 0.005),  // stretched beyond ε_c
            (6.4, 1.0, 50.0, -0.1, 0.005), // ε < ε_c, stiff
            (1.3, 0.5, 1.0, 0.4, 0.1),
            (1.3, 1.0, 5.0, -0.05, 0.2), // ε < ε_c
            (4.0, 0.7, 2.0, 0.3, 0.03),
            (1.0, 0.5, 1.0, 0.2, 0.0), // linear
        ] {
            let rest = 1.1;
            let law = PowerLaw::new(2.0, gamma_dt, eps_c, n, theta, 1.0, rest)
                .unwrap()
                .with_history(rest, rest * (1.0 + eps_n))
                .unwrap();
            v.push(law);
        }
        v
    }

    /// dL/dl and d²L/dl²: AD (dual chord steps) = implicit-function formula
    /// = finite differences of the f64 solve.
    #[test]
    fn rest_length_derivatives_by_ad_ift_and_fd_agree() {
        for law in laws() {
            for strain in [-0.15, 0.0, 0.05, 0.3] {
                let l = law.rest * (1.0 + strain) * 1.01;
                let (rest, d, d2) = law.rest_derivatives(l).unwrap();
                let (ra, da, d2a) = scalar_derivatives(|x| law.update(x), l);
                assert!(
                    abs_diff_eq!(ra, rest, epsilon = 1e-14 * rest),
                    "{law:?} l={l}"
                );
                assert!(
                    abs_diff_eq!(da, d, epsilon = 1e-11 * d.abs().max(1e-3)),
                    "{law:?} l={l}: AD {da} IFT {d}"
                );
                assert!(
                    abs_diff_eq!(d2a, d2, epsilon = 1e-9 * d2.abs().max(1e-3)),
                    "{law:?} l={l}: AD {d2a} IFT {d2}"
                );
                let h = 1e-5 * l;
                let f = |x: f64| law.solve_rest(x).unwrap();
                let d_fd = (f(l + h) - f(l - h)) / (2.0 * h);
                let d2_fd = (f(l + h) - 2.0 * f(l) + f(l - h)) / (h * h);
                assert!(
                    abs_diff_eq!(d_fd, d, epsilon = 1e-7 * d.abs().max(1e-2)),
                    "{law:?} l={l}: FD {d_fd} IFT {d}"
                );
                assert!(
                    abs_diff_eq!(d2_fd, d2, epsilon = 1e-3 * d2.abs().max(1e-1)),
                    "{law:?} l={l}: FD {d2_fd} IFT {d2}"
                );
            }
        }
    }

    #[test]
    fn the_local_root_solves_the_theta_scheme_equation() {
        for law in laws() {
            for l in [0.5, 1.0, 1.1, 1.5, 3.0] {
                let x = law.solve_rest(l).unwrap();
                let (f, _) = law.rate_and_slope(x, l);
                let r = x - law.explicit_part() - law.theta * law.dt * f;
                assert!(
                    abs_diff_eq!(r, 0.0, epsilon = 1e-14 * x.max(1.0)),
                    "{law:?} l={l}: R = {r}"
                );
                let home = l / (1.0 + law.eps_c);
                let c = law.explicit_part();
                assert!(x >= c.min(home) && x <= c.max(home));
            }
        }
    }

    #[test]
    fn an_unsolvable_step_is_a_typed_error_and_a_nan_energy() {
        // θ = ½, a bar far below its rest length and a huge Δt: C < 0.
        let law = PowerLaw::new(1.0, 10.0, 0.0, 2.0, 0.5, 10.0, 1.0)
            .unwrap()
            .with_history(1.0, 0.5)
            .unwrap();
        let e = law.solve_rest(0.5).unwrap_err();
        assert!(e.to_string().contains("Δt too large"), "{e}");
        assert!(law.energy(0.5f64).is_nan());
        assert!(law.derivatives_hand(0.5).unwrap().1.is_nan());
        // a smaller step is fine
        let mut small = law;
        small.set_time_step(0.01);
        assert!(small.energy(0.5f64).is_finite());
    }

    #[test]
    fn signed_power_is_safe_at_zero_and_negative() {
        assert_eq!(signed_pow(0.0, 6.4), (0.0, 0.0, 0.0));
        assert_eq!(signed_pow(0.0, 1.0), (0.0, 1.0, 0.0));
        let (s, s1, s2) = signed_pow(-0.5, 1.3);
        assert_abs_diff_eq!(s, -0.5f64.powf(1.3), epsilon = 1e-16);
        assert_abs_diff_eq!(s1, 1.3 * 0.5f64.powf(0.3), epsilon = 1e-15);
        assert_abs_diff_eq!(s2, -1.3 * 0.3 * 0.5f64.powf(-0.7), epsilon = 1e-15);
        let (v, d, dd) = scalar_derivatives(|z| signed_pow_scalar(z, 1.3), -0.5);
        assert_eq!((v, d, dd), (s, s1, s2));
    }

    #[test]
    fn the_closed_form_solves_the_ode() {
        let rel = Relaxation {
            k: 0.011,
            a: 0.002,
            alpha: 1.0 / 5.4,
            b: 5.5e-5,
        };
        let law = rel.law(1.0, 1.0, 1.3, 2.0).unwrap();
        assert_abs_diff_eq!(law.n, 6.4, epsilon = 1e-12);
        assert_abs_diff_eq!(law.eps_c, 0.005, epsilon = 1e-12);
        for t in [0.5, 2.0, 20.0] {
            let (l, h) = (1.3, 1e-5 * t);
            let d_rest = (rel.rest_length(l, t + h) - rel.rest_length(l, t - h)) / (2.0 * h);
            let (f, _) = law.rate_and_slope(rel.rest_length(l, t), l);
            assert!(
                relative_eq!(d_rest, f, max_relative = 1e-7),
                "t={t}: {d_rest} vs {f}"
            );
        }
    }
}
