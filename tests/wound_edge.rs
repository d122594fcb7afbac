//! The wound edge mapped (issue #38, item 3; the source's §6.1, Fig. 6.1):
//! after a topology change at the wound edge, every new relaxed wound-edge
//! vertex lies on the outline the wound had before the change, and the
//! outline's length changes across the change by no more than the steps
//! around it move it — both for the changes from unfolded states: from a
//! folded one (an inverted nodal triangle or a cell of area ≤ 0, which
//! item 2 of the issue removes) the outline crosses itself, bounds no
//! wound, and the new vertices start at the barycentre. Measured on S7 remodelled (`monolayer run s7`) and
//! its full-map variant, from inside the pipeline: the outline of the
//! state every remodelling starts from ([`Hooks::before_remodel`]: a
//! step's end, or an event inside it) against the tissue the remodelling
//! hands back ([`Hooks::add_elements`], before the next solve). Measured
//! with the events inside the step: the largest jump over the motion
//! around it is 0.684 in s7 (0.763 with the new vertices at the
//! barycentre); s7-full has no change from an unfolded state.

use monolayer::model::Model;
use monolayer::pipeline::{HookError, Hooks, StepObserver};
use monolayer::run::builtin;
use monolayer::scenes::Scene;
use monolayer::scenes::wound::{WoundStep, run_wound_with_hooks};
use monolayer::system::System;
use monolayer::tissue::{Tissue, WoundOutline, XI_MARGIN};
use std::cell::RefCell;
use std::collections::HashSet;

/// One remodelling that created wound-edge vertices.
#[derive(Debug)]
struct Change {
    /// The step it followed.
    step: usize,
    /// New relaxed wound-edge vertices.
    new_vertices: usize,
    /// Whether the state before it was folded (an inverted nodal triangle
    /// or a cell of area ≤ 0): then the new vertices start at the
    /// barycentre (the outline crosses itself and bounds no wound).
    folded: bool,
    /// Of the new vertices: on the previous outline (to 1e-12 of the mean
    /// edge length), and clamped onto the admissible region's boundary
    /// (smallest barycentric coordinate the ξ bound's margin) because the
    /// outline misses it.
    on_outline: usize,
    clamped: usize,
    /// The largest distance of one from the previous outline, relative to
    /// the mean nodal edge length, and that of a vertex neither on the
    /// outline nor clamped (0 when none).
    max_distance: f64,
    max_unexplained: f64,
    /// The outline's length before the change, after it, and after it with
    /// the new vertices at their barycentres (the source's reset).
    length_before: f64,
    length_after: f64,
    length_barycentre: f64,
}

#[derive(Default)]
struct Record {
    /// The outline of the last converged step, whether it was folded, and
    /// its relaxed triangles.
    outline: Option<WoundOutline>,
    folded: bool,
    relaxed: HashSet<[u32; 3]>,
    /// Per step (index step − 1): the outline's length converged, and at
    /// the start of the next step (after the remodelling, if any).
    converged: Vec<f64>,
    start: Vec<f64>,
    changes: Vec<Change>,
}

fn sorted(mut t: [u32; 3]) -> [u32; 3] {
    t.sort_unstable();
    t
}

fn relaxed_triangles(tissue: &Tissue) -> HashSet<[u32; 3]> {
    tissue
        .topology
        .triangles()
        .iter()
        .zip(&tissue.xi_dof)
        .filter(|(_, d)| d.is_some())
        .map(|(t, _)| sorted(*t))
        .collect()
}

struct Observer<'a>(&'a RefCell<Record>);
struct Hook<'a>(&'a RefCell<Record>);

impl StepObserver<WoundStep> for Observer<'_> {
    fn converged(&mut self, tissue: &Tissue, _: &System, state: &[f64], _: &WoundStep) {
        let mut r = self.0.borrow_mut();
        let outline = tissue.wound_outline(state);
        let length = outline.as_ref().map_or(0.0, WoundOutline::length);
        r.converged.push(length);
        r.start.push(length);
        r.outline = outline;
        r.folded = tissue.inverted_triangles(state).unwrap_or(0)
            + tissue.nonpositive_cells(state).unwrap_or(0)
            > 0;
        r.relaxed = relaxed_triangles(tissue);
    }
}

impl Hooks for Hook<'_> {
    /// The state a remodelling starts from (a step's end, or an event
    /// inside it): the outline the new vertices must lie on.
    fn before_remodel(&mut self, tissue: &Tissue, state: &[f64]) {
        let mut r = self.0.borrow_mut();
        if r.outline.is_none() {
            // before the ablation: no wound
            return;
        }
        r.outline = tissue.wound_outline(state);
        r.folded = tissue.inverted_triangles(state).unwrap_or(0)
            + tissue.nonpositive_cells(state).unwrap_or(0)
            > 0;
        r.relaxed = relaxed_triangles(tissue);
    }

    fn add_elements(
        &mut self,
        tissue: &Tissue,
        state: &[f64],
        _: &mut Model,
    ) -> Result<(), HookError> {
        let mut r = self.0.borrow_mut();
        // the start and the ablation: no outline before
        let Some(before) = r.outline.take() else {
            return Ok(());
        };
        let step = r.converged.len();
        let scale = tissue.mean_edge_length(state);
        let mut barycentre = state.to_vec();
        let (mut new_vertices, mut on_outline, mut clamped) = (0, 0, 0);
        let (mut max_distance, mut max_unexplained) = (0.0_f64, 0.0_f64);
        for (t, tri) in tissue.topology.triangles().iter().enumerate() {
            let Some(d) = tissue.xi_dof[t] else { continue };
            if r.relaxed.contains(&sorted(*tri)) || !tissue.is_wound_edge_vertex(t) {
                continue;
            }
            let y = tissue.vertex_position(state, t);
            let off = before.distance(y) / scale;
            let smallest = state[d]
                .min(state[d + 1])
                .min(1.0 - state[d] - state[d + 1]);
            if off <= 1e-12 {
                on_outline += 1;
            } else if (smallest - XI_MARGIN).abs() < 1e-9 {
                clamped += 1;
            } else {
                max_unexplained = max_unexplained.max(off);
            }
            max_distance = max_distance.max(off);
            new_vertices += 1;
            barycentre[d] = 1.0 / 3.0;
            barycentre[d + 1] = 1.0 / 3.0;
        }
        let length = |u: &[f64]| tissue.wound_outline(u).map_or(0.0, |o| o.length());
        let length_after = length(state);
        if let Some(last) = r.start.last_mut() {
            *last = length_after;
        }
        let folded = r.folded;
        if new_vertices > 0 {
            r.changes.push(Change {
                step,
                new_vertices,
                folded,
                on_outline,
                clamped,
                max_distance,
                max_unexplained,
                length_before: before.length(),
                length_after,
                length_barycentre: length(&barycentre),
            });
        }
        Ok(())
    }
}

/// Runs the built-in scene `name` recording the outline at every step.
fn record(name: &str) -> Record {
    let Some(Scene::Wound(scene)) = builtin(name) else {
        panic!("{name} is a wound scene")
    };
    assert!(scene.remodel.is_some(), "{name} is remodelled");

    let record = RefCell::new(Record::default());
    let run = run_wound_with_hooks(&scene, &mut Hook(&record), &mut Observer(&record))
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(run.steps.len(), scene.steps());
    let r = record.into_inner();
    assert_eq!(r.converged.len(), scene.steps());
    r
}

/// Every new relaxed wound-edge vertex after a change from an unfolded
/// state lies on the previous outline to 1e-12 of the mean edge length,
/// or — where the outline misses its triangle's admissible region (every
/// barycentric coordinate ≥ the ξ bound's margin) — is clamped onto that
/// region's boundary, at most 0.1 edge lengths off the outline. The
/// outline is the one at the state each remodelling starts from
/// ([`Hooks::before_remodel`]: a step's end or an event inside it). Three
/// remodellings with new wound-edge vertices start from a folded state in
/// s7 (12 vertices) and one in s7-full (2): their paths jump to a folded
/// end past a limit point of the old topology, and the fold is undone
/// from the folded end with the new vertices at the barycentre. Measured
/// with the events inside the step: s7 4 changes from unfolded states (7
/// vertices on the outline, 1 clamped, up to 0.065 off), s7-full none; once per step (before the events inside the step)
/// s7 had 4 changes from unfolded states (5 on the outline, 4 clamped, up
/// to 0.077 off) and 14 from folded ones, which start their vertices at
/// the barycentre.
#[test]
fn new_wound_edge_vertices_lie_on_the_previous_outline() {
    for name in ["s7", "s7-full"] {
        let r = record(name);
        let (unfolded, folded): (Vec<&Change>, Vec<&Change>) =
            r.changes.iter().partition(|c| !c.folded);
        let sum = |f: fn(&Change) -> usize| unfolded.iter().map(|c| f(c)).sum::<usize>();
        let (on, clamped) = (sum(|c| c.on_outline), sum(|c| c.clamped));
        let worst = unfolded.iter().map(|c| c.max_distance).fold(0.0, f64::max);
        eprintln!(
            "{name}: {} changes with new wound-edge vertices from unfolded states ({on} on the \
             previous outline, {clamped} clamped, up to {worst:.3} edge lengths off), {} from \
             folded states ({} vertices at the barycentre)",
            unfolded.len(),
            folded.len(),
            folded.iter().map(|c| c.new_vertices).sum::<usize>(),
        );
        // (measured: s7 4 changes from unfolded states, s7-full none)
        let (least_unfolded, most_folded) = if name == "s7" { (2, 3) } else { (0, 1) };
        assert!(
            unfolded.len() >= least_unfolded && on >= least_unfolded,
            "{name}: {unfolded:?}"
        );
        // a path that folds before its topology changes (a snap past a
        // limit point of the old topology) is undone from its folded end
        // (src/pipeline/events.rs), the new vertices at the barycentre
        assert!(
            folded.len() <= most_folded && folded.iter().all(|c| c.new_vertices <= 6),
            "{name}: remodelled from folded states: {folded:?}"
        );
        for c in &unfolded {
            assert_eq!(c.on_outline + c.clamped, c.new_vertices, "{name}: {c:?}");
            assert!(
                c.max_unexplained == 0.0 && c.max_distance <= 0.1,
                "{name}: {c:?}"
            );
        }
        // the barycentre reset would leave the outline: the test can fail
        let moved = unfolded
            .iter()
            .filter(|c| (c.length_barycentre - c.length_after).abs() > 1e-3 * c.length_before)
            .count();
        assert!(
            moved * 2 >= unfolded.len(),
            "{name}: {moved} of {}",
            unfolded.len()
        );
    }
}

/// The outline's length across a change from an unfolded state jumps by
/// less than the motion of the steps around it: for a remodelling with
/// new wound-edge vertices after step n, |L(n, after) − L(n, before)| ≤
/// max(motion of step n, motion of step n + 1), the motion of a step
/// being the change of L over its solve. Printed for every change with
/// the barycentre reset's jump beside it.
#[test]
fn the_outline_length_is_continuous_across_changes() {
    for name in ["s7", "s7-full"] {
        let r = record(name);
        let motion = |n: usize| {
            // step n (1-based) moves the outline from the start it was
            // given (after step n − 1's remodelling) to its converged one
            (n >= 2 && n <= r.converged.len()).then(|| (r.converged[n - 1] - r.start[n - 2]).abs())
        };
        let (mut worst, mut worst_barycentre) = (0.0_f64, 0.0_f64);
        for c in r.changes.iter().filter(|c| !c.folded) {
            let around = [motion(c.step), motion(c.step + 1)]
                .into_iter()
                .flatten()
                .fold(0.0, f64::max);
            let jump = (c.length_after - c.length_before).abs();
            let jump_barycentre = (c.length_barycentre - c.length_before).abs();
            eprintln!(
                "{name} after step {}: outline length {:.4}, jump {jump:.3e} (barycentre reset \
                 {jump_barycentre:.3e}), the steps around {around:.3e}",
                c.step, c.length_before
            );
            worst = worst.max(jump / around);
            worst_barycentre = worst_barycentre.max(jump_barycentre / around);
            assert!(jump <= around, "{name}: {c:?}, the steps around {around}");
        }
        eprintln!(
            "{name}: largest jump / motion around {worst:.3} (barycentre reset: {worst_barycentre:.3})"
        );
    }
}
