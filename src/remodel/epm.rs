//! The Equilibrium-Preserving Map (spec §8, §12.2): after a topology
//! change, choose the rest lengths of the new bars so that the nodal forces
//! match those before remodelling.
//!
//! **Ours (the default)** works with the traction law the elements use.
//! Nodal equilibrium is linear in the bar forces `f` (`t = f ∂l/∂u`):
//! `B f = c`, with `B` the bars' length gradients and `c` the target minus
//! the forces of what is not mapped (areas, ξ-penalties). We take the
//! minimum-norm correction of the forces the transfer gave
//! (`f_ref`: a surviving bar's old force, zero for a bar born stress-free),
//! `f = f_ref + Bᵀ (B Bᵀ)⁻¹ (c − B f_ref)` — a sparse SPD solve the size of
//! the DOFs, no tiny regulariser — and recover each rest length from the
//! element law, `1/L = (k + √(k² + 4klf)) / (2kl)`, clamping forces beyond
//! the largest compression `−k/(4l)` any rest length can give (reported).
//! On an unchanged topology `B f_ref = c` already and the map is an exact
//! no-op.
//!
//! **Source** reproduces the published formulation for comparison: the
//! simplified traction `t = k(l/L − 1)` (a factor `1/L` off the element
//! law), unknowns `θ = 1/L`, Tikhonov `λ_L Σ (θ − 1/l)²` with
//! `λ_L = 10⁻¹²`, solved through the normal equations.

use crate::model::Model;
use crate::solver::SparseCholesky;
use crate::tissue::{Tissue, TissueLaw, sets};
use faer::sparse::SymbolicSparseColMat;
use monolayer_elements::geometry::segment_length_gradient;
use monolayer_elements::{EvalPath, MAX_DOFS, NodalBar, VertexBar};

/// Which bars one mapping problem holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MapNetworks {
    /// Nodal and vertex bars together match the total nodal force.
    Full,
    /// Nodal bars match the old nodal-network force, vertex bars the old
    /// vertex-network (plus area) force: the stress contrast of the two
    /// networks survives.
    Split,
}

/// Which formulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MapVariant {
    /// Consistent with the element law; minimum-norm force correction.
    Consistent,
    /// The source's published formulation.
    Source,
}

/// The forces to match, per global node DOF, recorded on the old topology.
#[derive(Clone, Debug, PartialEq)]
pub struct MapTargets {
    /// `g_D`: the nodal network's residual at each node DOF.
    pub nodal: Vec<f64>,
    /// `g_V + g_A` (+ anything else not nodal): the rest of the residual.
    pub rest: Vec<f64>,
}

impl MapTargets {
    /// Records the targets of `model` at its converged state `u` (only node
    /// DOFs, `2 n_nodes` of them, survive a topology change).
    pub fn record(tissue: &Tissue, model: &Model, u: &[f64]) -> Self {
        let n = 2 * tissue.nodes.len();
        let nodal = residual_of(model, u, |name| name.starts_with(sets::NODAL));
        let rest = residual_of(model, u, |name| !name.starts_with(sets::NODAL));
        Self {
            nodal: nodal[..n].to_vec(),
            rest: rest[..n].to_vec(),
        }
    }

    /// The total force `g_D + g_V + g_A`.
    pub fn total(&self) -> Vec<f64> {
        self.nodal
            .iter()
            .zip(&self.rest)
            .map(|(a, b)| a + b)
            .collect()
    }
}

/// How a mapping went.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MapReport {
    /// `‖g − r‖ / max(‖r‖, 1)` on the new topology before mapping.
    pub error_before: f64,
    /// The same after mapping.
    pub error_after: f64,
    /// Split map: the nodal network's error after mapping.
    pub nodal_error_after: Option<f64>,
    /// Split map: the vertex network's (with areas) error after mapping.
    pub vertex_error_after: Option<f64>,
    /// Bars whose force had to be clamped at `−k/(4l)` (consistent) or
    /// whose rest length came out non-positive and was left unchanged
    /// (source).
    pub infeasible_bars: usize,
    /// Largest relative change of a rest length.
    pub max_relative_change: f64,
    /// Bars mapped.
    pub bars: usize,
    /// Whether the bar forces could match the target exactly: the linear
    /// system was consistent (relative residual ≤ 1e-9) and no force had to
    /// be clamped. Only then is `error_after` at round-off level.
    pub feasible: bool,
}

/// Why a map could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// A network has several branches or a law without a rest length.
    #[error(
        "the map handles single-branch networks of rest-length laws (elastic, active, power); {0}"
    )]
    Unsupported(String),
    /// The linear system could not be factorised.
    #[error("the mapping system is singular: {0}")]
    Singular(String),
}

/// The global residual of the groups whose name `pick` accepts.
pub fn residual_of(model: &Model, u: &[f64], pick: impl Fn(&str) -> bool) -> Vec<f64> {
    let mut g = vec![0.0; u.len()];
    for group in model.groups().iter().filter(|g| pick(g.name())) {
        group.assemble(u, EvalPath::Fast, 0..group.len(), &mut g, None);
    }
    g
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn relative(g: &[f64], r: &[f64]) -> f64 {
    let d: Vec<f64> = g.iter().zip(r).map(|(a, b)| a - b).collect();
    norm(&d) / norm(r).max(1.0)
}

/// One mapped bar: its set, index, length and length gradient.
struct Column {
    set: String,
    index: usize,
    length: f64,
    rows: Vec<(usize, f64)>,
    law: TissueLaw,
}

fn columns(model: &Model, u: &[f64], nodal: bool, vertex: bool) -> Result<Vec<Column>, MapError> {
    let mut cols = Vec::new();
    for group in model.groups() {
        let name = group.name();
        let is_nodal = name.starts_with(sets::NODAL);
        let is_vertex = name.starts_with(sets::VERTEX);
        if !((is_nodal && nodal) || (is_vertex && vertex)) {
            continue;
        }
        if name != sets::NODAL && name != sets::VERTEX {
            return Err(MapError::Unsupported(format!(
                "set '{name}' is a second branch"
            )));
        }
        let mut local = [0.0; MAX_DOFS];
        let mut ds = [0.0; MAX_DOFS];
        for k in 0..group.len() {
            let dofs = group.dofs(k);
            let n = dofs.len();
            for (l, &d) in local.iter_mut().zip(dofs) {
                *l = u[d as usize];
            }
            let (length, law) = if is_nodal {
                let Some(set) = model.set::<NodalBar<TissueLaw>>(name) else {
                    continue;
                };
                let (l, e) = NodalBar::<TissueLaw>::length(&local[..4]);
                ds[..4].copy_from_slice(&[e[0], e[1], -e[0], -e[1]]);
                (l, set.elements()[k].law.clone())
            } else {
                let Some(set) = model.set::<VertexBar<TissueLaw>>(name) else {
                    continue;
                };
                let bar = &set.elements()[k];
                let l =
                    segment_length_gradient(&bar.ends[0], &bar.ends[1], &local[..n], &mut ds[..n]);
                (l, bar.law.clone())
            };
            if law.committed_rest().is_none() {
                return Err(MapError::Unsupported(format!(
                    "set '{name}' has a {} law",
                    law_name(&law)
                )));
            }
            let rows = dofs
                .iter()
                .zip(&ds[..n])
                .map(|(&d, &v)| (d as usize, v))
                .collect();
            cols.push(Column {
                set: name.to_string(),
                index: k,
                length,
                rows,
                law,
            });
        }
    }
    Ok(cols)
}

fn law_name(law: &TissueLaw) -> &'static str {
    use monolayer_elements::law::BarLaw;
    law.name()
}

/// A symmetric matrix from lower-triangle entries `(row ≥ col, value)`
/// (duplicates summed), every diagonal present: pattern, values, diagonal
/// positions.
fn lower_csc(
    n: usize,
    entries: Vec<(usize, usize, f64)>,
) -> (SymbolicSparseColMat<usize>, Vec<f64>, Vec<usize>) {
    // bucket by column, then sort and merge each (short) column
    let mut columns: Vec<Vec<(usize, f64)>> = (0..n).map(|k| vec![(k, 0.0)]).collect();
    for (r, c, v) in entries {
        columns[c].push((r, v));
    }
    let mut col_ptr = Vec::with_capacity(n + 1);
    col_ptr.push(0usize);
    let (mut rows, mut values): (Vec<usize>, Vec<f64>) = (Vec::new(), Vec::new());
    let mut diag = vec![0usize; n];
    for (c, col) in columns.iter_mut().enumerate() {
        col.sort_unstable_by_key(|e| e.0);
        for &(r, v) in col.iter() {
            if rows.len() > col_ptr[c] && rows.last() == Some(&r) {
                if let Some(x) = values.last_mut() {
                    *x += v;
                }
                continue;
            }
            if r == c {
                diag[c] = rows.len();
            }
            rows.push(r);
            values.push(v);
        }
        col_ptr.push(rows.len());
    }
    (
        SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows),
        values,
        diag,
    )
}

/// Solves the symmetric system given by lower-triangle entries, refining
/// `refine` times with `apply` (the exact operator): when the matrix is
/// singular (rigid-body modes of `B Bᵀ`) the factorisation is of `K + μI`,
/// and refinement removes the shift's bias on every consistent component.
fn solve_spd(
    n: usize,
    entries: Vec<(usize, usize, f64)>,
    rhs: &mut [f64],
    refine: usize,
    apply: impl Fn(&[f64]) -> Vec<f64>,
) -> Result<f64, MapError> {
    let (pattern, values, diag) = lower_csc(n, entries);
    let mut chol =
        SparseCholesky::new(pattern.as_ref()).map_err(|e| MapError::Singular(format!("{e:?}")))?;
    let factor = chol
        .factor(&values, &diag, false)
        .ok_or_else(|| MapError::Singular("no diagonal shift makes it positive definite".into()))?;
    let b = rhs.to_vec();
    factor.solve_in_place(rhs);
    for _ in 0..refine {
        let ax = apply(rhs);
        let mut r: Vec<f64> = b.iter().zip(&ax).map(|(bi, ai)| bi - ai).collect();
        if norm(&r) <= 1e-15 * norm(&b) {
            break;
        }
        factor.solve_in_place(&mut r);
        rhs.iter_mut().zip(&r).for_each(|(x, d)| *x += d);
    }
    Ok(factor.shift)
}

/// Relative residual `‖B f − c‖ / max(‖c‖, 1)` of bar forces `f`.
fn force_residual(cols: &[Column], f: &[f64], target: &[f64]) -> f64 {
    let mut r = target.to_vec();
    for (c, &fc) in cols.iter().zip(f) {
        for &(row, v) in &c.rows {
            r[row] -= v * fc;
        }
    }
    // rows no mapped bar touches are not the map's to match
    let mut touched = vec![false; target.len()];
    cols.iter()
        .flat_map(|c| &c.rows)
        .for_each(|&(row, _)| touched[row] = true);
    let mut num = 0.0;
    for (ri, t) in r.iter().zip(&touched) {
        if *t {
            num += ri * ri;
        }
    }
    num.sqrt() / norm(target).max(1.0)
}

/// One mapping problem: bars `cols` match `target` (over all DOFs). Returns
/// each bar's `(rest length, clamped)` and whether the linear problem was
/// consistent.
fn solve_forces(
    cols: &[Column],
    target: &[f64],
    variant: MapVariant,
) -> Result<(Vec<(f64, bool)>, bool), MapError> {
    let ndofs = target.len();
    match variant {
        MapVariant::Consistent => {
            // f_ref: the static force each bar has now
            let f_ref: Vec<f64> = cols
                .iter()
                .map(|c| c.law.static_tension(c.length).unwrap_or(0.0))
                .collect();
            // rhs = c − B f_ref; (B Bᵀ) λ = rhs over the DOFs the bars touch
            let mut rhs = target.to_vec();
            for (c, &f) in cols.iter().zip(&f_ref) {
                for &(r, v) in &c.rows {
                    rhs[r] -= v * f;
                }
            }
            let mut touched = vec![usize::MAX; ndofs];
            let mut order = Vec::new();
            for c in cols {
                for &(r, _) in &c.rows {
                    if touched[r] == usize::MAX {
                        touched[r] = order.len();
                        order.push(r);
                    }
                }
            }
            let mut entries = Vec::new();
            for c in cols {
                for &(r1, v1) in &c.rows {
                    for &(r2, v2) in &c.rows {
                        let (a, b) = (touched[r1], touched[r2]);
                        if a >= b {
                            entries.push((a, b, v1 * v2));
                        }
                    }
                }
            }
            let mut lambda: Vec<f64> = order.iter().map(|&r| rhs[r]).collect();
            // B Bᵀ v, applied through B
            let apply = |v: &[f64]| {
                let mut out = vec![0.0; v.len()];
                for c in cols {
                    let w: f64 = c.rows.iter().map(|&(r, x)| x * v[touched[r]]).sum();
                    c.rows.iter().for_each(|&(r, x)| out[touched[r]] += x * w);
                }
                out
            };
            solve_spd(order.len(), entries, &mut lambda, 4, apply)?;
            let f: Vec<f64> = cols
                .iter()
                .zip(&f_ref)
                .map(|(c, &f0)| {
                    f0 + c
                        .rows
                        .iter()
                        .map(|&(r, v)| v * lambda[touched[r]])
                        .sum::<f64>()
                })
                .collect();
            let consistent = force_residual(cols, &f, target) <= 1e-9;
            let rests = cols
                .iter()
                .zip(&f)
                .map(|(c, &fc)| {
                    c.law
                        .rest_for_tension(fc, c.length)
                        .unwrap_or((c.length, true))
                })
                .collect();
            Ok((rests, consistent))
        }
        MapVariant::Source => {
            // A θ = b with A = B diag(k l), b = c + B k; (AᵀA + λ_L I) θ = Aᵀ b + λ_L / l
            const LAMBDA_L: f64 = 1e-12;
            let k: Vec<f64> = cols.iter().map(|c| c.law.stiffness()).collect();
            let mut b = target.to_vec();
            for (c, &kc) in cols.iter().zip(&k) {
                for &(r, v) in &c.rows {
                    b[r] += v * kc;
                }
            }
            // rows of A by DOF: (bar, value)
            let mut by_dof: Vec<Vec<(usize, f64)>> = vec![Vec::new(); ndofs];
            for (j, (c, &kc)) in cols.iter().zip(&k).enumerate() {
                for &(r, v) in &c.rows {
                    by_dof[r].push((j, v * kc * c.length));
                }
            }
            let mut entries = Vec::new();
            let mut rhs: Vec<f64> = cols.iter().map(|c| LAMBDA_L / c.length).collect();
            for (row, br) in by_dof.iter().zip(&b) {
                for &(j1, a1) in row {
                    rhs[j1] += a1 * br;
                    for &(j2, a2) in row {
                        if j1 >= j2 {
                            entries.push((j1, j2, a1 * a2));
                        }
                    }
                }
            }
            entries.extend((0..cols.len()).map(|j| (j, j, LAMBDA_L)));
            // the source solves its normal equations once, as published
            solve_spd(cols.len(), entries, &mut rhs, 0, |v| v.to_vec())?;
            // the simplified traction of the source's own model
            let f: Vec<f64> = cols
                .iter()
                .zip(&rhs)
                .zip(&k)
                .map(|((c, &th), &kc)| kc * (c.length * th - 1.0))
                .collect();
            let consistent = force_residual(cols, &f, target) <= 1e-9;
            let rests = cols
                .iter()
                .zip(&rhs)
                .map(|(c, &theta)| {
                    if theta > 0.0 && theta.is_finite() {
                        (1.0 / theta, false)
                    } else {
                        (c.law.committed_rest().unwrap_or(c.length), true)
                    }
                })
                .collect();
            Ok((rests, consistent))
        }
    }
}

/// Maps the rest lengths of `model` (on the new topology, at state `u`) so
/// that its nodal forces match `targets`, in place.
pub fn map_rest_lengths(
    model: &mut Model,
    u: &[f64],
    targets: &MapTargets,
    networks: MapNetworks,
    variant: MapVariant,
) -> Result<MapReport, MapError> {
    let n = u.len();
    let pad = |v: &[f64]| {
        let mut t = v.to_vec();
        t.resize(n, 0.0);
        t
    };
    let total = pad(&targets.total());
    let error_before = relative(&residual_of(model, u, |_| true), &total);
    // what is not mapped (areas, ξ-penalties) stays as it is
    let fixed = residual_of(model, u, |name| {
        !name.starts_with(sets::NODAL) && !name.starts_with(sets::VERTEX)
    });
    let problems: Vec<(bool, bool, Vec<f64>)> = match networks {
        MapNetworks::Full => vec![(
            true,
            true,
            total.iter().zip(&fixed).map(|(a, b)| a - b).collect(),
        )],
        MapNetworks::Split => {
            let rest = pad(&targets.rest);
            vec![
                (true, false, pad(&targets.nodal)),
                (
                    false,
                    true,
                    rest.iter().zip(&fixed).map(|(a, b)| a - b).collect(),
                ),
            ]
        }
    };
    let mut report = MapReport {
        error_before,
        feasible: true,
        ..MapReport::default()
    };
    for (nodal, vertex, target) in problems {
        let cols = columns(model, u, nodal, vertex)?;
        if cols.is_empty() {
            continue;
        }
        let (solution, consistent) = solve_forces(&cols, &target, variant)?;
        report.feasible &= consistent;
        report.bars += cols.len();
        for (c, (rest, infeasible)) in cols.iter().zip(solution) {
            report.infeasible_bars += usize::from(infeasible);
            let old = c.law.committed_rest().unwrap_or(rest);
            report.max_relative_change = report.max_relative_change.max((rest / old - 1.0).abs());
            let mut law = c.law.clone();
            law.reset_rest(rest, c.length);
            if c.set.starts_with(sets::NODAL) {
                if let Some(set) = model.set_mut::<NodalBar<TissueLaw>>(&c.set) {
                    set.elements_mut()[c.index].law = law;
                }
            } else if let Some(set) = model.set_mut::<VertexBar<TissueLaw>>(&c.set) {
                set.elements_mut()[c.index].law = law;
            }
        }
    }
    report.feasible &= report.infeasible_bars == 0;
    report.error_after = relative(&residual_of(model, u, |_| true), &total);
    if networks == MapNetworks::Split {
        let nodal = residual_of(model, u, |name| name.starts_with(sets::NODAL));
        let rest = residual_of(model, u, |name| !name.starts_with(sets::NODAL));
        report.nodal_error_after = Some(relative(&nodal, &pad(&targets.nodal)));
        report.vertex_error_after = Some(relative(&rest, &pad(&targets.rest)));
    }
    Ok(report)
}
