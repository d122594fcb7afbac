//! How a tissue remodels after a step ([`Remodel`], the [`super::Body::Remodel`]
//! of `Tissue<2>` and `Tissue<3>`): re-triangulate, carry the state over,
//! add the hooks' and the protocol's sets, run the map. It lives on the
//! pipeline's side, which runs it, not in a scene, which only chooses it.

use super::{Remodelled, SceneError};
use crate::model::Model;
use crate::remodel::{
    EquilibriumMap, MapNetworks, MapScope, MapTargets, MapVariant, RestPolicy, changed_nodes,
    remesh,
};
use crate::tissue::Tissue;

/// Remodelling after every converged step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Remodel {
    /// Rest lengths of new bars before any map.
    pub policy: RestPolicy,
    /// The Equilibrium-Preserving Map to run, if any.
    pub map: Option<(MapNetworks, MapVariant)>,
    /// Which bars the map changes: all, or those around the changes.
    pub scope: MapScope,
}

impl Remodel {
    /// The stages after a converged, committed step: re-triangulate the
    /// current positions, carry the state over, map the rest lengths
    /// (`mapper` keeps what one map leaves for the next). `None` when the
    /// topology did not change.
    pub fn after_step(
        &self,
        tissue: &Tissue,
        model: &Model,
        u: &[f64],
        step: usize,
        mapper: &mut EquilibriumMap,
    ) -> Result<Option<Remodelled<Tissue>>, SceneError> {
        self.after_step_with(tissue, model, u, step, mapper, |_, _, _| Ok(()))
    }

    /// [`Remodel::after_step`] with `add` adding element sets of its own to
    /// the new model before the map (the pipeline's hooks): the map then
    /// keeps their forces as they are and fits the bars around them.
    pub fn after_step_with(
        &self,
        tissue: &Tissue,
        model: &Model,
        u: &[f64],
        step: usize,
        mapper: &mut EquilibriumMap,
        add: impl FnOnce(&Tissue, &[f64], &mut Model) -> Result<(), SceneError>,
    ) -> Result<Option<Remodelled<Tissue>>, SceneError> {
        let Some(mut r) = remesh(tissue, model, u, self.policy)? else {
            return Ok(None);
        };
        add(&r.tissue, &r.state, &mut r.model)?;
        let started = std::time::Instant::now();
        let map = match self.map {
            Some((networks, variant)) => {
                let targets = MapTargets::record(tissue, model, u);
                Some(
                    mapper
                        .map_in(
                            &r.tissue.sets,
                            &mut r.model,
                            &r.state,
                            &targets,
                            networks,
                            variant,
                            self.scope,
                            &changed_nodes(&r.diff),
                        )
                        .map_err(|source| SceneError::Map { step, source })?,
                )
            }
            None => None,
        };
        Ok(Some(Remodelled {
            nodal_born: r.diff.edges_born.clone(),
            tissue: r.tissue,
            model: r.model,
            state: r.state,
            nodal_events: r.nodal_events,
            vertex_events: r.vertex_events,
            map_seconds: if map.is_some() {
                started.elapsed().as_secs_f64()
            } else {
                0.0
            },
            map,
        }))
    }
}
