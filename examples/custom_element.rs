//! A user-defined element in a few lines: an angular spring between three
//! nodes, verified with the tangent checker and solved together with the
//! built-in bars — a discrete elastic cantilever under a tip load.
//!
//!     cargo run --release --example custom_element

use monolayer::dofs::{Constraints, DofMap};
use monolayer::prelude::*;

/// `W = ½ κ (φ − φ0)²`, `φ` the turning angle at node j between the
/// segments i→j and j→k. Local DOFs `[x_i, y_i, x_j, y_j, x_k, y_k]`.
struct AngularSpring {
    kappa: f64,
    phi0: f64,
}

impl Element for AngularSpring {
    fn name(&self) -> &'static str {
        "angular_spring"
    }
    fn ndofs(&self) -> usize {
        6
    }
    fn energy<D: Scalar>(&self, u: &[D]) -> D {
        let (ax, ay) = (u[2] - u[0], u[3] - u[1]);
        let (bx, by) = (u[4] - u[2], u[5] - u[3]);
        let phi = (ax * by - ay * bx).atan2(ax * bx + ay * by);
        let d = phi - self.phi0;
        d * d * (0.5 * self.kappa)
    }
    // Residual and tangent: automatic, from `energy`.
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // 1. Verify the element at random states.
    let spring = AngularSpring {
        kappa: 2.0,
        phi0: 0.3,
    };
    let states: Vec<Vec<f64>> = (0..20)
        .map(|k| {
            let t = k as f64 * 0.37;
            vec![
                0.0,
                0.0,
                1.0 + 0.1 * t.sin(),
                0.2 * t.cos(),
                1.8,
                0.5 * (2.0 * t).sin(),
            ]
        })
        .collect();
    let report = check::check_states(
        "angular spring",
        states.iter().map(|u| (&spring, u.as_slice())),
    );
    println!("{report}");
    assert!(report.passes(&check::Bounds::default()));

    // 2. A cantilever: n stiff bars along x, angular springs at the joints,
    //    the first two nodes clamped, a small load at the tip.
    let (n, a, kappa, load) = (20, 0.05, 1.0, 1e-3);
    let dofs = DofMap::new(n + 1);
    let mut bars = ElementSet::new("bars");
    let mut springs = ElementSet::new("angular springs");
    for i in 0..n {
        bars.push(
            NodalBar::new(Elastic::new(100.0, a)),
            &[2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3],
        )?;
    }
    for j in 1..n {
        let d: Vec<usize> = (2 * j - 2..2 * j + 4).collect();
        springs.push(AngularSpring { kappa, phi0: 0.0 }, &d)?;
    }
    let mut tip = ElementSet::new("tip load");
    tip.push(NodalLoad::new([0.0, -load]), &[2 * n, 2 * n + 1])?;
    let mut model = Model::new(dofs.len());
    model.add(bars)?.add(springs)?.add(tip)?;
    let mut constraints = Constraints::none(dofs.len());
    constraints.fix_node(0);
    constraints.fix_node(1);
    let mut system = System::new(model, constraints)?;
    let mut u: Vec<f64> = (0..=n).flat_map(|i| [i as f64 * a, 0.0]).collect();
    let r = system.solve(&mut u, &NewtonOptions::default(), &mut ())?;

    // Small load, so linear theory holds: joint j turns by M_j/κ with
    // M_j = P (x_tip − x_j), and the tip drops by Σ_j (M_j/κ)(x_tip − x_j)
    // = P a² (n−1) n (2n−1) / (6 κ); Euler–Bernoulli's P ℓ³/(3 κ a) is its
    // continuum limit.
    let nf = n as f64;
    let discrete = load * a * a * (nf - 1.0) * nf * (2.0 * nf - 1.0) / (6.0 * kappa);
    let beam = load * ((nf - 1.0) * a).powi(3) / (3.0 * kappa * a);
    let tip = -u[2 * n + 1];
    println!("converged in {} iterations", r.iterations);
    println!(
        "tip deflection {tip:.6e}; linear discrete theory {discrete:.6e} ({:.1e} relative); beam limit {beam:.6e}",
        (tip - discrete).abs() / discrete
    );
    Ok(())
}
