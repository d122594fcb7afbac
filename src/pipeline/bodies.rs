//! The bodies the scenes simulate: tissues in the plane and on a surface
//! in space (the 3D aggregate implements [`Body`] in its own module).

use super::{AddSets, Body, Remodel, Remodelled, SceneError};
use crate::model::Model;
use crate::output::Frame;
use crate::remodel::{EquilibriumMap, remesh, retriangulated};
use crate::solver::{NewtonOptions, NewtonReport, Observer, SolveError};
use crate::system::System;
use crate::tissue::saved::SavedTissue;
use crate::tissue::{RemodelEvents, Tissue};

/// What a 3D aggregate cannot do yet.
const CHECKPOINTS: &str = "checkpoints of a 3D aggregate (its tetrahedralisation is not saved yet)";

impl Body for Tissue<2> {
    type Remodel = Remodel;
    type Saved = SavedTissue;

    fn save(&self) -> Result<SavedTissue, SceneError> {
        Ok(self.saved())
    }

    fn restored(&self, saved: SavedTissue) -> Result<Self, SceneError> {
        Ok(Tissue::restored(self, saved)?)
    }

    fn initial_state(&self) -> Vec<f64> {
        Tissue::initial_state(self)
    }

    fn build_model_at(&mut self, u: &[f64]) -> Result<Model, SceneError> {
        Ok(Tissue::build_model_at(self, u)?)
    }

    fn time_step(&self) -> f64 {
        self.spec.dt
    }

    fn frame(&self, model: &Model, u: &[f64], time: f64) -> Frame {
        Tissue::frame(self, model, u, time)
    }

    fn topology_changes_at(&self, u: &[f64]) -> Result<Option<bool>, SceneError> {
        Ok(match self.spec.remodel_events {
            RemodelEvents::InStep => Some(retriangulated(self, u)?.is_some()),
            RemodelEvents::PerStep => None,
        })
    }

    fn inadmissible(&self, u: &[f64], remodelled: bool) -> Option<String> {
        let why = if self.spec.fail_on_inversion {
            "tissue.fail_on_inversion = true"
        } else if remodelled && self.spec.remodel_events == RemodelEvents::InStep {
            "a remodelled tissue is never accepted folded (MODEL.md §12b.10): a smaller \
             tissue.dt splits the step nearer its events; tissue.remodel_events = \"per-step\" \
             runs on and reports the folds"
        } else {
            return None;
        };
        let triangles = self.inverted_triangles(u).unwrap_or(0);
        let cells = self.nonpositive_cells(u).unwrap_or(0);
        (triangles + cells > 0).then(|| {
            format!("{triangles} nodal triangles inverted, {cells} cells with area ≤ 0 ({why})")
        })
    }

    fn remodel(
        &self,
        how: &Remodel,
        model: &Model,
        u: &[f64],
        step: usize,
        mapper: &mut EquilibriumMap,
        add: &mut AddSets<'_, Self>,
    ) -> Result<Option<Remodelled<Self>>, SceneError> {
        how.after_step_with(self, model, u, step, mapper, add)
    }
}

/// A monolayer on a surface in space: re-embedded and re-triangulated at
/// every remodelling. Its networks have zero-energy modes (no bending
/// stiffness); when its spec asks for the penalty (the default), a step is
/// solved with the soft modes of the tangent at its start penalised
/// ([`System::solve_penalised`]), which polishes it to the unpenalised
/// equilibrium (never keeps a penalised state); a step the penalised
/// solve cannot do is retried by plain, shifted Newton from its start.
impl Body for Tissue<3> {
    type Remodel = Remodel;
    type Saved = SavedTissue;

    fn save(&self) -> Result<SavedTissue, SceneError> {
        Ok(self.saved())
    }

    fn restored(&self, saved: SavedTissue) -> Result<Self, SceneError> {
        Ok(Tissue::restored(self, saved)?)
    }

    fn initial_state(&self) -> Vec<f64> {
        Tissue::initial_state(self)
    }

    fn build_model_at(&mut self, u: &[f64]) -> Result<Model, SceneError> {
        Ok(Tissue::build_model_at(self, u)?)
    }

    fn time_step(&self) -> f64 {
        self.spec.dt
    }

    fn frame(&self, model: &Model, u: &[f64], time: f64) -> Frame {
        Tissue::frame(self, model, u, time)
    }

    fn remodel(
        &self,
        how: &Remodel,
        model: &Model,
        u: &[f64],
        _step: usize,
        _mapper: &mut EquilibriumMap,
        add: &mut AddSets<'_, Self>,
    ) -> Result<Option<Remodelled<Self>>, SceneError> {
        if how.map.is_some() {
            return Err(SceneError::Unsupported(
                "the Equilibrium-Preserving Map on a surface in space (it is planar: remodel without a map)",
            ));
        }
        let Some(mut r) = remesh(self, model, u, how.policy)? else {
            return Ok(None);
        };
        add(&r.tissue, &r.state, &mut r.model)?;
        Ok(Some(Remodelled {
            nodal_born: r.diff.edges_born.clone(),
            tissue: r.tissue,
            model: r.model,
            state: r.state,
            nodal_events: r.nodal_events,
            vertex_events: r.vertex_events,
            map: None,
            map_seconds: 0.0,
        }))
    }

    fn solve(
        &self,
        system: &mut System,
        state: &mut [f64],
        newton: &NewtonOptions,
        cancel: &mut dyn Observer,
    ) -> Result<NewtonReport, SolveError> {
        let Some(penalty) = &self.spec.mode_penalty else {
            return system.solve(state, newton, cancel);
        };
        let start = state.to_vec();
        match system.solve_penalised(state, newton, penalty, cancel) {
            // polished to the unpenalised equilibrium inside (plain
            // Newton, then the policy for mechanisms)
            Ok(penalised) => Ok(penalised.newton),
            // abandoned: not the step the uncancelled run makes
            Err(cancelled @ SolveError::Cancelled { .. }) => Err(cancelled),
            Err(error) => {
                // a hard step: plain (shifted) Newton from the step's start
                state.copy_from_slice(&start);
                system.solve(state, newton, cancel).map_err(|e| match e {
                    SolveError::Cancelled { .. } => e,
                    _ => error,
                })
            }
        }
    }
}

/// A 3D aggregate remodels by re-tetrahedralisation; new bars follow the
/// policy (no map: the EPM is the planar hybrid model's).
impl Body for crate::aggregate::Aggregate {
    type Remodel = crate::remodel::RestPolicy;
    type Saved = ();

    fn save(&self) -> Result<(), SceneError> {
        Err(SceneError::Unsupported(CHECKPOINTS))
    }

    fn restored(&self, _saved: ()) -> Result<Self, SceneError> {
        Err(SceneError::Unsupported(CHECKPOINTS))
    }

    fn initial_state(&self) -> Vec<f64> {
        crate::aggregate::Aggregate::initial_state(self)
    }

    fn build_model_at(&mut self, u: &[f64]) -> Result<Model, SceneError> {
        Ok(crate::aggregate::Aggregate::build_model_at(self, u)?)
    }

    fn time_step(&self) -> f64 {
        self.spec.dt
    }

    fn frame(&self, model: &Model, u: &[f64], time: f64) -> Frame {
        crate::aggregate::Aggregate::frame(self, model, u, time)
    }

    fn remodel(
        &self,
        how: &crate::remodel::RestPolicy,
        model: &Model,
        u: &[f64],
        _step: usize,
        _mapper: &mut EquilibriumMap,
        add: &mut AddSets<'_, Self>,
    ) -> Result<Option<Remodelled<Self>>, SceneError> {
        let Some((body, mut model, diff)) = self.remesh(model, u, *how)? else {
            return Ok(None);
        };
        add(&body, u, &mut model)?;
        Ok(Some(Remodelled {
            tissue: body,
            model,
            state: u.to_vec(),
            nodal_events: diff.events(),
            nodal_born: diff.born,
            vertex_events: 0,
            map: None,
            map_seconds: 0.0,
        }))
    }
}
