//! The step pipeline's user hooks: a user's own element — a perimeter
//! contractility `½ Γ P²` on every cell, written here in a few lines —
//! added to the built-in S5 scene *with remodelling* through
//! [`Hooks::add_elements`]. With `Γ = 0` the run is the built-in one bit for
//! bit; with `Γ > 0` the set follows every topology change (one element per
//! cell of each new tissue) and its energy is a column of `series.csv`.

use monolayer::model::{ElementSet, Model, SetHandle};
use monolayer::pipeline::{HookError, Hooks, Remodel};
use monolayer::prelude::*;
use monolayer::remodel::{MapNetworks, MapVariant, RestPolicy};
use monolayer::run::run_scene_with_hooks;
use monolayer::scenes::Scene;
use monolayer::scenes::stretch::{Stretch, run_stretch, run_stretch_with_hooks};
use monolayer::tissue::{AreaTransfer, Tissue};
use std::ops::ControlFlow;

/// `W = ½ Γ P²`, `P` the perimeter of a cell's ring of vertices.
struct Perimeter {
    ring: Vec<Vertex>,
    gamma: f64,
    ndofs: usize,
}

impl Element for Perimeter {
    fn name(&self) -> &'static str {
        "perimeter"
    }
    fn ndofs(&self) -> usize {
        self.ndofs
    }
    fn energy<S: Scalar>(&self, u: &[S]) -> S {
        let m = self.ring.len();
        let mut p = S::from(0.0);
        for k in 0..m {
            let (a, b) = (
                self.ring[k].position::<2, S>(u),
                self.ring[(k + 1) % m].position::<2, S>(u),
            );
            let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
            p += (dx * dx + dy * dy).sqrt();
        }
        p * p * (0.5 * self.gamma)
    }
}

/// Adds a perimeter element on every cell of each model the scene builds.
struct PerimeterHook {
    gamma: f64,
    handle: Option<SetHandle<Perimeter>>,
    /// Models built (the first, then one per remodelling).
    built: usize,
    /// Steps seen, each checked: one element per cell of its tissue.
    checked: usize,
}

impl PerimeterHook {
    fn new(gamma: f64) -> Self {
        Self {
            gamma,
            handle: None,
            built: 0,
            checked: 0,
        }
    }
}

impl Hooks for PerimeterHook {
    fn add_elements(
        &mut self,
        tissue: &Tissue,
        _state: &[f64],
        model: &mut Model,
    ) -> Result<(), HookError> {
        let mut set = ElementSet::on("perimeter", &tissue.dofs);
        for cell in tissue.topology.cells() {
            let (ring, nodes, xis) = tissue.cell_ring(cell.node as usize);
            let ndofs = ring.iter().map(Vertex::dof_extent::<2>).max().unwrap_or(0);
            let element = Perimeter {
                ring,
                gamma: self.gamma,
                ndofs,
            };
            set.push_nodes(element, &tissue.dofs, &nodes, &xis)?;
        }
        self.handle = Some(model.add(set)?);
        self.built += 1;
        Ok(())
    }

    fn after_step(
        &mut self,
        _step: usize,
        tissue: &Tissue,
        system: &System,
        _state: &[f64],
    ) -> ControlFlow<()> {
        let set = system
            .set(self.handle.expect("added"))
            .expect("this model's set");
        assert_eq!(set.len(), tissue.topology.cells().len());
        self.checked += 1;
        ControlFlow::Continue(())
    }
}

/// The perimeter hook extends planar tissues only: surfaces and
/// aggregates are left alone.
impl Hooks<monolayer::tissue::Tissue<3>> for PerimeterHook {}
impl Hooks<monolayer::aggregate::Aggregate> for PerimeterHook {}

/// S5 (`k_D = 10 k_V`, `λ_A = 5`) Delaunay-updated after every step with the
/// full map, cells keeping their pressure across neighbour changes.
fn remodelled_s5() -> Stretch {
    let mut scene = Stretch::s5(1.0, 0.1, 5.0);
    scene.remodel = Some(Remodel {
        policy: RestPolicy::Refresh,
        map: Some((MapNetworks::Full, MapVariant::Consistent)),
        scope: Default::default(),
    });
    scene.spec.area_transfer = AreaTransfer::KeepPressure;
    scene
}

#[test]
fn a_zero_perimeter_element_leaves_the_run_bit_for_bit() {
    let scene = remodelled_s5();
    let plain = run_stretch(&scene).unwrap();
    let mut hook = PerimeterHook::new(0.0);
    let hooked = run_stretch_with_hooks(&scene, &mut hook, &mut ()).unwrap();
    let events: usize = plain.steps.iter().map(|s| s.nodal_events).sum();
    assert!(events >= 10, "the scene must remodel: {events} events");
    // one model at the start, one per remodelling: a step whose events
    // fall inside it remodels at each (at most 16 inside, one after)
    let remodelled = plain
        .steps
        .iter()
        .filter(|s| s.nodal_events + s.vertex_events > 0)
        .count();
    assert!(
        (1 + remodelled..=1 + 17 * remodelled).contains(&hook.built),
        "{} models for {remodelled} remodelled steps",
        hook.built
    );
    assert_eq!(hook.checked, plain.steps.len());
    assert_eq!(plain.steps.len(), hooked.steps.len());
    for (a, b) in plain.steps.iter().zip(&hooked.steps) {
        assert_eq!(
            a.reaction.to_bits(),
            b.reaction.to_bits(),
            "step {}",
            a.step
        );
        assert_eq!(a.iterations, b.iterations, "step {}", a.step);
        assert_eq!(a.energies.total().to_bits(), b.energies.total().to_bits());
        assert_eq!(b.energies.other, vec![("perimeter".to_string(), 0.0)]);
    }
    assert_eq!(plain.state, hooked.state);
}

#[test]
fn a_perimeter_contractility_survives_every_remesh_and_reaches_the_series() {
    let scene = remodelled_s5();
    let out = std::env::temp_dir().join(format!("monolayer-hooks-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut hook = PerimeterHook::new(0.01);
    let summary = run_scene_with_hooks(
        "s5-perimeter",
        &Scene::Stretch(scene),
        &out,
        &mut hook,
        |_| {},
    )
    .unwrap();
    assert!(summary.remodelling_events >= 10, "{summary:?}");
    assert!(hook.built >= 5, "rebuilt {} times", hook.built);
    assert_eq!(hook.checked, 60);
    let csv = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|&c| c == "energy_perimeter")
        .unwrap_or_else(|| panic!("no energy_perimeter column in {header:?}"));
    let energies: Vec<f64> = lines
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect();
    assert_eq!(energies.len(), 60);
    // ½ Γ P² over 81 cells of perimeter ≈ 4: ≈ 6.5, growing with the stretch
    assert!(
        energies.iter().all(|&e| e > 5.0 && e < 20.0),
        "{energies:?}"
    );
    assert!(energies[59] > energies[0], "{energies:?}");
    std::fs::remove_dir_all(&out).unwrap();
}
