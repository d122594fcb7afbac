//! Wound protocols from a scene file (issue 40, item 4): the ablated cells
//! by id, by a polygon, as several wounds, and the ring factor as a
//! function of time — each checked on the cells it ablates and on the
//! series it gives.

use monolayer::pipeline::Hooks;
use monolayer::run::builtin_with;
use monolayer::scene_file::{Override, parse_with};
use monolayer::scenes::Scene;
use monolayer::scenes::wound::{
    Changes, RingSchedule, WoundControl, WoundHealing, WoundRegion, WoundRun, run_wound,
    run_wound_with_hooks,
};

fn sets(args: &[&str]) -> Vec<Override> {
    args.iter().map(|s| Override::parse(s).unwrap()).collect()
}

/// Built-in scene `name` with `args` as `--set`s, a wound scene.
fn wound(name: &str, args: &[&str]) -> WoundHealing {
    match builtin_with(name, &sets(args)) {
        Ok(Scene::Wound(w)) => w,
        Ok(_) => panic!("{name} is a wound scene"),
        Err(e) => panic!("{name} {args:?}: {e}"),
    }
}

/// The error of reading s7 with `args` as `--set`s.
fn error(args: &[&str]) -> String {
    match builtin_with("s7", &sets(args)) {
        Ok(_) => panic!("{args:?} reads"),
        Err(e) => e.to_string(),
    }
}

fn run(scene: &WoundHealing) -> WoundRun {
    run_wound(scene, &mut |_, _, _, _| {}).unwrap_or_else(|e| panic!("S7: {e}"))
}

/// S7 shortened: 20 steps of contraction, the ring after 3 more, 6 of
/// healing (29 steps).
const SHORT: [&str; 3] = [
    "wound.contract_steps=20",
    "wound.ring_delay=3",
    "wound.heal_steps=6",
];

/// The cell whose node starts at grid point `(i, j)` of S7's 10 × 10
/// grid (11 nodes a row, perturbed by at most 0.1 in each coordinate).
fn cell_at(run: &WoundRun, i: usize, j: usize) -> u32 {
    let id = (j * 11 + i) as u32;
    let p = run.tissue.nodes[id as usize];
    assert!(
        (p[0] - i as f64).abs() <= 0.1 && (p[1] - j as f64).abs() <= 0.1,
        "node {id} starts at {p:?}, not near ({i}, {j})"
    );
    id
}

fn sorted(mut ids: Vec<u32>) -> Vec<u32> {
    ids.sort_unstable();
    ids
}

/// A polygon around the grid points (4..=5, 4..=6) of S7 (remodelled)
/// ablates exactly those six cells, and the run goes through its 29
/// steps with the wound open after the ablation (`r_A` finite and > 0).
#[test]
fn a_polygon_wound_ablates_the_cells_inside_it() {
    let polygon = "wound.polygon=[[3.5, 3.5], [5.5, 3.5], [5.5, 6.5], [3.5, 6.5]]";
    let scene = wound("s7", &[&SHORT[..], &[polygon]].concat());
    let Some(WoundRegion::Polygon(corners)) = &scene.region else {
        panic!("{:?}", scene.region)
    };
    assert_eq!(corners.len(), 4);
    let run = run(&scene);
    assert_eq!(run.steps.len(), 29);
    let mut expected = Vec::new();
    for j in 4..=6 {
        for i in 4..=5 {
            expected.push(cell_at(&run, i, j));
        }
    }
    assert_eq!(sorted(run.ablated.clone()), sorted(expected));
    assert_eq!(run.ablated, vec![48, 49, 59, 60, 70, 71]);
    let last = run.steps.last().unwrap();
    assert!(
        last.wound_ratio.is_finite() && last.wound_ratio > 0.0,
        "{last:?}"
    );
}

/// Two wounds: discs of 5 cells at (3, 3) and of 1 cell at (7, 6)
/// ablate the cell at (3, 3) with its four neighbours (neighbours lie
/// within 1.11 of the centre, diagonal cells beyond 1.27) and the cell at
/// (7, 6); the wound area is theirs, and the run goes through.
#[test]
fn two_wounds_ablate_both_discs() {
    let scene = wound(
        "s7",
        &[&SHORT[..], &["wound.discs=[[3, 3, 5], [7, 6, 1]]"]].concat(),
    );
    let run = run(&scene);
    assert_eq!(run.steps.len(), 29);
    let first: Vec<u32> = [(3, 3), (2, 3), (4, 3), (3, 2), (3, 4)]
        .iter()
        .map(|&(i, j)| cell_at(&run, i, j))
        .collect();
    assert_eq!(sorted(run.ablated[..5].to_vec()), sorted(first));
    assert_eq!(run.ablated[0], 36, "the first disc's nearest cell");
    assert_eq!(run.ablated[5], cell_at(&run, 7, 6));
    assert_eq!(sorted(run.ablated.clone()), vec![25, 35, 36, 37, 47, 73]);
    // six cells of area ≈ 1 open at the ablation (measured 1.158 of their
    // area before the step)
    let ablation = &run.steps[20];
    assert_eq!((ablation.step, ablation.phase), (21, 1));
    assert!((1.0..1.5).contains(&ablation.wound_ratio), "{ablation:?}");
    assert!(
        (3.0..9.0).contains(&ablation.wound_area),
        "{}",
        ablation.wound_area
    );
}

/// Cells by id: exactly those ablated, in the order listed.
#[test]
fn cells_by_id_are_those_ablated() {
    let scene = wound(
        "s7-fixed",
        &[&SHORT[..], &["wound.cells=[60, 12, 13]"]].concat(),
    );
    assert_eq!(scene.region, Some(WoundRegion::Cells(vec![60, 12, 13])));
    assert!(scene.ablated_cells == 0 && scene.centre.is_none());
    let mut protocol = monolayer::scenes::wound::WoundProtocol::new(&scene);
    let sim = monolayer::pipeline::prepare(&mut protocol, &mut ()).unwrap();
    assert_eq!(protocol.ablated(), &[60, 12, 13]);
    assert_eq!(sim.tissue.nodes.len(), 121);
}

/// Selectors exclude each other in a file (the error names both keys and
/// the next step); a `--set` of one replaces the file's other; empty,
/// impossible and out-of-tissue selections are errors naming the key.
#[test]
fn bad_selections_are_errors_naming_the_keys() {
    let text = monolayer::run::template("s7").unwrap().unwrap();
    let both = text.replace("ablated_cells = 5", "ablated_cells = 5\ncells = [60]");
    let e = parse_with(&both, "t.toml", &[]).unwrap_err().to_string();
    assert!(
        e.contains("wound.ablated_cells and wound.cells both choose the ablated cells")
            && e.contains("keep one of"),
        "{e}"
    );
    let e = parse_with(
        &text,
        "t.toml",
        &sets(&["wound.cells=[60]", "wound.polygon=[[0,0],[1,0],[1,1]]"]),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("wound.cells and wound.polygon both choose"),
        "{e}"
    );
    let none = text.replace("ablated_cells = 5", "");
    let e = parse_with(&none, "t.toml", &[]).unwrap_err().to_string();
    assert!(
        e.contains("no ablated cells chosen: give one of wound.ablated_cells"),
        "{e}"
    );
    for (args, expected) in [
        (&["wound.cells=[]"][..], "`wound.cells`: no cell id"),
        (&["wound.cells=[-3]"], "-3 is not a cell id"),
        (&["wound.cells=[4, 4]"], "cell 4 is listed twice"),
        (&["wound.polygon=[[0, 0], [1, 1]]"], "2 corners"),
        (&["wound.polygon=[[0, 0], [1, 1], [2]]"], "wound.polygon"),
        (&["wound.discs=[[3, 3, 0]]"], "disc 0 ablates 0 cells"),
        (&["wound.discs=[[3, 3, 1.5]]"], "disc 0 ablates 1.5 cells"),
        (&["wound.ring_schedule=[[2, 1], [1, 5]]"], "before point 0"),
        (
            &["wound.ring_schedule=[[0, 1], [1, -5]]"],
            "point 1 is [1, -5]",
        ),
    ] {
        let e = error(args);
        assert!(e.contains(expected), "{args:?}: {e}");
    }
    let both = text.replace(
        "ring_factor = 5.0",
        "ring_factor = 5.0\nring_schedule = [[0, 1]]",
    );
    let e = parse_with(&both, "t.toml", &[]).unwrap_err().to_string();
    assert!(
        e.contains("wound.ring_factor and wound.ring_schedule both give"),
        "{e}"
    );
    // errors of the tissue: before any step
    let prepare = |args: &[&str]| {
        let scene = wound("s7", args);
        let mut protocol = monolayer::scenes::wound::WoundProtocol::new(&scene);
        match monolayer::pipeline::prepare(&mut protocol, &mut ()) {
            Ok(_) => panic!("{args:?} prepares"),
            Err(e) => e.to_string(),
        }
    };
    let e = prepare(&["wound.cells=[5]"]);
    assert!(
        e.contains("5 is a node on the boundary") && e.contains("81 cells"),
        "{e}"
    );
    assert!(prepare(&["wound.cells=[500]"]).contains("500 is not a node"));
    let far = prepare(&["wound.polygon=[[20, 20], [21, 20], [21, 21]]"]);
    assert!(
        far.contains("no cell's node lies inside the polygon"),
        "{far}"
    );
    let all = prepare(&["wound.polygon=[[-1, -1], [11, -1], [11, 11], [-1, 11]]"]);
    assert!(
        all.contains("81 cells selected, the tissue has 81"),
        "{all}"
    );
    let overlap = prepare(&["wound.discs=[[3, 3, 5], [4, 3, 2]]"]);
    assert!(
        overlap.contains("discs 0 and 1 both take cell"),
        "{overlap}"
    );
}

/// The ring schedule written out (`[[0, 1], [T, 1], [T, 5]]`, T = 3.1 the
/// end of step 62) gives s7's series bit for bit; with a schedule every
/// template reads back as the scene.
#[test]
fn the_source_ring_step_as_a_schedule_is_s7_bit_for_bit() {
    let plain = wound("s7-fixed", &SHORT);
    // T: the end of step 20 + 3
    let t = monolayer::output::step_time(23, plain.spec.dt);
    assert_eq!(plain.schedule(), RingSchedule::step(t, 5.0));
    let schedule = format!("wound.ring_schedule=[[0, 1], [{t:?}, 1], [{t:?}, 5]]");
    let explicit = wound("s7-fixed", &[&SHORT[..], &[schedule.as_str()]].concat());
    assert_eq!(explicit.ring_schedule, Some(RingSchedule::step(t, 5.0)));
    let text = monolayer::scene_file::template(&Scene::Wound(explicit.clone()), "t").unwrap();
    assert!(
        text.contains("ring_schedule = [[0.0, 1.0], [1.15, 1.0], [1.15, 5.0]]"),
        "{text}"
    );
    assert!(!text.contains("ring_factor ="), "{text}");
    assert_eq!(
        monolayer::scene_file::parse(&text, "t").unwrap(),
        Scene::Wound(explicit.clone())
    );
    let (a, b) = (run(&plain), run(&explicit));
    assert_eq!(a.steps.len(), 29);
    for (x, y) in a.steps.iter().zip(&b.steps) {
        assert_eq!(format!("{x:?}"), format!("{y:?}"), "step {}", x.step);
    }
    // the ring is boosted at step 24, not before
    let ring: Vec<f64> = a.steps[21..26].iter().map(|s| s.ring_tension).collect();
    assert!(ring[3] > 1.5 * ring[1], "{ring:?}");
}

/// A linear ramp of the ring factor from 1 at the ring phase's start to 5
/// at the end of the run: the mean ring tension rises at every step of the
/// ring phase (S7 fixed topology, 40 healing steps: measured 2.951 →
/// 11.31, the wound closing to `r_A` = 0.102).
#[test]
fn a_linear_ring_ramp_raises_the_ring_tension_monotonically() {
    let ramp = "wound.ring_schedule=[[3.1, 1], [5.1, 5]]";
    let scene = wound("s7-fixed", &[ramp]);
    assert_eq!(scene.steps(), 102);
    let run = run(&scene);
    let ring: Vec<f64> = run
        .steps
        .iter()
        .filter(|s| s.phase == 2)
        .map(|s| s.ring_tension)
        .collect();
    assert_eq!(ring.len(), 40);
    eprintln!(
        "ring tension through the ramp: {:.4} → {:.4}; final r_A {:.4}",
        ring[0], ring[39], run.steps[101].wound_ratio
    );
    for (k, w) in ring.windows(2).enumerate() {
        assert!(w[1] > w[0], "ring step {k}: {} → {}", w[0], w[1]);
    }
    assert!(ring[39] > 2.0 * ring[0], "{} → {}", ring[0], ring[39]);
}

/// Hooks that steer a wound run through its [`WoundControl`]: after step
/// `at`, `changes` for the steps after it.
struct SteerAt {
    control: WoundControl,
    at: usize,
    changes: Changes,
    rows_seen: Vec<usize>,
}

impl Hooks for SteerAt {
    fn after_step(
        &mut self,
        step: usize,
        _: &monolayer::tissue::Tissue,
        _: &monolayer::system::System,
        _: &[f64],
    ) -> std::ops::ControlFlow<()> {
        // the protocol has left the step's row for the hook
        self.rows_seen
            .extend(self.control.row().map(|r| r.step).filter(|&s| s == step));
        if step == self.at {
            self.control.change(self.changes.clone());
        }
        std::ops::ControlFlow::Continue(())
    }
}

fn steered(scene: &WoundHealing, at: usize, changes: Changes) -> (WoundRun, Vec<usize>) {
    let control = WoundControl::new();
    let scene = WoundHealing {
        control: Some(control.clone()),
        ..scene.clone()
    };
    let mut hooks = SteerAt {
        control,
        at,
        changes,
        rows_seen: Vec::new(),
    };
    let run = run_wound_with_hooks(&scene, &mut hooks, &mut ()).unwrap();
    (run, hooks.rows_seen)
}

/// Steering through the pipeline's hooks: the ring factor 5 set after step
/// 23 reproduces s7's own step (ring phase from step 24) bit for bit; a
/// branch stiffness set after step 10 leaves steps 1–10 bitwise alone and
/// changes step 11's energies (nodal k 0.1 → 0.3: E_nodal 1.272 → 3.541 at step
/// 11, measured); the hook sees every step's row.
#[test]
fn a_steering_hook_changes_the_next_steps() {
    let plain = run(&wound("s7", &SHORT));
    let ring = Changes {
        ring_factor: Some(5.0),
        ..Changes::default()
    };
    let (same, rows) = steered(&wound("s7", &SHORT), 23, ring);
    assert_eq!(rows, (1..=29).collect::<Vec<_>>());
    assert_eq!(plain.steps.len(), 29);
    for (x, y) in plain.steps.iter().zip(&same.steps) {
        assert_eq!(format!("{x:?}"), format!("{y:?}"), "step {}", x.step);
    }
    let stiffer = Changes {
        nodal_k: vec![(0, 0.3)],
        ..Changes::default()
    };
    let (other, _) = steered(&wound("s7", &SHORT), 10, stiffer);
    for (x, y) in plain.steps[..10].iter().zip(&other.steps) {
        assert_eq!(format!("{x:?}"), format!("{y:?}"), "step {}", x.step);
    }
    let (a, b) = (
        plain.steps[10].energies.nodal,
        other.steps[10].energies.nodal,
    );
    eprintln!("E_nodal at step 11: {a:.4e} → {b:.4e}");
    assert!(b > 1.5 * a, "{a} → {b}");
    // a change the scene cannot make is an error naming the key
    let bad = Changes {
        vertex_k: vec![(3, 1.0)],
        ..Changes::default()
    };
    let control = WoundControl::new();
    let scene = WoundHealing {
        control: Some(control.clone()),
        ..wound("s7", &SHORT)
    };
    let mut hooks = SteerAt {
        control,
        at: 2,
        changes: bad,
        rows_seen: Vec::new(),
    };
    let e = run_wound_with_hooks(&scene, &mut hooks, &mut ())
        .err()
        .unwrap();
    assert!(
        e.to_string().contains("tissue.vertex") && e.to_string().contains("branch 3 of 1"),
        "{e}"
    );
}

/// A free boundary (`wound.clamped_rows = 0`): no outer node clamped, the
/// three rigid modes held by a statically determinate support (the node of
/// least x in x and y, that of largest x in y). The internal forces are
/// self-equilibrated, so the support carries only round-off, and the
/// contracting tissue's outline moves inward.
#[test]
fn a_free_boundary_holds_only_the_rigid_modes() {
    let scene = wound(
        "s7-fixed",
        &[&SHORT[..], &["wound.clamped_rows=0"]].concat(),
    );
    assert_eq!(scene.clamped_rows, 0);
    let mut reactions = Vec::new();
    let run = run_wound(&scene, &mut |t: &monolayer::tissue::Tissue,
                                      sys: &monolayer::system::System,
                                      u: &[f64],
                                      _: &_| {
        let r: Vec<f64> = sys.reactions(u).iter().map(|(_, f)| f).collect();
        reactions.push((
            r.len(),
            r.iter().fold(0.0f64, |m, f| m.max(f.abs())),
            t.node_position(u, 120),
        ));
    })
    .unwrap_or_else(|e| panic!("free boundary: {e}"));
    assert_eq!(run.steps.len(), 29);
    let worst = reactions.iter().map(|r| r.1).fold(0.0, f64::max);
    eprintln!(
        "free boundary: largest support reaction {worst:.2e}; final r_A {:.4}",
        run.steps[28].wound_ratio
    );
    assert!(reactions.iter().all(|r| r.0 == 3), "3 supported DOFs");
    assert!(worst < 1e-8, "the support carries {worst}");
    // the corner node 120 (10, 10) moves inward as the tissue contracts
    let start = run.tissue.nodes[120];
    let end = reactions.last().unwrap().2;
    assert!(
        end[0] < start[0] - 0.05 && end[1] < start[1] - 0.05,
        "{start:?} → {end:?}"
    );
}
