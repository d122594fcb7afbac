//! Scene files: the examples equal the built-in scenes and run, and every
//! malformed file fails with its key and line (never a panic).

use monolayer::pipeline::Remodel;
use monolayer::remodel::{MapNetworks, MapVariant, RestPolicy};
use monolayer::scene_file::{SceneFileError, load, load_scene, parse_scene};
use monolayer::scenes::Scene;
use monolayer::scenes::stretch::{Stretch, run_stretch};
use monolayer::scenes::wound::run_wound;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn example(name: &str) -> Stretch {
    let path = root().join("examples/scenes").join(name);
    load_scene(&path).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn examples_equal_the_built_in_scenes() {
    assert_eq!(example("s5.toml"), Stretch::s5(1.0, 0.1, 5.0));
    assert_eq!(
        example("s5-remodel.toml"),
        Stretch {
            remodel: Some(Remodel {
                policy: RestPolicy::Refresh,
                map: Some((MapNetworks::Full, MapVariant::Consistent)),
                scope: Default::default(),
            }),
            ..Stretch::s5(1.0, 0.1, 0.0)
        }
    );
    assert_eq!(example("s6.toml"), Stretch::s6(0.5, Some(1e-4)));
    assert_eq!(example("s8.toml"), Stretch::s8_hybrid(240));
    assert_eq!(example("relax.toml"), Stretch::held_active(0.5, 0.0, 30));
    for name in ["s7", "s7-fixed", "s1", "s2", "s4", "s5-cylinder"] {
        let path = root().join(format!("examples/scenes/{name}.toml"));
        let file = load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(Some(file), monolayer::run::builtin(name), "{name}");
    }
    // a wound file where a stretch scene is expected names its table
    let e = load_scene(&root().join("examples/scenes/s7.toml")).unwrap_err();
    assert_eq!(e.key(), Some("wound"), "{e}");
}

fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_example_runs_a_short_version() {
    let files = toml_files(&root().join("examples/scenes"));
    assert!(files.len() >= 5, "{files:?}");
    for path in files {
        let mut scene = match load(&path).unwrap_or_else(|e| panic!("{e}")) {
            Scene::Stretch(s) if !s.surface.is_plane() => {
                let mut s = s;
                // the first 3 steps of the ramp, 3 of the hold
                s.stretch *= s.steps.min(3) as f64 / s.steps as f64;
                s.steps = s.steps.min(3);
                s.hold_steps = s.hold_steps.min(3);
                let run = monolayer::scenes::stretch::run_surface_stretch(&s)
                    .unwrap_or_else(|err| panic!("{}: {err}", path.display()));
                assert_eq!(
                    run.steps.len(),
                    s.steps + s.hold_steps,
                    "{}",
                    path.display()
                );
                assert!(run.steps.iter().all(|s| s.reaction > 0.0));
                continue;
            }
            Scene::Stretch(s) => s,
            Scene::Aggregate(mut a) => {
                a.steps = a.steps.min(3);
                let run = monolayer::scenes::aggregate::run_aggregate(&a)
                    .unwrap_or_else(|err| panic!("{}: {err}", path.display()));
                assert_eq!(run.steps.len(), a.steps, "{}", path.display());
                assert!(run.steps.iter().all(|s| s.displacement > 0.0));
                continue;
            }
            Scene::Extension(mut e) => {
                e.steps = e.steps.min(3);
                let run = monolayer::scenes::extension::run_extension(&e)
                    .unwrap_or_else(|err| panic!("{}: {err}", path.display()));
                assert_eq!(run.len(), e.steps, "{}", path.display());
                assert!(run.iter().all(|s| s.displacement > 0.0));
                continue;
            }
            Scene::Wound(mut w) => {
                // two steps of each phase: contraction, wounded, ring contracting
                (w.contract_steps, w.ring_delay, w.heal_steps) = (2, 2, 2);
                let run = run_wound(&w, &mut |_, _, _, _| {})
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                assert_eq!(run.steps.len(), 6, "{}", path.display());
                let last = run.steps.last().unwrap();
                assert!(last.wound_ratio.is_finite() && last.ring_tension > 0.0);
                continue;
            }
            Scene::Custom(_) => panic!("{}: a scene of a registered kind", path.display()),
        };
        scene.stretch *= scene.steps.min(3) as f64 / scene.steps as f64;
        scene.steps = scene.steps.min(3);
        scene.hold_steps = scene.hold_steps.min(3);
        let run = run_stretch(&scene)
            .unwrap_or_else(|e| panic!("{}: did not converge: {e}", path.display()));
        assert_eq!(
            run.steps.len(),
            scene.steps + scene.hold_steps,
            "{}",
            path.display()
        );
        assert!(
            run.steps.iter().all(|s| s.reaction.is_finite()),
            "{}",
            path.display()
        );
    }
}

/// Each malformed file: the key its error must name and the line.
const MALFORMED: &[(&str, &str, usize)] = &[
    ("unknown-key", "geometry.colour", 6),
    ("wrong-type", "geometry.amplitude", 4),
    ("missing-section", "loading", 1),
    ("missing-key", "loading.steps", 17),
    ("negative-k", "tissue.vertex[0].k", 15),
    ("dt-zero", "tissue.dt", 8),
    ("theta-large", "tissue.theta", 9),
    ("tol-r-one", "tissue.tol_r", 10),
    ("nan-k", "tissue.nodal[0].k", 12),
    ("inf-stretch", "loading.stretch", 18),
    ("unknown-law", "tissue.nodal[0].law", 13),
    ("power-without-n", "tissue.nodal[0].n", 13),
    ("maxwell-with-gamma", "tissue.nodal[0].gamma", 15),
    ("unknown-map", "remodel.map", 22),
    ("unknown-policy", "remodel.policy", 21),
    ("steps-zero", "loading.steps", 19),
    ("grid-zero", "geometry.grid", 3),
    ("syntax-error", "loading", 17),
    ("negative-eta", "tissue.nodal[0].eta", 14),
    ("unknown-relaxed", "tissue.relaxed", 11),
    ("newton-unknown-key", "newton.line_serach", 22),
    ("second-branch-type", "tissue.vertex[1].k", 21),
    ("wound-and-loading", "wound", 16),
    ("wound-ring-factor-negative", "wound.ring_factor", 17),
    ("wound-grid-y", "geometry.grid_y", 4),
    ("wound-unknown-key", "wound.ablate", 14),
    ("flip-hysteresis-large", "tissue.flip_hysteresis", 9),
    ("unknown-area-transfer", "tissue.area_transfer", 9),
    ("force-with-vertex-bars", "force", 15),
    ("regularisation-source-map", "remodel.regularisation", 23),
    ("discrepancy-with-l-curve", "remodel.discrepancy", 24),
    ("discrepancy-one", "remodel.discrepancy", 24),
    ("prior-without-regularisation", "remodel.prior", 24),
    ("no-elements", "tissue", 6),
    ("grid-z-on-stretch", "geometry.grid_z", 6),
    ("tilt-on-plane", "geometry.tilt", 7),
    ("surface-on-wound", "geometry.surface", 6),
    ("hold-steps-too-many", "loading.hold_steps", 14),
];

#[test]
fn malformed_files_name_key_and_line() {
    let dir = root().join("tests/malformed");
    let files = toml_files(&dir);
    assert_eq!(
        files.len(),
        MALFORMED.len(),
        "a malformed file without expectation"
    );
    for &(name, key, line) in MALFORMED {
        let path = dir.join(format!("{name}.toml"));
        let e = load(&path).expect_err(name);
        let message = e.to_string();
        eprintln!("{name}: {message}");
        assert!(matches!(e, SceneFileError::Invalid { .. }), "{message}");
        assert!(message.contains(&path.display().to_string()), "{message}");
        assert!(
            message.contains(&format!("line {line}:")),
            "{name}: {message}"
        );
        assert_eq!(e.line(), Some(line), "{name}: {message}");
        if key.is_empty() {
            assert_eq!(e.key(), None, "{name}: {message}");
        } else {
            assert!(message.contains(&format!("`{key}`")), "{name}: {message}");
            assert_eq!(e.key(), Some(key), "{name}: {message}");
        }
    }
}

#[test]
fn a_missing_file_is_an_io_error() {
    let e = load_scene(Path::new("no/such/scene.toml")).unwrap_err();
    assert!(matches!(e, SceneFileError::Io { .. }), "{e}");
    assert!(e.to_string().contains("no/such/scene.toml"), "{e}");
}

#[test]
fn no_input_panics() {
    // every prefix of every file, and every file with one line removed
    let mut texts = Vec::new();
    for dir in ["examples/scenes", "tests/malformed"] {
        for path in toml_files(&root().join(dir)) {
            texts.push(std::fs::read_to_string(path).unwrap());
        }
    }
    let base = texts.clone();
    for text in &base {
        for (i, _) in text.char_indices() {
            texts.push(text[..i].to_string());
        }
        let lines: Vec<&str> = text.lines().collect();
        for skip in 0..lines.len() {
            let mut l = lines.clone();
            l.remove(skip);
            texts.push(l.join("\n"));
        }
    }
    for extra in [
        "",
        "\u{feff}",
        "=",
        "[[",
        "[geometry]\ngrid = 1e400",
        "a.b.c = 1",
    ] {
        texts.push(extra.to_string());
    }
    for text in &texts {
        let result = std::panic::catch_unwind(|| parse_scene(text, "fuzz.toml"));
        match result {
            Ok(Ok(_)) => {}
            Ok(Err(e)) => {
                let message = e.to_string();
                assert!(message.starts_with("fuzz.toml, line "), "{message}");
            }
            Err(_) => panic!("parse_scene panicked on:\n{text}"),
        }
    }
}

/// Every built-in scene's `monolayer template` text parses back to the
/// scene, and is its file in examples/scenes/ (regenerate with
/// `for s in $(monolayer scenes | cut -d' ' -f1 | grep -v truss); do monolayer template $s > examples/scenes/$s.toml; done`).
#[test]
fn every_built_in_scene_is_its_template_and_its_example_file() {
    for (name, _) in monolayer::run::SCENES {
        let text = monolayer::run::template(name)
            .unwrap()
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let parsed = monolayer::scene_file::parse(&text, name).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(Some(parsed), monolayer::run::builtin(name), "{name}");
        let path = root().join(format!("examples/scenes/{name}.toml"));
        let file = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(file == text, "{} is stale: regenerate it", path.display());
    }
    // no file in examples/scenes/ without its built-in scene
    for path in toml_files(&root().join("examples/scenes")) {
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        assert!(
            monolayer::run::builtin(&stem).is_some(),
            "{} is no built-in scene",
            path.display()
        );
    }
}

/// docs/SCENES.md is the generated key reference (regenerate with
/// `cargo run --release -- keys > docs/SCENES.md`).
#[test]
fn the_key_reference_is_current_and_complete() {
    use monolayer::scene_file::keys::{TABLES, keys, markdown};
    let doc = std::fs::read_to_string(root().join("docs/SCENES.md")).unwrap_or_default();
    assert!(doc == markdown(), "docs/SCENES.md is stale: regenerate it");
    // the documented keys are exactly those the parser reads: an unknown key
    // in each table makes the parser list the ones it knows
    let template = |name| monolayer::run::template(name).unwrap().unwrap();
    let keys = keys();
    for (table, _) in TABLES {
        let (header, target) = match *table {
            "tissue.nodal" | "tissue.vertex" => (format!("[[{table}]]"), format!("{table}[0]")),
            _ => (format!("[{table}]"), table.to_string()),
        };
        // a scene with the table
        let text = match *table {
            "force" => template("s1"),
            "wound" => template("s7"),
            _ => template("s5"),
        };
        let text = if text.contains(&format!("\n{header}\n")) {
            text.replacen(
                &format!("\n{header}\n"),
                &format!("\n{header}\nzzz = 1\n"),
                1,
            )
        } else {
            format!("{text}\n{header}\nzzz = 1\n")
        };
        let e = monolayer::scene_file::parse(&text, "t.toml").unwrap_err();
        assert_eq!(e.key(), Some(format!("{target}.zzz").as_str()), "{e}");
        let message = e.to_string();
        // serde lists the known fields after "expected": `a`, `a` or `b`, one of `a`, `b`, …
        let listed = message
            .split_once("expected")
            .unwrap_or_else(|| panic!("{message}"))
            .1;
        let parsed: Vec<&str> = listed.split('`').skip(1).step_by(2).collect();
        // (the sub-tables of [tissue] are tables of their own)
        let mut parsed: Vec<&str> = parsed
            .into_iter()
            .filter(|f| !(*table == "tissue" && ["nodal", "vertex"].contains(f)))
            .collect();
        parsed.sort();
        let mut documented: Vec<&str> = keys
            .iter()
            .filter(|k| k.table == *table)
            .map(|k| k.name)
            .collect();
        documented.sort();
        assert_eq!(parsed, documented, "[{table}]");
    }
}

#[test]
fn overrides_are_checked_like_written_keys() {
    use monolayer::scene_file::{Override, load_with};
    let set = |a: &str| Override::parse(a).unwrap();
    let path = root().join("examples/scenes/s5.toml");
    let Scene::Stretch(s) = load_with(
        &path,
        &[
            set("tissue.dt=0.5"),
            set("remodel.map=split"),
            set("remodel.policy=keep"),
            Override::seed(7),
        ],
    )
    .unwrap() else {
        panic!("not a stretch")
    };
    assert_eq!((s.spec.dt, s.seed), (0.5, 7));
    // the ramp keeps its duration: 60 steps of Δt = 1 are 120 of 0.5
    assert_eq!((s.steps, s.hold_steps), (120, 0));
    let r = s.remodel.unwrap();
    assert_eq!(
        (r.policy, r.map),
        (
            RestPolicy::Keep,
            Some((MapNetworks::Split, MapVariant::Consistent))
        )
    );
    // a second nodal branch added by index, then changed
    let Scene::Stretch(s) = load_with(
        &path,
        &[
            set("tissue.nodal[1].k=0.5"),
            set("tissue.nodal[1].law=elastic"),
        ],
    )
    .unwrap() else {
        panic!("not a stretch")
    };
    assert_eq!(s.spec.nodal.branches.len(), 2);
    assert_eq!(s.spec.nodal.branches[1].k, 0.5);
    // a bad value names the override, not a line
    let e = load_with(&path, &[set("tissue.dt=-1")]).unwrap_err();
    assert_eq!((e.key(), e.line()), (Some("tissue.dt"), None), "{e}");
    assert!(
        e.to_string().contains("--set tissue.dt=-1") && e.to_string().contains("> 0"),
        "{e}"
    );
    let e = load_with(&path, &[set("tissue.colour=1")]).unwrap_err();
    assert!(
        e.to_string().contains("--set tissue.colour=1") && e.to_string().contains("unknown field"),
        "{e}"
    );
    // an error elsewhere still names the file's line
    let text = std::fs::read_to_string(&path).unwrap();
    let line = 1 + text.lines().position(|l| l.starts_with("dt =")).unwrap();
    let bad = text.replacen("\ndt = ", "\ndt = -", 1);
    let e = monolayer::scene_file::parse_with(
        &bad,
        "t.toml",
        &[set("tissue.zeta=1"), set("geometry.grid=4")],
    )
    .unwrap_err();
    assert!(
        e.key() == Some("tissue.zeta") || e.key() == Some("tissue.dt"),
        "{e}"
    );
    let e =
        monolayer::scene_file::parse_with(&bad, "t.toml", &[set("geometry.grid=4")]).unwrap_err();
    assert_eq!((e.key(), e.line()), (Some("tissue.dt"), Some(line)), "{e}");
    // a built-in scene takes overrides through its template
    let Scene::Wound(w) =
        monolayer::run::builtin_with("s7", &[set("wound.ablated_cells=3")]).unwrap()
    else {
        panic!("not a wound")
    };
    assert_eq!(w.ablated_cells, 3);
    let e = monolayer::run::builtin_with("s7", &[set("wound.ablated_cells=0")]).unwrap_err();
    assert!(
        e.to_string().contains("scene s7") && e.to_string().contains("--set wound.ablated_cells=0"),
        "{e}"
    );
}

/// `geometry.nodes`: a scene from a CSV of cell centres runs; bad files are
/// errors naming the file's line.
#[test]
fn a_scene_from_a_file_of_centres_runs_and_bad_files_name_the_line() {
    let dir = std::env::temp_dir().join(format!("monolayer-centres-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let points = monolayer::tissue::points::hexagonal_grid(6, 5, 0.1, 4);
    let csv = csv_of(&points);
    std::fs::write(dir.join("centres.csv"), &csv).unwrap();
    let text = from_file("s5", "centres.csv");
    let scene_path = dir.join("scene.toml");
    std::fs::write(&scene_path, &text).unwrap();
    let Scene::Stretch(mut s) = load(&scene_path).unwrap_or_else(|e| panic!("{e}")) else {
        panic!("a stretch")
    };
    (s.steps, s.stretch) = (3, 0.015);
    let run = run_stretch(&s).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(run.steps.len(), 3);
    // the pulled side moves by the stretch times the points' width
    let width = points.iter().map(|p| p[0]).fold(f64::MIN, f64::max)
        - points.iter().map(|p| p[0]).fold(f64::MAX, f64::min);
    assert!(
        (run.steps[2].u_x - 0.015 * width).abs() < 1e-12,
        "{}",
        run.steps[2].u_x
    );
    assert!(run.steps.iter().all(|r| r.reaction > 0.0));
    // its template names the file, and reads back to the same scene
    let again = monolayer::scene_file::template(&Scene::Stretch(s.clone()), "t").unwrap();
    assert!(again.contains("nodes = \""), "{again}");
    let Scene::Stretch(back) = monolayer::scene_file::parse(&again, "t").unwrap() else {
        panic!()
    };
    assert_eq!(back.centres, s.centres);

    let bad = |csv: &str| {
        std::fs::write(dir.join("centres.csv"), csv).unwrap();
        load(&scene_path).unwrap_err()
    };
    let line = 1 + text.lines().position(|l| l.starts_with("nodes =")).unwrap();
    for (csv, expected) in [
        (
            "x,y\n0,0\n1,0\n0.5,x\n",
            "centres.csv:4: expected two numbers",
        ),
        (
            "0,0\n1,0\n0,1\n1,0\n",
            "centres.csv:4: the point coincides with the one on line 2",
        ),
        ("0,0\n1,1\n2,2\n3,3\n", "all 4 points are on one line"),
        ("0,0\n1,1\n", "2 points; a tissue needs at least 3"),
        (
            "0,0\n1,nan\n0,1\n",
            "centres.csv:2: coordinate is not finite",
        ),
    ] {
        let e = bad(csv);
        assert_eq!(
            (e.key(), e.line()),
            (Some("geometry.nodes"), Some(line)),
            "{e}"
        );
        assert!(e.to_string().contains(expected), "{e}");
    }
    // a grid's keys do not apply to a file's centres
    std::fs::write(dir.join("centres.csv"), &csv).unwrap();
    let with_grid = text.replace("[geometry]\n", "[geometry]\ngrid = 3\n");
    std::fs::write(&scene_path, with_grid).unwrap();
    let e = load(&scene_path).unwrap_err();
    assert_eq!(e.key(), Some("geometry.grid"), "{e}");
    std::fs::write(&scene_path, &text).unwrap();
    std::fs::remove_file(dir.join("centres.csv")).unwrap();
    let e = load(&scene_path).unwrap_err();
    assert!(e.to_string().contains("cannot read points file"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `geometry.lattice = "hexagonal"`: near-regular hexagonal cells.
#[test]
fn a_hexagonal_lattice_has_hexagonal_cells() {
    use monolayer::scene_file::{Override, load_with};
    let set = Override::parse("geometry.lattice=hexagonal").unwrap();
    let Scene::Stretch(s) = load_with(&root().join("examples/scenes/s5.toml"), &[set]).unwrap()
    else {
        panic!()
    };
    let points = s.centres.points(s.grid, 10, 0.0, 1);
    assert_eq!(points.len(), s.centres.count(s.grid, 10));
    let tissue = monolayer::tissue::Tissue::new(points, s.spec.clone()).unwrap();
    // every cell of an unperturbed hexagonal lattice has 6 neighbours
    let sides: Vec<usize> = tissue
        .topology
        .cells()
        .iter()
        .map(|c| c.ring.len())
        .collect();
    let six = sides.iter().filter(|&&n| n == 6).count();
    assert!(
        six as f64 >= 0.8 * sides.len() as f64,
        "{six} of {} cells are hexagons",
        sides.len()
    );
    let mut short = s.clone();
    (short.steps, short.stretch) = (2, 0.01);
    let run = run_stretch(&short).unwrap();
    assert!(run.steps.iter().all(|r| r.reaction > 0.0));
}

/// The scene text of built-in scene `name` with the grid's keys replaced
/// by `nodes = "<csv>"`.
fn from_file(name: &str, csv: &str) -> String {
    let text = monolayer::run::template(name).unwrap().unwrap();
    text.lines()
        .filter(|l| {
            !["grid =", "amplitude =", "seed =", "lattice ="]
                .iter()
                .any(|k| l.starts_with(k))
        })
        .map(|l| {
            if l == "[geometry]" {
                format!("[geometry]\nnodes = \"{csv}\"\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect()
}

/// A scene in a fresh folder: `scene.toml` (`text`) beside `pts.csv`
/// (`csv`).
fn scene_dir(tag: &str, text: &str, csv: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("monolayer-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("pts.csv"), csv).unwrap();
    std::fs::write(dir.join("scene.toml"), text).unwrap();
    dir
}

/// `x,y` lines of `points`, with a header.
fn csv_of(points: &[[f64; 2]]) -> String {
    let mut csv = String::from("x,y\n");
    points
        .iter()
        .for_each(|p| csv += &format!("{:?},{:?}\n", p[0], p[1]));
    csv
}

/// The grips of a file of centres are half its mean spacing wide, whatever
/// its unit (not a band of 0.5 that held every node of a tissue 0.5
/// wide); grips that share a node are an error of `validate` and `run`.
#[test]
fn the_grips_of_a_file_of_centres_follow_its_spacing() {
    use monolayer::scenes::stretch::{grip_band, grips};
    use monolayer::tissue::Tissue;
    // 6 × 6 points 0.1 apart, perturbed by up to 0.02
    let points: Vec<[f64; 2]> = (0..6)
        .flat_map(|i| {
            (0..6).map(move |j| {
                [
                    i as f64 * 0.1 + 0.01 * ((i + 2 * j) % 3) as f64,
                    j as f64 * 0.1 + 0.01 * ((2 * i + j) % 3) as f64,
                ]
            })
        })
        .collect();
    let mut text = from_file("s5", "pts.csv").replace("steps = 60", "steps = 2");
    text = text.replace("stretch = 0.3", "stretch = 0.02");
    for scale in [1.0, 1e3] {
        let scaled: Vec<[f64; 2]> = points.iter().map(|p| p.map(|x| x * scale)).collect();
        let dir = scene_dir("grips", &text, &csv_of(&scaled));
        let Scene::Stretch(s) = load(&dir.join("scene.toml")).unwrap_or_else(|e| panic!("{e}"))
        else {
            panic!("a stretch")
        };
        let tissue = Tissue::new(s.centres.points(0, 0, 0.0, 0), s.spec.clone()).unwrap();
        let band = grip_band(&s, &tissue) / scale;
        assert!((0.04..0.06).contains(&band), "{band}");
        let (_, moved, right) = grips(&s, &tissue);
        let left = tissue.left_side(band * scale);
        // a column each: the nodes of x < 0.03 and of x > 0.47
        let column = |i: usize| (6 * i..6 * i + 6).collect::<Vec<_>>();
        assert_eq!((left, right, moved), (column(0), column(5), column(5)));
        let run = run_stretch(&s).unwrap_or_else(|e| panic!("{e}"));
        assert!(run.steps.iter().all(|r| r.reaction > 0.0));
        let _ = std::fs::remove_dir_all(&dir);
    }
    // a strip narrower than its spacing: its middle column in both grips
    let strip: Vec<[f64; 2]> = (0..8)
        .flat_map(|j| {
            let y = j as f64;
            [[0.0, 2.0 * y], [0.5, 2.0 * y + 1.0], [1.0, 2.0 * y]]
        })
        .collect();
    let dir = scene_dir("grips-strip", &text, &csv_of(&strip));
    let Scene::Stretch(s) = load(&dir.join("scene.toml")).unwrap_or_else(|e| panic!("{e}")) else {
        panic!("a stretch")
    };
    let e = run_stretch(&s).map(|_| ()).unwrap_err().to_string();
    assert!(
        e.starts_with("geometry.nodes: the left and right grips") && e.contains("share node"),
        "{e}"
    );
    let dry = monolayer::run::dry_run(&Scene::Stretch(s), None, None)
        .map(|_| ())
        .unwrap_err();
    assert!(dry.to_string().contains(&e), "{dry}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `wound.ablated_cells` is checked against the cells of a file's tissue
/// (not its nodes), by `validate` as by `run`; a tissue of no cells is an
/// error.
#[test]
fn a_wound_from_a_file_ablates_fewer_than_its_cells() {
    let text = from_file("s7", "pts.csv")
        .replace("contract_steps = 50", "contract_steps = 1")
        .replace("ring_delay = 12", "ring_delay = 1")
        .replace("heal_steps = 40", "heal_steps = 1");
    let square = |n: usize| -> Vec<[f64; 2]> {
        (0..n)
            .flat_map(|j| {
                (0..n).map(move |i| [i as f64 + 0.05 * ((i + 2 * j) % 3) as f64, j as f64])
            })
            .collect()
    };
    for (points, ablated, expected) in [
        (square(2), 1, "the tissue has 0 cells"),
        (square(6), 16, "16 cells ablated, the tissue has 16"),
        (square(6), 35, "35 cells ablated, the tissue has 16"),
    ] {
        let text = text.replace("ablated_cells = 5", &format!("ablated_cells = {ablated}"));
        let dir = scene_dir("wound-cells", &text, &csv_of(&points));
        let scene = load(&dir.join("scene.toml")).unwrap_or_else(|e| panic!("{e}"));
        let dry = monolayer::run::dry_run(&scene, None, None)
            .map(|_| ())
            .unwrap_err()
            .to_string();
        let Scene::Wound(w) = scene else {
            panic!("a wound")
        };
        let run = run_wound(&w, &mut |_, _, _, _| {})
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert!(
            run.starts_with("wound.ablated_cells: ") && run.contains(expected),
            "{run}"
        );
        assert!(dry.contains(&run), "{dry}");
        let _ = std::fs::remove_dir_all(&dir);
    }
    // fewer than its cells runs
    let text = text.replace("ablated_cells = 5", "ablated_cells = 4");
    let dir = scene_dir("wound-cells-ok", &text, &csv_of(&square(6)));
    let Scene::Wound(w) = load(&dir.join("scene.toml")).unwrap() else {
        panic!("a wound")
    };
    let run = run_wound(&w, &mut |_, _, _, _| {}).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(run.ablated.len(), 4);
    assert!(run.steps.last().unwrap().wound_ratio.is_finite());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The geometry keys of one kind of scene are errors in the others —
/// overridden or written — naming the key (not accepted and dropped).
#[test]
fn geometry_keys_of_another_kind_of_scene_are_errors() {
    use monolayer::scene_file::{Override, parse_with};
    for (scene, set, key) in [
        ("s5", "geometry.grid_z=3", "geometry.grid_z"),
        ("s5", "geometry.tilt=1.0", "geometry.tilt"),
        ("s4", "geometry.tilt=1.0", "geometry.tilt"),
        ("s7", "geometry.grid_z=3", "geometry.grid_z"),
        ("s7", "geometry.surface=half-cylinder", "geometry.surface"),
        ("s7", "geometry.tilt=1.0", "geometry.tilt"),
        ("s1", "geometry.surface=half-cylinder", "geometry.surface"),
        ("s1", "geometry.tilt=1.0", "geometry.tilt"),
        ("s2", "geometry.surface=plane", "geometry.surface"),
    ] {
        let text = monolayer::run::template(scene).unwrap().unwrap();
        let set = Override::parse(set).unwrap();
        let e = parse_with(&text, scene, std::slice::from_ref(&set)).unwrap_err();
        assert_eq!(e.key(), Some(key), "{scene} {set}: {e}");
        assert!(e.to_string().contains(&set.to_string()), "{e}");
    }
    // a tilted plane takes its tilt
    let text = monolayer::run::template("s5").unwrap().unwrap();
    let tilted =
        ["geometry.surface=tilted-plane", "geometry.tilt=0.5"].map(|s| Override::parse(s).unwrap());
    let Scene::Stretch(s) = parse_with(&text, "s5", &tilted).unwrap() else {
        panic!("a stretch")
    };
    assert_eq!(
        s.surface,
        monolayer::scenes::stretch::Surface::TiltedPlane { angle: 0.5 }
    );
}

/// Errors name the key at fault: a hold too long names `hold_steps`, a
/// `[wound]` key on a stretch scene says it is one, a CSV point out of
/// the triangulation's range names the file's line.
#[test]
fn messages_name_the_key_at_fault() {
    use monolayer::scene_file::{Override, parse_with};
    let set = |a: &str| Override::parse(a).unwrap();
    let s5 = monolayer::run::template("s5").unwrap().unwrap();
    let e = parse_with(&s5, "s5", &[set("loading.hold_steps=9999999")]).unwrap_err();
    assert_eq!(e.key(), Some("loading.hold_steps"), "{e}");
    assert!(
        e.to_string().contains("steps + hold_steps = 10000059"),
        "{e}"
    );
    let s7 = monolayer::run::template("s7").unwrap().unwrap();
    let e = parse_with(&s7, "s7", &[set("wound.heal_steps=9999999")]).unwrap_err();
    assert_eq!(e.key(), Some("wound.heal_steps"), "{e}");
    let e = parse_with(&s7, "s7", &[set("wound.contract_steps=9999999")]).unwrap_err();
    assert_eq!(e.key(), Some("wound.contract_steps"), "{e}");
    let e = parse_with(&s5, "s5", &[set("wound.ablated_cells=3")]).unwrap_err();
    assert_eq!(e.key(), Some("wound"), "{e}");
    assert!(
        e.to_string().contains("--set wound.ablated_cells=3")
            && e.to_string()
                .contains("a [loading] scene (a stretch) has no [wound] table"),
        "{e}"
    );
    let text = from_file("s5", "pts.csv");
    let line = 1 + text.lines().position(|l| l.starts_with("nodes =")).unwrap();
    for (csv, expected) in [
        (
            "x,y\n0,0\n1,0\n1e300,1\n",
            "pts.csv:4: coordinate 1e300 is out of the triangulation's range",
        ),
        (
            "x,y\n0,0\n1,0\n1e-300,1\n",
            "pts.csv:4: coordinate 1e-300 is out of the triangulation's range",
        ),
        // large but in range: not "on one line"
        ("x,y\n0,0\n1e50,0\n0,1e50\n", ""),
    ] {
        let dir = scene_dir("csv-range", &text, csv);
        let result = load(&dir.join("scene.toml"));
        let _ = std::fs::remove_dir_all(&dir);
        if expected.is_empty() {
            result.unwrap_or_else(|e| panic!("{e}"));
            continue;
        }
        let e = result.unwrap_err();
        assert_eq!(
            (e.key(), e.line()),
            (Some("geometry.nodes"), Some(line)),
            "{e}"
        );
        assert!(e.to_string().contains(expected), "{e}");
    }
}

/// A file of centres without a force scale of its own is solved against
/// the problem's gross force: the same equilibria at a spacing of 0.1 and
/// of 1e12 (an absolute scale of 1 was met there by the unrelaxed state,
/// in no iteration).
#[test]
fn a_file_of_centres_is_solved_whatever_its_unit() {
    let text = from_file("s5", "pts.csv");
    // bars only (scale-free), no [newton] table
    let text = text[..text.find("\n[newton]").unwrap()]
        .replace("steps = 60", "steps = 2")
        .replace("stretch = 0.3", "stretch = 0.02")
        .replace("area_penalty = 5.0", "area_penalty = 0.0");
    let mut reactions = Vec::new();
    for scale in [1.0, 1e12] {
        let points: Vec<[f64; 2]> = (0..6)
            .flat_map(|i| {
                (0..6).map(move |j| {
                    [
                        (i as f64 * 0.1 + 0.01 * ((i + 2 * j) % 3) as f64) * scale,
                        (j as f64 * 0.1 + 0.01 * ((2 * i + j) % 3) as f64) * scale,
                    ]
                })
            })
            .collect();
        let dir = scene_dir("unit", &text, &csv_of(&points));
        let Scene::Stretch(s) = load(&dir.join("scene.toml")).unwrap_or_else(|e| panic!("{e}"))
        else {
            panic!("a stretch")
        };
        let _ = std::fs::remove_dir_all(&dir);
        let run = run_stretch(&s).unwrap_or_else(|e| panic!("{e}"));
        assert!(run.steps.iter().all(|r| r.iterations > 0), "{scale}");
        // a bar's force is k ε / L: the reaction scales as 1 / scale
        reactions.push(
            run.steps
                .iter()
                .map(|r| r.reaction * scale)
                .collect::<Vec<_>>(),
        );
    }
    for (a, b) in reactions[0].iter().zip(&reactions[1]) {
        assert!((a - b).abs() < 1e-9 * a.abs(), "{reactions:?}");
    }
}

/// A file of more centres than a tissue may have is refused naming
/// `geometry.nodes` (the scene has no grid to name).
#[test]
fn too_many_centres_name_the_nodes_file() {
    use monolayer::scenes::stretch::MAX_GRID_NODES;
    let side = 2001;
    let mut csv = String::with_capacity(12 * (MAX_GRID_NODES + 1));
    for k in 0..=MAX_GRID_NODES {
        csv += &format!("{},{}\n", k % side, k / side);
    }
    let dir = scene_dir("many-centres", &from_file("s5", "pts.csv"), &csv);
    let e = load(&dir.join("scene.toml")).unwrap_err();
    assert_eq!(e.key(), Some("geometry.nodes"), "{e}");
    assert!(
        e.to_string()
            .contains(&format!("{} centres", MAX_GRID_NODES + 1)),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// `newton.trust_region = true` gives the trust region in place of the
/// line search; absent, a scene keeps the line search; a template writes
/// it back.
#[test]
fn the_trust_region_is_a_scene_key() {
    let set = |a: &str| monolayer::scene_file::Override::parse(a).unwrap();
    let Scene::Stretch(plain) = monolayer::run::builtin_with("s5", &[]).unwrap() else {
        panic!("not a stretch")
    };
    assert_eq!(plain.newton.trust_region, None);
    let Scene::Stretch(s) =
        monolayer::run::builtin_with("s5", &[set("newton.trust_region=true")]).unwrap()
    else {
        panic!("not a stretch")
    };
    assert_eq!(
        s.newton.trust_region,
        Some(monolayer::solver::TrustRegion::default())
    );
    let text = monolayer::scene_file::template(&Scene::Stretch(s.clone()), "t").unwrap();
    assert!(
        text.lines().any(|l| l.starts_with("trust_region = true")),
        "{text}"
    );
    let back = monolayer::scene_file::parse_with(&text, "t.toml", &[]).unwrap();
    assert_eq!(back, Scene::Stretch(s));
}

/// Issue 39, point 18 (the lead's decision): phases are lengths of
/// physical time. `--set tissue.dt` keeps every phase's duration — its
/// steps rescaled, unless set too — so the wound-area ratio at the end is
/// the same protocol's; a phase that is not a whole number of the new
/// steps is an error naming it, its duration and Δt; a scene at its own Δt
/// is the built-in, bit for bit.
#[test]
fn a_time_step_override_keeps_the_phases_physical_times() {
    use monolayer::run::{builtin, builtin_with};
    use monolayer::scene_file::Override;
    let set = |a: &str| Override::parse(a).unwrap();
    let wound = |overrides: &[Override]| match builtin_with("s7-fixed", overrides).unwrap() {
        Scene::Wound(w) => w,
        _ => panic!("not a wound"),
    };
    let base = wound(&[]);
    assert_eq!(
        (
            base.spec.dt,
            base.contract_steps,
            base.ring_delay,
            base.heal_steps
        ),
        (0.05, 50, 12, 40)
    );
    let half = wound(&[set("tissue.dt=0.025")]);
    assert_eq!(
        (half.contract_steps, half.ring_delay, half.heal_steps),
        (100, 24, 80)
    );
    assert_eq!(half.steps() as f64 * 0.025, base.steps() as f64 * 0.05);
    // a phase set too is taken as written
    let set_too = wound(&[set("wound.heal_steps=7"), set("tissue.dt=0.0125")]);
    assert_eq!(
        (
            set_too.contract_steps,
            set_too.ring_delay,
            set_too.heal_steps
        ),
        (200, 48, 7)
    );
    // at its own Δt: the built-in scene itself
    let same = builtin_with("s7-fixed", &[set("tissue.dt=0.05")]).unwrap();
    assert_eq!(
        format!("{same:?}"),
        format!("{:?}", builtin("s7-fixed").unwrap())
    );
    // 2.5 T of contraction is no whole number of steps of 0.03
    let e = builtin_with("s7-fixed", &[set("tissue.dt=0.03")])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("--set tissue.dt=0.03")
            && e.contains("`wound.contract_steps` lasts 2.5 (50 steps of Δt = 0.05)")
            && e.contains("83.3333 steps of Δt = 0.03"),
        "{e}"
    );
    // the protocol's r_A at the end, at Δt and Δt / 2 (fixed topology:
    // it converges in Δt; counting steps, Δt / 2 ran half the time)
    let final_ratio = |overrides: &[Override], name: &str| {
        let dir = std::env::temp_dir().join(format!("monolayer-dt-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let scene = builtin_with("s7-fixed", overrides).unwrap();
        let summary =
            monolayer::run::run_scene_with_hooks("s7-fixed", &scene, &dir, &mut (), |_| {})
                .unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        summary.final_wound_ratio.unwrap()
    };
    let (r1, r2) = (
        final_ratio(&[], "a"),
        final_ratio(&[set("tissue.dt=0.025")], "b"),
    );
    assert!(
        (r1 - r2).abs() < 5e-4,
        "r_A {r1} at Δt = 0.05, {r2} at 0.025"
    );
}

/// Issue 39, point 20: the small ones — every error names its source (the
/// `--set`, not a line of the template; the key of a force scene's
/// stiffness), speaks no Rust (`expected f64`), and a device named as the
/// nodes file is refused unread.
#[test]
fn small_errors_name_their_source_in_plain_words() {
    use monolayer::run::builtin_with;
    use monolayer::scene_file::{Override, parse};
    let set = |a: &str| Override::parse(a).unwrap();
    let error = |name: &str, o: &str| builtin_with(name, &[set(o)]).unwrap_err().to_string();
    let e = error("s5", "geometry.grid=100000");
    assert!(
        e.contains("(--set geometry.grid=100000): `geometry.grid`") && !e.contains("line"),
        "{e}"
    );
    let e = error("s2", "tissue.nodal[0].k=0");
    assert!(
        e.contains("`tissue.nodal[0].k`") && e.contains("stiffness must be > 0"),
        "{e}"
    );
    let e = error("s5", "loading.stretch=\"a\"");
    assert!(e.contains("expected a number") && !e.contains("f64"), "{e}");
    let e = error("s5", "loading.steps=1.5");
    assert!(
        e.contains("expected a whole number") && !e.contains("i64"),
        "{e}"
    );
    if std::path::Path::new("/dev/zero").exists() {
        let text: String = monolayer::run::template("s5")
            .unwrap()
            .unwrap()
            .lines()
            .filter(|l| {
                !["amplitude", "seed", "lattice"]
                    .iter()
                    .any(|k| l.starts_with(k))
            })
            .map(|l| {
                if l.starts_with("grid =") {
                    "nodes = \"/dev/zero\"".to_string()
                } else {
                    l.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("\n");
        let started = std::time::Instant::now();
        let e = parse(&text, "zero.toml").unwrap_err().to_string();
        assert!(started.elapsed().as_secs_f64() < 1.0);
        assert!(
            e.contains("`geometry.nodes`") && e.contains("/dev/zero is not a regular file"),
            "{e}"
        );
    }
}

/// An extension or aggregate scene refuses a [newton] table (it solves
/// with the scenes' own options, which the table would not change): the
/// error names the table, where the options used to be ignored.
#[test]
fn a_force_scene_refuses_a_newton_table() {
    for name in ["s1", "s2-remodel"] {
        let text = monolayer::run::template(name).unwrap().unwrap();
        assert!(monolayer::scene_file::parse(&text, name).is_ok());
        let with = format!("{text}\n[newton]\nmax_iterations = 300\n");
        let e = monolayer::scene_file::parse(&with, name)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("newton") && e.contains("[force] scene"),
            "{name}: {e}"
        );
    }
}
