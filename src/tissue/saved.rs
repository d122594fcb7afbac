//! A tissue as a checkpoint keeps it: what a run changed of the tissue its
//! scene builds — the topology (remodelling), the cells' reference areas,
//! the embedding a curved monolayer orients the next one by, the wound and
//! the relaxed vertices (ablation, the ring's contractility). The rest
//! (initial nodes, spec, DOF layout) comes back from the scene.

use super::builder::Tissue;
use super::spec::{Relaxed, TissueError, Wound};
use crate::topology::Topology;

/// A tissue's state for a checkpoint ([`Tissue::saved`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SavedTissue {
    /// The topology's triangles ([`Topology::triangles`]).
    pub triangles: Vec<[u32; 3]>,
    /// Each node's reference cell area (NaN: not a cell yet).
    pub area0: Vec<f64>,
    /// The points the topology was computed from.
    pub planar: Vec<[f64; 2]>,
    /// The wound.
    pub wound: Wound,
    /// The relaxed vertices.
    pub relaxed: Relaxed,
}

impl<const D: usize> Tissue<D> {
    /// What a checkpoint keeps of the tissue.
    pub fn saved(&self) -> SavedTissue {
        SavedTissue {
            triangles: self.topology.triangles().to_vec(),
            area0: self.area0.clone(),
            planar: self.planar.clone(),
            wound: self.spec.wound.clone(),
            relaxed: self.spec.relaxed.clone(),
        }
    }

    /// The tissue `saved` was saved from, `self` being the one its scene
    /// builds at the start (its nodes and spec): the saved topology,
    /// wound and relaxed vertices, the DOFs laid out for them. Its model
    /// is built by the caller ([`Tissue::build_model_at`]).
    pub fn restored(&self, saved: SavedTissue) -> Result<Self, TissueError> {
        let n = self.nodes.len();
        if saved.area0.len() != n || !(saved.planar.is_empty() || saved.planar.len() == n) {
            return Err(TissueError::Degenerate(format!(
                "a saved tissue of {} nodes ({} planar points) for a tissue of {n}",
                saved.area0.len(),
                saved.planar.len()
            )));
        }
        let topology = Topology::from_triangle_list(n, saved.triangles)?;
        let mut spec = self.spec.clone();
        (spec.wound, spec.relaxed) = (saved.wound, saved.relaxed);
        let mut tissue = Tissue::with_topology(self.nodes.clone(), topology, spec, saved.area0)?;
        tissue.planar = saved.planar;
        Ok(tissue)
    }
}
