//! The columns of the map's linear problem: one per mapped bar, its length
//! gradient over the global DOFs (`B`'s column: nodal equilibrium is
//! `B f = c` in the bar forces `f`), read from the tissue's bar sets.

use super::MapError;
use crate::model::Model;
use crate::tissue::{TissueLaw, TissueSets};
use monolayer_elements::MAX_DOFS;
use monolayer_elements::NodalBar;
use monolayer_elements::geometry::segment_length_gradient;
use monolayer_elements::law::BarLaw;

/// The two bar networks the map can change.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Net {
    /// Nodal bars (first branch).
    Nodal,
    /// Vertex bars (first branch).
    Vertex,
}

/// One mapped bar: its network, index, length and length gradient.
pub(super) struct Column {
    pub net: Net,
    pub index: usize,
    pub length: f64,
    pub rows: Vec<(usize, f64)>,
    pub law: TissueLaw,
}

/// Every bar of the networks asked for (`nodal`, `vertex`) at the state
/// `u`, visited with its network, index, DOFs, length, length gradient and
/// law. Fails for a network of several branches or a law without a rest
/// length.
fn for_each_bar(
    model: &Model,
    sets: &TissueSets,
    u: &[f64],
    nodal: bool,
    vertex: bool,
    mut visit: impl FnMut(Net, usize, &[u32], f64, &[f64], &TissueLaw),
) -> Result<(), MapError> {
    let single = |n: usize, what: &str| {
        if n > 1 {
            Err(MapError::Unsupported(format!(
                "the {what} network has {n} branches"
            )))
        } else {
            Ok(())
        }
    };
    let rest_law = |net: Net, law: &TissueLaw| {
        if law.committed_rest().is_none() {
            return Err(MapError::Unsupported(format!(
                "the {} network has a {} law",
                if net == Net::Nodal { "nodal" } else { "vertex" },
                law.name()
            )));
        }
        Ok(())
    };
    let mut local = [0.0; MAX_DOFS];
    let mut ds = [0.0; MAX_DOFS];
    if nodal && let Some(&h) = sets.nodal.first() {
        single(sets.nodal.len(), "nodal")?;
        let set = &model[h];
        for (k, bar) in set.elements().iter().enumerate() {
            rest_law(Net::Nodal, &bar.law)?;
            let (l, e) = NodalBar::<TissueLaw>::length(set.gather(k, u, &mut local));
            let grad = [e[0], e[1], -e[0], -e[1]];
            visit(Net::Nodal, k, set.element_dofs(k), l, &grad, &bar.law);
        }
    }
    if vertex && let Some(&h) = sets.vertex.first() {
        single(sets.vertex.len(), "vertex")?;
        let set = &model[h];
        for (k, bar) in set.elements().iter().enumerate() {
            rest_law(Net::Vertex, &bar.law)?;
            let local = set.gather(k, u, &mut local);
            let n = local.len();
            ds[..n].fill(0.0);
            let (l, _) =
                segment_length_gradient::<2>(&bar.ends[0], &bar.ends[1], local, &mut ds[..n]);
            visit(Net::Vertex, k, set.element_dofs(k), l, &ds[..n], &bar.law);
        }
    }
    Ok(())
}

/// The columns of the bars of the networks asked for (`nodal`, `vertex`)
/// at the state `u` that `keep` accepts (by network and index; every bar
/// for a global map). Fails for a network of several branches or a law
/// without a rest length.
pub(super) fn columns(
    model: &Model,
    sets: &TissueSets,
    u: &[f64],
    nodal: bool,
    vertex: bool,
    keep: &dyn Fn(Net, usize) -> bool,
) -> Result<Vec<Column>, MapError> {
    let mut cols = Vec::new();
    for_each_bar(
        model,
        sets,
        u,
        nodal,
        vertex,
        |net, index, dofs, length, ds, law| {
            if !keep(net, index) {
                return;
            }
            // (an element reads each DOF once: the model rejects repeats)
            let rows = dofs
                .iter()
                .zip(ds)
                .map(|(&d, &v)| (d as usize, v))
                .collect();
            cols.push(Column {
                net,
                index,
                length,
                rows,
                law: law.clone(),
            });
        },
    )?;
    Ok(cols)
}

/// `B_h f_h`: the nodal forces of the bars of the networks asked for that
/// `keep` rejects (a local map's held bars), each at the force the map's
/// columns start from (its static tension at the current length; see
/// `solve_forces`), over all DOFs (`ndofs` of them). A local map's bars
/// match the target less these.
pub(super) fn held_forces(
    model: &Model,
    sets: &TissueSets,
    u: &[f64],
    nodal: bool,
    vertex: bool,
    keep: &dyn Fn(Net, usize) -> bool,
) -> Result<Vec<f64>, MapError> {
    let mut g = vec![0.0; u.len()];
    for_each_bar(
        model,
        sets,
        u,
        nodal,
        vertex,
        |net, index, dofs, length, ds, law| {
            if keep(net, index) {
                return;
            }
            let f = law.static_tension(length).unwrap_or(0.0);
            for (&d, &v) in dofs.iter().zip(ds) {
                g[d as usize] += v * f;
            }
        },
    )?;
    Ok(g)
}

/// The DOFs of every bar of the networks asked for, per network (nodal,
/// vertex) by bar index — what a local map walks its rings over.
pub(super) fn bar_dofs<'a>(
    model: &'a Model,
    sets: &TissueSets,
    nodal: bool,
    vertex: bool,
) -> [Vec<&'a [u32]>; 2] {
    let mut dofs: [Vec<&'a [u32]>; 2] = Default::default();
    if nodal && let Some(&h) = sets.nodal.first() {
        let s = &model[h];
        dofs[0] = (0..s.len()).map(|k| s.element_dofs(k)).collect();
    }
    if vertex && let Some(&h) = sets.vertex.first() {
        let s = &model[h];
        dofs[1] = (0..s.len()).map(|k| s.element_dofs(k)).collect();
    }
    dofs
}

/// Relative residual `‖B f − c‖ / max(‖c‖, 1)` of bar forces `f`, over the
/// rows a mapped bar touches (the others are not the map's to match).
pub(super) fn force_residual(cols: &[Column], f: &[f64], target: &[f64]) -> f64 {
    let mut r = target.to_vec();
    for (c, &fc) in cols.iter().zip(f) {
        for &(row, v) in &c.rows {
            r[row] -= v * fc;
        }
    }
    let mut touched = vec![false; target.len()];
    cols.iter()
        .flat_map(|c| &c.rows)
        .for_each(|&(row, _)| touched[row] = true);
    let num: f64 = r
        .iter()
        .zip(&touched)
        .filter(|(_, t)| **t)
        .map(|(ri, _)| ri * ri)
        .sum();
    num.sqrt() / super::norm(target).max(1.0)
}

/// `‖c − B f‖` of bar forces `f` against `target`, over all DOFs.
pub(super) fn imbalance(cols: &[Column], f: &[f64], target: &[f64]) -> f64 {
    let mut r = target.to_vec();
    for (c, &fc) in cols.iter().zip(f) {
        for &(row, v) in &c.rows {
            r[row] -= v * fc;
        }
    }
    super::norm(&r)
}

/// Puts `law` on bar `index` of the first branch of network `net`.
pub(super) fn set_law(
    model: &mut Model,
    sets: &TissueSets,
    net: Net,
    index: usize,
    law: TissueLaw,
) {
    match net {
        Net::Nodal => {
            if let Some(&h) = sets.nodal.first()
                && let Some(bar) = model[h].elements_mut().get_mut(index)
            {
                bar.law = law;
            }
        }
        Net::Vertex => {
            if let Some(&h) = sets.vertex.first()
                && let Some(bar) = model[h].elements_mut().get_mut(index)
            {
                bar.law = law;
            }
        }
    }
}
