//! The remodel stage of a step (stage 5 of [`super::run`]): the body
//! re-triangulated at its converged state, the state and the predictor's
//! history carried over, the system rebuilt around the new model.

use super::{Body, Hooks, Protocol, Remodelling, SceneError, Simulation};
use crate::dofs::DofMap;
use crate::model::Model;
use crate::system::System;
use std::time::Instant;

/// The remodel stage: re-triangulate the current positions, carry the
/// state over, add the hooks' and protocol's sets, map the rest lengths
/// ([`Remodel::after_step_with`] for a tissue), rebuild the system. `None` when the
/// topology did not change.
pub(super) fn remodel_stage<P: Protocol + ?Sized, H: Hooks<P::Body> + ?Sized>(
    protocol: &mut P,
    hooks: &mut H,
    sim: &mut Simulation<P::Body>,
    remodel: &<P::Body as Body>::Remodel,
    step: usize,
) -> Result<Option<Remodelling>, SceneError> {
    hooks.before_remodel(&sim.tissue, &sim.state);
    let mut add = |tissue: &P::Body, state: &[f64], model: &mut Model| {
        hooks
            .add_elements(tissue, state, model)
            .map_err(SceneError::Hook)?;
        protocol.add_elements(tissue, state, model)
    };
    // one factor's storage goes round: the system's, done with once
    // remodelling starts, to the map's Gram factors, then to the new system
    sim.mapper.lend_storage(sim.system.take_factor_storage());
    let Some(r) = sim.tissue.remodel(
        remodel,
        sim.system.model(),
        &sim.state,
        step,
        &mut sim.mapper,
        &mut add,
    )?
    else {
        // nothing changed: the system keeps its storage (its next
        // factorisation refills it)
        sim.system.give_factor_storage(sim.mapper.take_storage());
        return Ok(None);
    };
    let constraints = protocol.constraints(&r.tissue);
    let old = *sim.system.model().dofs();
    let t = Instant::now();
    let storage = sim.mapper.take_storage();
    sim.system = System::rebuilt_in(r.model, constraints, &sim.system, storage)?;
    let rebuild_seconds = t.elapsed().as_secs_f64();
    let new = *sim.system.model().dofs();
    let previous = std::mem::take(&mut sim.previous)
        .iter()
        .map(|p| carried_over(p, &old, &new, &r.state))
        .collect::<Option<Vec<_>>>()
        .unwrap_or_default();
    (sim.tissue, sim.state, sim.previous) = (r.tissue, r.state, previous);
    Ok(Some(Remodelling {
        nodal_events: r.nodal_events,
        nodal_born: r.nodal_born,
        vertex_events: r.vertex_events,
        map: r.map,
        map_seconds: r.map_seconds,
        rebuild_seconds,
    }))
}

/// A previous equilibrium of the predictor after a topology change, in the
/// new DOF layout: the nodes stay (a remodelling changes bars, cells and
/// vertices, not nodes, and carries the nodes' DOFs over), so their DOFs
/// keep their previous values; the other DOFs (the `ξ` of relaxed
/// vertices, whose triangles may be new) take their values in the new
/// `state`, as if they had not moved, and are not extrapolated. `None`
/// when the nodes differ. The predictor still keeps its state only when it
/// lowers the energy ([`System::predict_extrapolated`]).
pub(super) fn carried_over(
    previous: &[f64],
    old: &DofMap,
    new: &DofMap,
    state: &[f64],
) -> Option<Vec<f64>> {
    if old.n_nodes() != new.n_nodes() || old.dim() != new.dim() || previous.len() != old.len() {
        return None;
    }
    let mut carried = state.to_vec();
    for (d, value) in carried.iter_mut().enumerate() {
        if let Some((i, c)) = new.node_of(d) {
            *value = previous[old.node(i, c)];
        }
    }
    Some(carried)
}
