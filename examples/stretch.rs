//! S5 of the source study on a fixed topology: a 10×10 hybrid tissue (81
//! cells) stretched by 30 % in 60 steps, for `k_D = 10 k_V` and
//! `k_D = 0.1 k_V`, with area penalties `λ_A = 5 max(k_D, k_V)`. Prints the
//! reaction per step.
//!
//!     cargo run --release --example stretch

use monolayer::scenes::stretch::{Stretch, run_stretch};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    for (kd, kv) in [(1.0, 0.1), (0.1, 1.0)] {
        let scene = Stretch::s5(kd, kv, 5.0 * f64::max(kd, kv));
        let start = Instant::now();
        let run = run_stretch(&scene)?;
        let wall = start.elapsed();
        println!(
            "S5, k_D = {kd}, k_V = {kv}, λ_A = {}",
            scene.spec.area_penalty
        );
        println!(
            "{:>5} {:>8} {:>12} {:>11} {:>11} {:>11} {:>5} {:>9} {:>9} {:>8}",
            "step", "u_x", "R_x", "W_nodal", "W_vertex", "W_area", "iter", "E_D", "E_V", "max dA"
        );
        for s in &run.steps {
            println!(
                "{:>5} {:>8.4} {:>12.6e} {:>11.4e} {:>11.4e} {:>11.4e} {:>5} {:>9.2e} {:>9.2e} {:>7.2}%",
                s.step,
                s.u_x,
                s.reaction,
                s.energies.nodal,
                s.energies.vertex,
                s.energies.area,
                s.iterations,
                s.e_nodal,
                s.e_vertex,
                100.0 * s.max_area_change
            );
        }
        let iterations: usize = run.steps.iter().map(|s| s.iterations).sum();
        println!(
            "wall time {:.1} ms for {} steps, {iterations} Newton iterations\n",
            wall.as_secs_f64() * 1e3,
            run.steps.len()
        );
    }
    Ok(())
}
