//! The local Equilibrium-Preserving Map (issue #38, item 4) against the
//! global one, on the same input: at every remodelled step of S5 (full
//! map, split map) and S7 (split, regularised) at ~10³ cells, the step's
//! remeshed model is mapped twice — globally, then, its state put back,
//! locally ([`MapScope::Local`], the default rings) — before the run's own
//! map, which the state put back again leaves as it was. The local map's
//! relative force error must be at most the global map's, or 1e-8.

use monolayer::model::Model;
use monolayer::pipeline::{HookError, Hooks, Remodel};
use monolayer::remodel::{
    EquilibriumMap, MapNetworks, MapReport, MapScope, MapTargets, MapVariant, Regularisation,
    RestPolicy, changed_nodes,
};
use monolayer::scenes::stretch::{Stretch, run_stretch_with_hooks};
use monolayer::scenes::wound::{WoundHealing, run_wound_with_hooks};
use monolayer::system::System;
use monolayer::tissue::Tissue;
use monolayer::topology::Topology;
use std::ops::ControlFlow;

/// One remodelled step's two maps.
struct Pair {
    step: usize,
    global: MapReport,
    local: MapReport,
}

/// Maps every remodelled step's input both ways.
struct Compare {
    networks: MapNetworks,
    variant: MapVariant,
    scope: MapScope,
    /// The last converged step's targets and topology, until it remodels.
    pending: Option<(usize, MapTargets, Topology)>,
    pairs: Vec<Pair>,
    /// The run ends after this step (`None`: at its end).
    last_step: Option<usize>,
}

impl Compare {
    fn new(networks: MapNetworks, variant: MapVariant) -> Self {
        Self {
            networks,
            variant,
            scope: MapScope::LOCAL,
            pending: None,
            pairs: Vec::new(),
            last_step: None,
        }
    }

    /// Asserts the local map's error at every step, and prints the worst.
    fn check(&self, label: &str, least_steps: usize) {
        assert!(
            self.pairs.len() >= least_steps,
            "{label}: {} remodelled steps compared, expected ≥ {least_steps}",
            self.pairs.len()
        );
        let mut worst = (0.0f64, 0);
        for p in &self.pairs {
            let (g, l) = (p.global.error_after, p.local.error_after);
            assert!(
                l.is_finite() && l <= g.max(1e-8),
                "{label} step {}: local {l:e} against global {g:e} ({:?} against {:?})",
                p.step,
                p.local,
                p.global
            );
            // the local map holds most of the tissue's bars, or grew to all
            assert!(
                (p.local.held > 0 && p.local.bars < p.global.bars) || p.local.rings.is_none(),
                "{label} step {}: {:?}",
                p.step,
                p.local
            );
            if l / g.max(1e-300) > worst.0 {
                worst = (l / g.max(1e-300), p.step);
            }
        }
        let held: f64 = self
            .pairs
            .iter()
            .map(|p| p.local.held as f64 / (p.local.held + p.local.bars) as f64)
            .sum::<f64>()
            / self.pairs.len() as f64;
        let grown = self
            .pairs
            .iter()
            .filter(|p| p.local.rings != Some(MapScope::DEFAULT_RINGS))
            .count();
        eprintln!(
            "{label}: {} remodelled steps; largest local/global error {:.3} (step {}); \
             {:.1} % of the bars held on average; {grown} steps grew their rings",
            self.pairs.len(),
            worst.0,
            worst.1,
            100.0 * held
        );
    }
}

impl Hooks for Compare {
    fn add_elements(
        &mut self,
        tissue: &Tissue,
        state: &[f64],
        model: &mut Model,
    ) -> Result<(), HookError> {
        let Some((step, targets, old)) = self.pending.take() else {
            return Ok(());
        };
        let diff = old.diff(&tissue.topology);
        if diff.is_empty() {
            // an ablation's rebuild, not a remodelling
            return Ok(());
        }
        let saved = model.save_state();
        let mut map = |scope| {
            let report = EquilibriumMap::new()
                .map_in(
                    &tissue.sets,
                    model,
                    state,
                    &targets,
                    self.networks,
                    self.variant,
                    scope,
                    &changed_nodes(&diff),
                )
                .map_err(|e| HookError::from(e.to_string()))?;
            model
                .restore_state(&saved)
                .map_err(|e| HookError::from(e.to_string()))?;
            Ok::<_, HookError>(report)
        };
        let global = map(MapScope::Global)?;
        let local = map(self.scope)?;
        self.pairs.push(Pair {
            step,
            global,
            local,
        });
        Ok(())
    }

    fn after_step(
        &mut self,
        step: usize,
        tissue: &Tissue,
        system: &System,
        state: &[f64],
    ) -> ControlFlow<()> {
        // the targets of the committed step, as the run records them: a
        // copy of its model, committed
        let mut copy = Tissue::with_topology(
            tissue.nodes.clone(),
            tissue.topology.clone(),
            tissue.spec.clone(),
            tissue.area0.clone(),
        )
        .unwrap();
        let mut model = copy.build_model_at(state).unwrap();
        model.restore_state(&system.model().save_state()).unwrap();
        model.commit(state);
        self.pending = Some((
            step,
            MapTargets::record(&copy, &model, state),
            tissue.topology.clone(),
        ));
        match self.last_step {
            Some(last) if step >= last => ControlFlow::Break(()),
            _ => ControlFlow::Continue(()),
        }
    }
}

impl Hooks<Tissue<3>> for Compare {}
impl Hooks<monolayer::aggregate::Aggregate> for Compare {}

fn remodel(networks: MapNetworks, variant: MapVariant) -> Option<Remodel> {
    Some(Remodel {
        policy: RestPolicy::Refresh,
        map: Some((networks, variant)),
        scope: MapScope::Global,
    })
}

/// S5 remodelled (`s5-remodel`, `s5-split`) on a 31 × 31 grid: 900 cells.
fn s5_at_1000(networks: MapNetworks) -> Compare {
    let mut scene = Stretch {
        remodel: remodel(networks, MapVariant::Consistent),
        ..Stretch::s5(1.0, 0.1, 0.0)
    };
    scene.grid = 31;
    let mut compare = Compare::new(networks, MapVariant::Consistent);
    run_stretch_with_hooks(&scene, &mut compare, &mut ()).unwrap();
    compare
}

#[test]
fn s5_full_local_map_matches_the_global_one() {
    s5_at_1000(MapNetworks::Full).check("s5-remodel, 900 cells", 20);
}

#[test]
fn s5_split_local_map_matches_the_global_one() {
    s5_at_1000(MapNetworks::Split).check("s5-split, 900 cells", 20);
}

/// S7 (`s7`: split, regularised) on a 31 × 31 grid: 900 cells, through
/// the ablation (step 50) and the ring's contraction (step 62) to step 76
/// (the whole run takes 36 s on a loaded machine).
#[test]
fn s7_local_map_matches_the_global_one() {
    let variant = MapVariant::Regularised(Regularisation::WOUND);
    let scene = WoundHealing::s7(31, 5, remodel(MapNetworks::Split, variant));
    let mut compare = Compare::new(MapNetworks::Split, variant);
    compare.last_step = Some(76);
    run_wound_with_hooks(&scene, &mut compare, &mut ()).unwrap();
    compare.check("s7, 900 cells", 10);
}

/// The scene-file keys: `remodel.map_scope = "local"` with its rings runs
/// the local map through the pipeline (S5 remodelled at 81 cells: every
/// remodelled step's map error at most 1e-8, some bars held); a misplaced
/// or out-of-range key is an error naming it.
#[test]
fn the_scene_file_runs_the_local_map() {
    use monolayer::run::builtin_with;
    use monolayer::scene_file::Override;
    use monolayer::scenes::Scene;
    let set = |args: &[&str]| {
        let overrides: Vec<Override> = args.iter().map(|a| Override::parse(a).unwrap()).collect();
        builtin_with("s5-remodel", &overrides)
    };
    let Ok(Scene::Stretch(scene)) = set(&["remodel.map_scope=local", "remodel.map_rings=3"]) else {
        panic!("s5-remodel with a local map");
    };
    assert_eq!(
        scene.remodel.as_ref().map(|r| r.scope),
        Some(MapScope::Local { rings: 3 })
    );
    let run = monolayer::scenes::stretch::run_stretch(&scene).unwrap();
    let maps: Vec<&MapReport> = run.steps.iter().filter_map(|s| s.map.as_ref()).collect();
    assert!(maps.len() >= 5, "{} maps", maps.len());
    for m in &maps {
        assert!(m.error_after <= 1e-8, "{m:?}");
    }
    assert!(maps.iter().any(|m| m.held > 0), "no bar held");
    // the default scope is global, the default rings MapScope::DEFAULT_RINGS
    let Ok(Scene::Stretch(plain)) = set(&["remodel.map_scope=local"]) else {
        panic!("s5-remodel with a local map");
    };
    assert_eq!(plain.remodel.unwrap().scope, MapScope::LOCAL);
    for (args, key) in [
        (&["remodel.map_rings=2"][..], "map_rings"),
        (
            &["remodel.map_scope=local", "remodel.map_rings=0"][..],
            "map_rings",
        ),
        (&["remodel.map_scope=nearby"][..], "map_scope"),
        (
            &["remodel.map_scope=local", "remodel.map=none"][..],
            "map_scope",
        ),
    ] {
        let e = set(args).map(|_| ()).unwrap_err().to_string();
        assert!(e.contains(key), "{args:?}: {e}");
    }
}
