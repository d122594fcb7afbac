//! Fill-reducing orderings of the synthetic hybrid model's tangent: ours
//! (`monolayer::solver::nested_dissection`), METIS's `METIS_NodeND`
//! and faer's AMD — fill `nnz(L)`, the ordering's time and the numeric
//! factorisation's (best of 3), at each grid size given on the command line.

use faer::sparse::SymbolicSparseColMatRef;
use monolayer::assembly::Assembler;
use monolayer::solver::{LinearOptions, Ordering, OrderingState, SparseCholesky};
use std::time::Instant;

/// The adjacency (no self loops) of the symmetric pattern whose lower
/// triangle is `p`, in METIS's CSR form.
fn adjacency(p: SymbolicSparseColMatRef<'_, usize>) -> (Vec<i32>, Vec<i32>) {
    let n = p.ncols();
    let mut lists = vec![Vec::new(); n];
    for c in 0..n {
        for r in p.row_idx_of_col(c) {
            if r != c {
                lists[c].push(r as i32);
                lists[r].push(c as i32);
            }
        }
    }
    let mut xadj = vec![0i32];
    let mut adjncy = Vec::new();
    for l in &mut lists {
        l.sort_unstable();
        l.dedup();
        adjncy.extend_from_slice(l);
        xadj.push(adjncy.len() as i32);
    }
    (xadj, adjncy)
}

/// Numeric factorisations of `values`, best of 3 (s).
fn factor_time(c: &mut SparseCholesky, values: &[f64], diagonal: &[usize]) -> f64 {
    (0..3)
        .map(|_| {
            let t = Instant::now();
            c.factor(values, diagonal, false)
                .expect("positive definite");
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    println!(
        "| cells | DOFs | ordering | ordering (s) | nnz(L) | nnz(L) / ours | numeric factorisation (s) | / ours |"
    );
    println!("|---:|---:|---|---:|---:|---:|---:|---:|");
    for m in sizes {
        let (model, u, constraints) = monolayer::synthetic::hybrid_grid(m, 0.01)?;
        let assembler = Assembler::new(&model, &constraints)?;
        let pattern = assembler.pattern();
        let n = pattern.ncols();
        // the tangent of the stretched grid (positive definite on the free
        // DOFs)
        let mut g = vec![0.0; u.len()];
        let mut values = vec![0.0; pattern.row_idx().len()];
        assembler.assemble(&model, &u, &mut g, None, Some(&mut values));
        let diagonal = assembler.diagonal();

        let options = LinearOptions {
            ordering: Ordering::NestedDissection,
            ..Default::default()
        };
        let mut ours = SparseCholesky::with_options(pattern, options)?;
        let (ours_ordering, ours_nnz) = (ours.stats().ordering_seconds, ours.stats().factor_nnz);
        let ours_factor = factor_time(&mut ours, &values, diagonal);
        drop(ours);

        let (mut xadj, mut adjncy) = adjacency(pattern);
        let t = Instant::now();
        let (mut perm, mut iperm) = (vec![0i32; n], vec![0i32; n]);
        let mut nvtxs = n as i32;
        // SAFETY: `xadj` (n + 1) and `adjncy` are a valid CSR graph of `n`
        // vertices, `perm` and `iperm` hold `n` entries, and null `vwgt` and
        // `options` select METIS's defaults.
        let status = unsafe {
            metis_sys::METIS_NodeND(
                &mut nvtxs,
                xadj.as_mut_ptr(),
                adjncy.as_mut_ptr(),
                std::ptr::null_mut(),
                std::ptr::null_mut(),
                perm.as_mut_ptr(),
                iperm.as_mut_ptr(),
            )
        };
        if status != metis_sys::rstatus_et_METIS_OK {
            return Err(format!("METIS_NodeND failed: status {status}").into());
        }
        let metis_ordering = t.elapsed().as_secs_f64();
        let state = OrderingState {
            fwd: perm.iter().map(|&p| p as usize).collect(),
            fresh_factor_nnz: usize::MAX,
            inherited: false,
        };
        let mut metis = SparseCholesky::with_ordering(pattern, options, &state)?;
        let metis_nnz = metis.stats().factor_nnz;
        let metis_factor = factor_time(&mut metis, &values, diagonal);
        drop(metis);

        let amd_options = LinearOptions {
            ordering: Ordering::Amd,
            ..Default::default()
        };
        let mut amd = SparseCholesky::with_options(pattern, amd_options)?;
        // faer's AMD runs inside its symbolic analysis
        let (amd_ordering, amd_nnz) = (amd.stats().symbolic_seconds, amd.stats().factor_nnz);
        let amd_factor = factor_time(&mut amd, &values, diagonal);

        let cells = m * m;
        for (name, ord, nnz, f) in [
            (
                "ours (nested dissection)",
                ours_ordering,
                ours_nnz,
                ours_factor,
            ),
            ("METIS `NodeND`", metis_ordering, metis_nnz, metis_factor),
            (
                "AMD (faer; ordering + symbolic)",
                amd_ordering,
                amd_nnz,
                amd_factor,
            ),
        ] {
            println!(
                "| {cells} | {n} | {name} | {ord:.3} | {nnz} | {:.2} | {f:.3} | {:.2} |",
                nnz as f64 / ours_nnz as f64,
                f / ours_factor
            );
        }
    }
    Ok(())
}
