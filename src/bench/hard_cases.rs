//! `monolayer bench --hard`: the hard cases of Newton (issue 37), each
//! solved with the old policy (the line search with the shifted Cholesky
//! tangent: [`NewtonOptions::default`], or the scene's own options) and
//! with the trust region ([`TrustRegion::default`]) from the same start,
//! in one process: iterations, factorisations, seconds and how each ended.
//!
//! * the sheared Mikado network ([`monolayer::synthetic::mikado`]): 500
//!   fibres in a box of side 10 (1 464 bars, the network of tests/mikado.rs)
//!   and 4 000 (70 486 bars), stretching only and with bending κ = 10⁻³,
//!   10 % shear in 10 steps; the zero modes of the last state
//!   ([`monolayer::system::System::inertia`]);
//! * the triangulated sheet of `NodalBar3` bars pinned at two adjacent
//!   corners and hanging under gravity, 20 × 20 and 50 × 50 nodes, from its
//!   flat horizontal start (tests/hard_cases.rs), at most
//!   [`SHEET_ITERATIONS`] iterations: `Σ R_z / W − 1` of the end state;
//! * S5 (the source's stretch of 81 cells, its 60 steps) on planes through
//!   the x axis tilted by 0, 0.3, 0.7 and π/2.
//!
//! Factorisations are the linear solver's numeric factorisations (every
//! shift and trial included) for the systems solved here, and the scene's
//! reports' count for S5. `--quick` leaves out the 10⁵-bar networks and
//! the 50 × 50 sheet.

use super::Table;
use monolayer::network::BarNetwork3;
use monolayer::scenes::stretch::{Stretch, Surface, run_surface_stretch};
use monolayer::solver::{NewtonOptions, SolveError, Stop, TrustRegion};
use monolayer::synthetic::mikado::{Mikado, MikadoOptions};
use monolayer::system::System;
use std::fmt::Write as _;
use std::time::Instant;

/// The hanging sheet's iteration limit, each policy (the trust region
/// takes 375 at 20 × 20, the line search 458).
pub const SHEET_ITERATIONS: usize = 1000;

/// The weight of the hanging sheet.
const SHEET_WEIGHT: f64 = 1e-2;

/// One row: a policy on a case.
struct Row {
    case: String,
    unknowns: usize,
    policy: &'static str,
    iterations: usize,
    /// The most iterations of one step.
    most: usize,
    factorizations: usize,
    seconds: f64,
    outcome: String,
}

/// The two policies compared, by name.
fn policies(old: &NewtonOptions) -> [(&'static str, NewtonOptions); 2] {
    [
        ("line search", old.clone()),
        (
            "trust region",
            NewtonOptions {
                trust_region: Some(TrustRegion::default()),
                ..old.clone()
            },
        ),
    ]
}

/// The Mikado network of `fibres` with bending `kappa`, both policies.
fn mikado_rows(fibres: usize, kappa: f64, rows: &mut Vec<Row>) -> Result<(), String> {
    let net = Mikado::generate(&MikadoOptions {
        fibres,
        bending: kappa,
        ..MikadoOptions::default()
    })
    .map_err(|e| e.to_string())?;
    let case = format!(
        "Mikado {} bars, {}",
        net.bars.len(),
        if kappa > 0.0 {
            format!("κ = {kappa:.0e}")
        } else {
            "stretching only".into()
        }
    );
    for (policy, options) in policies(&NewtonOptions::default()) {
        let (mut system, mut u) = net.system().map_err(|e| e.to_string())?;
        let unknowns = system.assembler().free().len();
        let t = Instant::now();
        let steps = net
            .run(&mut system, &mut u, &options)
            .map_err(|e| e.to_string())?;
        let seconds = t.elapsed().as_secs_f64();
        let (mut iterations, mut most, mut floppy) = (0, 0, 0);
        let mut failure = None;
        for s in &steps {
            let its = match &s.outcome {
                Ok(r) => {
                    floppy += usize::from(r.stop == Stop::RoundOffFloor);
                    r.iterations
                }
                Err(SolveError::Unresolved { iteration, .. }) => {
                    floppy += 1;
                    *iteration
                }
                Err(SolveError::NotConverged {
                    iterations,
                    residual,
                    tolerance,
                    ..
                }) => {
                    failure = Some(format!(
                        "step {}: not converged, ‖g‖ = {residual:.2e} > {tolerance:.2e}, E = {:.2e}",
                        s.step,
                        system.energy(&u)
                    ));
                    *iterations
                }
                Err(e) => {
                    failure = Some(format!("step {}: {e}", s.step));
                    0
                }
            };
            iterations += its;
            most = most.max(its);
        }
        let zero = system.inertia(&u).map_or_else(
            |e| format!("inertia: {e}"),
            |i| format!("{} zero modes", i.zero),
        );
        let outcome = match failure {
            Some(f) => format!("fails at {f}"),
            None => format!(
                "{}/{} steps ({floppy} ended at the round-off floor), {zero}, E = {:.1e}",
                steps.len(),
                net.options.steps,
                system.energy(&u)
            ),
        };
        rows.push(Row {
            case: case.clone(),
            unknowns,
            policy,
            iterations,
            most,
            factorizations: system.linear().stats().factorizations,
            seconds,
            outcome,
        });
        eprintln!("hard cases: {case}, {policy}: {seconds:.1} s");
    }
    Ok(())
}

/// The hanging sheet of `n × n` nodes, both policies.
fn sheet_rows(n: usize, rows: &mut Vec<Row>) -> Result<(), String> {
    let net = BarNetwork3::hanging_sheet(n, SHEET_WEIGHT);
    let case = format!("hanging sheet {n}×{n}");
    let old = NewtonOptions {
        max_iterations: SHEET_ITERATIONS,
        ..NewtonOptions::default()
    };
    for (policy, options) in policies(&old) {
        let mut system: System = net.system().map_err(|e| e.to_string())?;
        let mut u = net.state();
        let t = Instant::now();
        let result = system.solve(&mut u, &options, &mut ());
        let seconds = t.elapsed().as_secs_f64();
        let g = system.residual(&u);
        let rz: f64 = [0, n - 1].iter().map(|&c| g[3 * c + 2]).sum();
        let balance = (rz.abs() / SHEET_WEIGHT - 1.0).abs();
        let (iterations, outcome) = match &result {
            Ok(r) => (
                r.iterations,
                format!("{:?}, Σ R_z/W − 1 = {balance:.1e}", r.stop),
            ),
            Err(e) => (
                match e {
                    SolveError::NotConverged { iterations, .. } => *iterations,
                    SolveError::LineSearchFailed { iteration, .. }
                    | SolveError::TrustRegionFailed { iteration, .. }
                    | SolveError::Unresolved { iteration, .. } => *iteration,
                    _ => 0,
                },
                format!("{}; Σ R_z/W − 1 = {balance:.1e}", short(e)),
            ),
        };
        rows.push(Row {
            case: case.clone(),
            unknowns: system.assembler().free().len(),
            policy,
            iterations,
            most: iterations,
            factorizations: system.linear().stats().factorizations,
            seconds,
            outcome,
        });
        eprintln!("hard cases: {case}, {policy}: {seconds:.1} s");
    }
    Ok(())
}

/// The first clause of an error's message (up to its first colon).
fn short(e: &SolveError) -> String {
    let text = e.to_string();
    text.split(':').next().unwrap_or(&text).to_string()
}

/// S5 on the plane tilted by `angle`, both policies.
fn s5_rows(angle: f64, rows: &mut Vec<Row>) {
    let case = format!("S5 tilted {angle:.4}");
    let scene = Stretch::s5(1.0, 0.1, 5.0);
    for (policy, options) in policies(&scene.newton) {
        let mut scene = Stretch::s5(1.0, 0.1, 5.0);
        scene.surface = Surface::TiltedPlane { angle };
        scene.newton = options;
        let t = Instant::now();
        let result = run_surface_stretch(&scene);
        let seconds = t.elapsed().as_secs_f64();
        let row = match result {
            Ok(run) => Row {
                case: case.clone(),
                unknowns: 0,
                policy,
                iterations: run.steps.iter().map(|s| s.iterations).sum(),
                most: run.steps.iter().map(|s| s.iterations).max().unwrap_or(0),
                factorizations: run.steps.iter().map(|s| s.factorizations).sum(),
                seconds,
                outcome: format!(
                    "{}/{} steps, E = {:.10e}",
                    run.steps.len(),
                    scene.steps,
                    run.steps.last().map_or(f64::NAN, |s| s.energies.total())
                ),
            },
            Err(e) => Row {
                case: case.clone(),
                unknowns: 0,
                policy,
                iterations: 0,
                most: 0,
                factorizations: 0,
                seconds,
                outcome: format!("fails: {e}"),
            },
        };
        rows.push(row);
        eprintln!("hard cases: {case}, {policy}: {seconds:.1} s");
    }
}

/// The hard-case table (`monolayer bench --hard`), Markdown.
pub fn hard_report(quick: bool) -> String {
    let mut rows = Vec::new();
    let mut errors = Vec::new();
    let mut fibres = vec![500];
    if !quick {
        fibres.push(4000);
    }
    for &n in &fibres {
        for kappa in [0.0, 1e-3] {
            if let Err(e) = mikado_rows(n, kappa, &mut rows) {
                errors.push(format!("Mikado {n} fibres, κ = {kappa}: {e}"));
            }
        }
    }
    let sheets: &[usize] = if quick { &[20] } else { &[20, 50] };
    for &n in sheets {
        if let Err(e) = sheet_rows(n, &mut rows) {
            errors.push(format!("sheet {n}: {e}"));
        }
    }
    for angle in [0.0, 0.3, 0.7, std::f64::consts::FRAC_PI_2] {
        s5_rows(angle, &mut rows);
    }
    let mut s = String::from("## Hard cases (issue 37)\n\n");
    let _ = writeln!(
        s,
        "The old policy (line search, shifted Cholesky) against the trust region, from the same start. Iterations: the total over the steps, and the most in one step; factorisations: every numeric factorisation, shifts and trials included.\n"
    );
    let table = Table::new(
        &mut s,
        &[
            "case",
            "unknowns",
            "policy",
            "iterations",
            "most a step",
            "factorisations",
            "s",
            "outcome",
        ],
        "lrlrrrrl",
    );
    for r in &rows {
        let unknowns = if r.unknowns > 0 {
            r.unknowns.to_string()
        } else {
            "–".into()
        };
        let _ = writeln!(
            s,
            "| {} | {unknowns} | {} | {} | {} | {} | {:.2} | {} |",
            r.case, r.policy, r.iterations, r.most, r.factorizations, r.seconds, r.outcome
        );
    }
    for e in errors {
        let _ = table.error(&mut s, format!("not run: {e}"));
    }
    let _ = writeln!(s, "\n{}, load {}", super::machine(), super::load_average());
    s
}
