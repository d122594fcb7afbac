//! The figures a run draws are fit for a paper (issue 40, item 3): signed
//! quantities on a diverging map centred on 0, ablated cells outside the
//! colour range, one colour range per quantity across the pictured
//! stages, a partial figure for a failed run, and the CLI's
//! `--picture-steps`, `--clim`, `--style paper` and `--minutes-per-unit`.

use monolayer::aggregate::Aggregate;
use monolayer::output::{Field, Frame, MANIFEST_FILE, Manifest, colour_range, plot_tissue};
use monolayer::pipeline::Hooks;
use monolayer::run::{
    FigureLimits, PictureOptions, PictureStyle, builtin, run_scene_with_hooks, shared_limits,
    tissue_figure,
};
use monolayer::system::System;
use monolayer::tissue::Tissue;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("monolayer-figures-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn monolayer(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_monolayer"))
        .args(args)
        .output()
        .unwrap()
}

/// The texts of an SVG picture, in order (plotters writes each on the
/// line after its `<text …>` tag).
fn texts(path: &Path) -> Vec<String> {
    let svg = std::fs::read_to_string(path).unwrap();
    let lines: Vec<&str> = svg.lines().collect();
    lines
        .windows(2)
        .filter(|w| w[0].trim_start().starts_with("<text"))
        .map(|w| w[1].trim().to_string())
        .collect()
}

/// The colour bars of an SVG tissue picture, bottom up: each its bands'
/// fills from its lower limit to its upper (plotters writes a bar's bands
/// as filled rectangles, then its outline).
fn colour_bars(path: &Path) -> Vec<Vec<[u8; 3]>> {
    let svg = std::fs::read_to_string(path).unwrap();
    let mut bars = vec![Vec::new()];
    for line in svg.lines().filter(|l| l.trim_start().starts_with("<rect")) {
        let fill = line
            .split("fill=\"")
            .nth(1)
            .and_then(|f| f.split('"').next());
        match fill {
            Some("none") => bars.push(Vec::new()),
            Some(hex) if hex.len() == 7 => {
                let c = |k: usize| u8::from_str_radix(&hex[k..k + 2], 16).unwrap();
                bars.last_mut().unwrap().push([c(1), c(3), c(5)]);
            }
            _ => {}
        }
    }
    bars.into_iter()
        .filter(|b| b.len() >= 128)
        .map(|b| b[b.len() - 128..].to_vec())
        .collect()
}

/// Where on a colour bar (of 128 bands) its map is whitest: 0's place.
fn whitest(bar: &[[u8; 3]]) -> usize {
    (0..bar.len())
        .max_by_key(|&k| bar[k].iter().map(|&c| u32::from(c)).sum::<u32>())
        .unwrap()
}

fn manifest(dir: &Path) -> Manifest {
    let text = std::fs::read_to_string(dir.join(MANIFEST_FILE)).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// The RGB pixels of a PNG, row by row, its width and height.
fn pixels(path: &Path) -> (Vec<[u8; 3]>, usize, usize) {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let px = buf[..info.buffer_size()]
        .chunks(channels)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    (px, info.width as usize, info.height as usize)
}

/// The frames of the steps asked for, kept as a run passes them.
struct Keep {
    steps: Vec<usize>,
    kept: Vec<(usize, Frame)>,
}

impl Hooks<Tissue> for Keep {
    fn after_step(
        &mut self,
        step: usize,
        tissue: &Tissue,
        system: &System,
        state: &[f64],
    ) -> ControlFlow<()> {
        if self.steps.contains(&step) {
            self.kept
                .push((step, tissue.frame(system.model(), state, 0.0)));
        }
        ControlFlow::Continue(())
    }
}
impl Hooks<Tissue<3>> for Keep {}
impl Hooks<Aggregate> for Keep {}

/// S7's stages as its run pictures them — ablation (51), ring (63), end
/// (102) — from a run into `dir`.
fn s7_stages(dir: &Path) -> Vec<(usize, Frame)> {
    let mut keep = Keep {
        steps: vec![51, 63, 102],
        kept: Vec::new(),
    };
    let scene = builtin("s7").unwrap();
    run_scene_with_hooks("s7", &scene, dir, &mut keep, |_| {}).unwrap();
    assert_eq!(keep.kept.len(), 3);
    keep.kept
}

fn field<'a>(fields: &'a [Field], name: &str) -> &'a [f64] {
    &fields.iter().find(|f| f.name == name).unwrap().values
}

/// The diverging map's white, and its blue and red ends.
const WHITE: [u8; 3] = [247, 247, 247];
const BLUE_END: [u8; 3] = [33, 102, 172];
const RED_END: [u8; 3] = [178, 24, 43];

/// A square grid of `m × m` cells (vertices at integer points, a node at
/// each cell's centre, a nodal bar between neighbouring centres), every
/// element with a field of `value(k)`.
fn grid(m: usize, value: impl Fn(usize) -> f64) -> Frame {
    let v = |i: usize, j: usize| (i * (m + 1) + j) as u32;
    let mut f = Frame::default();
    for i in 0..=m {
        for j in 0..=m {
            f.vertices.push([j as f64, i as f64, 0.0]);
            if j < m {
                f.vertex_bars.push([v(i, j), v(i, j + 1)]);
            }
            if i < m {
                f.vertex_bars.push([v(i, j), v(i + 1, j)]);
            }
        }
    }
    for i in 0..m {
        for j in 0..m {
            f.cells
                .push(vec![v(i, j), v(i, j + 1), v(i + 1, j + 1), v(i + 1, j)]);
            f.nodes.push([j as f64 + 0.5, i as f64 + 0.5, 0.0]);
            let c = (i * m + j) as u32;
            if j + 1 < m {
                f.nodal_bars.push([c, c + 1]);
            }
            if i + 1 < m {
                f.nodal_bars.push([c, c + m as u32]);
            }
        }
    }
    let values = |n: usize| (0..n).map(&value).collect::<Vec<_>>();
    f.cell_fields = vec![Field::new("area_change", values(f.cells.len()))];
    f.vertex_bar_fields = vec![Field::new("tension", values(f.vertex_bars.len()))];
    f.nodal_bar_fields = vec![Field::new("tension", values(f.nodal_bars.len()))];
    f
}

/// Point 1: a signed quantity (area change, tension) is on the diverging
/// map over ±max|v|: its 0 is the map's centre (white), +v and −v map to
/// the two ends' mirror places — and its picture shows that.
#[test]
fn signed_quantities_are_on_a_zero_centred_diverging_map() {
    let dir = scratch("signed");
    // area changes −0.5, 0, +0.2 (and tensions alike): more negative than
    // positive, so a range that is not symmetric would move 0 off-centre
    let frame = grid(3, |k| [-0.5, 0.0, 0.2][k % 3]);
    let limits = shared_limits(&[&frame]).unwrap();
    assert_eq!(limits.cells, Some((-0.5, 0.5)));
    assert_eq!(limits.vertex_bars, Some((-0.5, 0.5)));
    assert_eq!(limits.nodal_bars, Some((-0.5, 0.5)));
    let options = PictureOptions::default();
    let figure = tissue_figure(&frame, "signed", &options, &limits);
    for c in [figure.cells, figure.nodal_bars, figure.vertex_bars] {
        let c = c.unwrap();
        assert!(c.centred, "{c:?} on the diverging map");
        assert_eq!(c.limits, Some((-0.5, 0.5)));
    }
    let path = dir.join("signed.png");
    let view = plot_tissue(&path, &frame, &figure, (900, 700)).unwrap();
    let (px, width, _) = pixels(&path);
    let at = |x: f64, y: f64| {
        let (c, r) = view.pixel(x, y);
        px[r as usize * width + c as usize]
    };
    // a cell's colour a quarter cell off its centre (off the bars)
    let cell = |k: usize| {
        let (i, j) = (k / 3, k % 3);
        at(j as f64 + 0.25, i as f64 + 0.75)
    };
    assert_eq!(cell(1), WHITE, "0 is the map's centre");
    assert_eq!(cell(0), BLUE_END, "−0.5 is the blue end");
    // +0.2 and −0.2 sit at mirror places 0.5 ± 0.2: the map's colours
    // there are those of a cell of +0.2 and of one of −0.2
    let plus = cell(2);
    assert!(plus[0] > plus[2], "+0.2 is red: {plus:?}");
    let mirrored = grid(3, |k| [-0.2, 0.0, 0.5][k % 3]);
    let figure = tissue_figure(&mirrored, "mirrored", &options, &limits);
    let path = dir.join("mirrored.png");
    let view = plot_tissue(&path, &mirrored, &figure, (900, 700)).unwrap();
    let (px, width, _) = pixels(&path);
    let minus = {
        let (c, r) = view.pixel(0.25, 0.75);
        px[r as usize * width + c as usize]
    };
    let end = {
        let (c, r) = view.pixel(2.25, 0.75);
        px[r as usize * width + c as usize]
    };
    assert_eq!(end, RED_END, "+0.5 is the red end");
    // RdBu is near-symmetric: the red of +0.2 is the blue of −0.2 with
    // its red and blue channels swapped, to within the map's own
    // asymmetry (≤ 40 levels at 0.3/0.7 of ColorBrewer's samples)
    assert!(minus[2] > minus[0], "−0.2 is blue: {minus:?}");
    assert!(
        (i32::from(plus[0]) - i32::from(minus[2])).abs() <= 40
            && (i32::from(plus[2]) - i32::from(minus[0])).abs() <= 40,
        "+0.2 → {plus:?} and −0.2 → {minus:?} mirror each other"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Points 2 and 3 on S7's own stages: the area-change range of a picture
/// is that of its intact cells (the ablated ones, whose area change is
/// larger, set no limit and are grey), and the range of each quantity is
/// one for the three stages, covering each of them, used by every panel —
/// the run's pictures are drawn with it (the same bytes as a picture
/// drawn here from the stage's frame and the shared ranges).
#[test]
fn s7_pictures_leave_ablated_cells_out_and_share_one_range_per_quantity() {
    let dir = scratch("s7");
    let stages = s7_stages(&dir.join("run"));
    let options = PictureOptions::default();

    // point 2: one stage, ablated cells out of the range
    let ring = &stages[1].1;
    let area = field(&ring.cell_fields, "area_change");
    let ablated = field(&ring.cell_fields, "ablated");
    let intact: Vec<f64> = area
        .iter()
        .zip(ablated)
        .filter(|(_, a)| **a == 0.0)
        .map(|(v, _)| *v)
        .collect();
    let m_intact = intact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let m_all = area.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(
        m_all > 1.2 * m_intact,
        "the ablated cells' area change ({m_all}) dominates the intact cells' ({m_intact})"
    );
    let own = shared_limits(&[ring]).unwrap();
    assert_eq!(own.cells, Some((-m_intact, m_intact)));
    let figure = tissue_figure(ring, "ring", &options, &own);
    assert_eq!(figure.excluded, Some("ablated"));
    assert_eq!(figure.cells.unwrap().limits, Some((-m_intact, m_intact)));
    // on the picture: the intact cell of the largest |A/A0 − 1| has the
    // map's end colour, the ablated cells are grey
    let path = dir.join("ring.png");
    let view = plot_tissue(&path, ring, &figure, (1200, 800)).unwrap();
    let (px, width, _) = pixels(&path);
    let inside = |c: usize| {
        // cell c's fill: the commonest colour of points between its
        // centroid and each corner (off its node and bars, mostly)
        let corners = &ring.cells[c];
        let n = corners.len() as f64;
        let centre = corners.iter().fold([0.0, 0.0], |a, &v| {
            let p = ring.vertices[v as usize];
            [a[0] + p[0] / n, a[1] + p[1] / n]
        });
        let mut seen: Vec<[u8; 3]> = Vec::new();
        for &v in corners {
            let p = ring.vertices[v as usize];
            for t in [0.3, 0.45, 0.6] {
                let (x, y) = view.pixel(
                    centre[0] + t * (p[0] - centre[0]),
                    centre[1] + t * (p[1] - centre[1]),
                );
                seen.push(px[y as usize * width + x as usize]);
            }
        }
        let count = |c: &[u8; 3]| seen.iter().filter(|s| *s == c).count();
        *seen.iter().max_by_key(|c| count(c)).unwrap()
    };
    let extreme = (0..area.len())
        .filter(|&c| ablated[c] == 0.0)
        .max_by(|&a, &b| area[a].abs().total_cmp(&area[b].abs()))
        .unwrap();
    let expected = if area[extreme] > 0.0 {
        RED_END
    } else {
        BLUE_END
    };
    assert_eq!(
        inside(extreme),
        expected,
        "cell {extreme}: {}",
        area[extreme]
    );
    let grey = (0..area.len()).filter(|&c| ablated[c] != 0.0);
    let mut greys = 0;
    for c in grey {
        assert_eq!(inside(c), [205; 3], "ablated cell {c} is grey");
        greys += 1;
    }
    assert!(greys >= 5, "{greys} ablated cells");

    // point 3: one range per quantity for the three stages
    let frames: Vec<&Frame> = stages.iter().map(|s| &s.1).collect();
    let shared = shared_limits(&frames).unwrap();
    let mut own_cells = Vec::new();
    for (step, f) in &stages {
        let own = shared_limits(&[f]).unwrap();
        for (name, own, all) in [
            ("cells", own.cells, shared.cells),
            ("nodal bars", own.nodal_bars, shared.nodal_bars),
            ("vertex bars", own.vertex_bars, shared.vertex_bars),
        ] {
            let ((a, b), (lo, hi)) = (own.unwrap(), all.unwrap());
            assert!(
                lo <= a && b <= hi,
                "step {step}, {name}: {a}..{b} in {lo}..{hi}"
            );
        }
        own_cells.push(own.cells.unwrap().1);
        let figure = tissue_figure(f, "stage", &options, &shared);
        assert_eq!(figure.cells.unwrap().limits, shared.cells, "step {step}");
        assert_eq!(figure.nodal_bars.unwrap().limits, shared.nodal_bars);
        assert_eq!(figure.vertex_bars.unwrap().limits, shared.vertex_bars);
    }
    // the stages differ: sharing is not their own range thrice
    let widest = own_cells.iter().fold(0.0f64, |m, v| m.max(*v));
    assert_eq!(shared.cells.unwrap().1, widest);
    assert!(
        own_cells.iter().any(|&m| m < 0.9 * widest),
        "stages' own area-change ranges {own_cells:?}"
    );
    // the run drew its pictures in those ranges: the same bytes
    for ((step, f), (stem, what)) in stages.iter().zip([
        ("tissue_ablation", "ablated"),
        ("tissue_ring", "ring contractility up"),
        ("tissue_final", "end"),
    ]) {
        let t = monolayer::output::step_time(*step, 0.05);
        let title = format!("s7, step {step} (t = {t}, {what})");
        let figure = tissue_figure(f, &title, &options, &shared);
        let path = dir.join(format!("{stem}.png"));
        plot_tissue(&path, f, &figure, (1200, 800)).unwrap();
        let (ours, run) = (
            std::fs::read(&path).unwrap(),
            std::fs::read(dir.join("run").join(format!("{stem}.png"))).unwrap(),
        );
        assert!(ours == run, "{stem}.png differs from the run's");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Point 4: a run that fails midway (Newton allowed 10 iterations: S7's
/// step 68, in the ring phase, needs 104) writes `wound_ratio.png` and
/// `energies.png` from the 67 steps it has, and its stage pictures, and
/// its manifest says failed at step 68; a stretch's `reaction.png` too.
#[test]
fn a_failed_run_writes_its_partial_figures() {
    let dir = scratch("failed");
    let out = dir.join("run");
    let run = monolayer(&[
        "run",
        "s7",
        "--set",
        "newton.max_iterations=10",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("step 68: Newton did not converge"),
        "{stderr}"
    );
    let m = manifest(&out);
    assert_eq!((m.status.as_str(), m.failed_at_step), ("failed", Some(68)));
    for picture in [
        "wound_ratio.png",
        "energies.png",
        "tissue_ablation.png",
        "tissue_ring.png",
    ] {
        assert!(out.join(picture).is_file(), "{picture}");
        assert!(m.files.contains(&picture.to_string()), "{:?}", m.files);
        let (px, w, h) = pixels(&out.join(picture));
        assert_eq!((w, h), (1200, 800), "{picture}");
        // a drawn picture, not a blank one
        let mut distinct = px.clone();
        distinct.sort_unstable();
        distinct.dedup();
        assert!(distinct.len() > 20, "{picture}: {} colours", distinct.len());
    }
    assert!(!out.join("tissue_final.png").exists(), "step 102 never ran");
    let rows = std::fs::read_to_string(out.join("series.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(rows, 67);
    // the same picture, as an SVG: its title says the run failed, and the
    // curve has a point per step from the ablation (51) to step 67
    let svg_out = dir.join("svg");
    let run = monolayer(&[
        "run",
        "s7",
        "--set",
        "newton.max_iterations=10",
        "--format",
        "svg",
        "--out",
        svg_out.to_str().unwrap(),
    ]);
    assert_eq!(run.status.code(), Some(1));
    let texts = texts(&svg_out.join("wound_ratio.svg"));
    assert_eq!(
        texts[0], "Scene s7 (failed at step 68): wound area after ablation",
        "the title says so"
    );
    // a stretch that fails at its first step: its reaction and energies
    // pictures all the same (no step: "no data"), the title saying so
    let s5 = dir.join("s5");
    let run = monolayer(&[
        "run",
        "s5-remodel",
        "--set",
        "newton.max_iterations=1",
        "--format",
        "png,svg",
        "--out",
        s5.to_str().unwrap(),
    ]);
    assert_eq!(run.status.code(), Some(1));
    let m = manifest(&s5);
    assert_eq!((m.status.as_str(), m.failed_at_step), ("failed", Some(1)));
    for picture in ["reaction.png", "energies.png", "reaction.svg"] {
        assert!(
            m.files.contains(&picture.to_string()),
            "{picture}: {:?}",
            m.files
        );
    }
    let reaction = self::texts(&s5.join("reaction.svg"));
    assert_eq!(
        reaction[0],
        "Scene s5-remodel (failed at step 1): total reaction on the pulled side"
    );
    assert!(reaction.iter().any(|t| t == "no data"), "{reaction:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Point 5: the CLI's picture flags — extra pictured steps, fixed colour
/// limits, the paper style, time in minutes — and clear errors for bad
/// values, each naming its flag and its cause, before the folder is
/// taken.
#[test]
fn the_picture_flags_of_run_draw_what_they_say_and_refuse_bad_values() {
    let dir = scratch("flags");
    let out = dir.join("run");
    let run = monolayer(&[
        "run",
        "s7",
        "--picture-steps",
        "1,50,100",
        "--clim",
        "tension=-1:3",
        "--clim",
        "area_change=-0.25:0.25",
        "--style",
        "paper",
        "--minutes-per-unit",
        "2",
        "--format",
        "png,svg",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    let m = manifest(&out);
    assert_eq!(m.status, "complete");
    for step in ["000001", "000050", "000100"] {
        let png = format!("tissue_step_{step}.png");
        assert!(m.files.contains(&png), "{png} in {:?}", m.files);
        // one column: 85 × 85 mm at 300 dpi
        let (_, w, h) = pixels(&out.join(&png));
        assert_eq!((w, h), (1004, 1004), "{png}");
        // the fixed limits are the colour bars': 0 (white) a quarter up
        // the tension bars (−1 to 3, both networks), halfway up the
        // area-change bar (±0.25), whatever the step's own values
        let bars = colour_bars(&out.join(format!("tissue_step_{step}.svg")));
        let zeros: Vec<usize> = bars.iter().map(|b| whitest(b)).collect();
        assert_eq!(zeros.len(), 3, "{step}: three colour bars");
        assert!(
            (63..=64).contains(&zeros[0]),
            "{step}: area change, 0 at {zeros:?}"
        );
        for z in &zeros[1..] {
            assert!(
                (31..=32).contains(z),
                "{step}: tension, 0 at band {zeros:?} of 128"
            );
        }
        // and the area-change bar has its tick at 0.2, within ±0.25
        let texts = texts(&out.join(format!("tissue_step_{step}.svg")));
        assert!(texts.iter().any(|t| t == "0.20"), "{step}: {texts:?}");
    }
    // the report names them among the files written, and so does
    // summary.json, which lists the scene file too
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(stdout.contains("tissue_step_000050.svg"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let listed: Vec<&str> = summary["files"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|f| f.as_str())
        .collect();
    for file in [
        "scene.toml",
        "tissue_step_000050.png",
        "tissue_step_000100.svg",
    ] {
        assert!(
            listed.contains(&file),
            "{file} in summary.json's {listed:?}"
        );
    }
    let (_, w, h) = pixels(&out.join("wound_ratio.png"));
    assert_eq!((w, h), (1004, 709), "85 × 60 mm at 300 dpi");
    let (_, w, _) = pixels(&out.join("tissue_final.png"));
    assert_eq!(w, 1004);
    // point 6: the time axis in minutes, the conversion stated; S7 ends
    // at t = 5.1 T = 10.2 min
    let texts = texts(&out.join("wound_ratio.svg"));
    let has = |t: &str| texts.iter().any(|s| s == t);
    assert!(has("time t (min; 1 T = 2 min, Δt = 0.05 T)"), "{texts:?}");
    assert!(
        has("5.0") && has("10.0") && !has("3.0"),
        "ticks in minutes: {texts:?}"
    );

    // bad values: exit 1, the flag and the cause named, no folder taken
    for (args, says) in [
        (
            &["--clim", "tension=3:1"][..],
            "--clim `tension=3:1`: the lower limit 3 is not below the upper limit 1",
        ),
        (&["--clim", "pressure=0:1"], "unknown quantity `pressure`"),
        (&["--clim", "tension=0:x"], "`x` is not a finite number"),
        (
            &["--picture-steps", "1,500"],
            "--picture-steps: step 500 is outside the scene's steps 1..=102",
        ),
        (
            &["--picture-steps", "0"],
            "--picture-steps: step 0 is outside",
        ),
        (&["--style", "poster"], "--style: unknown style `poster`"),
        (
            &["--minutes-per-unit=-2"],
            "--minutes-per-unit -2: expected a number of minutes > 0",
        ),
    ] {
        let bad = dir.join("bad");
        let run = monolayer(&[&["run", "s7", "--out", bad.to_str().unwrap()][..], args].concat());
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert!(!bad.join(MANIFEST_FILE).exists(), "{args:?}: no run");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Point 5's paper style on 361 cells (S7-large's 19 × 19 grid): texts of
/// 7 pt and bars of at least 0.75 pt (vertex) and 0.5 pt (nodal) at print
/// size, colour bars in a column of a fifth of the width at most (the
/// three took 45 % before); on the screen, a tenth.
#[test]
fn paper_figures_have_readable_texts_and_bars_at_361_cells() {
    let dir = scratch("paper");
    let frame = grid(19, |k| (k as f64 * 0.37).sin());
    assert_eq!(frame.cells.len(), 361);
    let options = PictureOptions {
        style: PictureStyle::Paper,
        ..PictureOptions::default()
    };
    let figure = tissue_figure(&frame, "361 cells", &options, &FigureLimits::default());
    let canvas = PictureStyle::Paper.tissue();
    assert!(canvas.label_points().unwrap() >= 7.0);
    let path = dir.join("paper.png");
    let view = plot_tissue(&path, &frame, &figure, canvas).unwrap();
    let (vertex, nodal) = view.bar_widths();
    // 0.75 pt and 0.5 pt at 300 dpi: 3.1 and 2.1 pixels
    assert!(vertex >= 3 && nodal >= 2, "bars {vertex} and {nodal} px");
    let (px, width, _) = pixels(&path);
    // a vertex bar is drawn that wide: a column of its colour across it
    // (off the nodal bar that crosses its midpoint)
    let (x, y) = view.pixel(5.25, 5.0);
    let colour = px[y as usize * width + x as usize];
    let run = (-6..=6)
        .filter(|dy| px[(y + dy) as usize * width + x as usize] == colour)
        .count();
    assert!(run >= 3, "the bar at (5.5, 5) is {run} px thick");
    assert!(
        f64::from(view.colour_bars_width()) <= 0.2 * 1004.0,
        "colour bars {} px of 1004",
        view.colour_bars_width()
    );
    let screen = plot_tissue(dir.join("screen.png"), &frame, &figure, (1200, 800)).unwrap();
    assert!(
        f64::from(screen.colour_bars_width()) <= 0.10 * 1200.0,
        "colour bars {} px of 1200",
        screen.colour_bars_width()
    );
    assert!(screen.bar_widths().0 >= 2, "{:?}", screen.bar_widths());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `colour_range` leaves flagged elements out and centres signed ranges;
/// no frame, no shared range.
#[test]
fn colour_ranges_leave_out_what_is_flagged() {
    assert_eq!(
        colour_range(&[0.1, 9.0, -0.4], Some(&[0.0, 1.0, 0.0]), true),
        Ok(Some((-0.4, 0.4)))
    );
    assert_eq!(
        colour_range(&[0.1, 9.0, -0.4], None, false),
        Ok(Some((-0.4, 9.0)))
    );
    assert_eq!(shared_limits(&[]).unwrap(), FigureLimits::default());
}

/// `--format none` writes no picture: the series, summary, frames and
/// manifest only, the summary listing no picture (for sweeps and fits
/// that never look at one); an unknown format names the choices.
#[test]
fn format_none_writes_no_picture() {
    let dir = scratch("no-pictures");
    for scene in ["s5", "s7"] {
        let out = dir.join(scene);
        let run = monolayer(&[
            "run",
            scene,
            "--format",
            "none",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let m = manifest(&out);
        assert_eq!(m.status, "complete");
        let pictures: Vec<&String> = m
            .files
            .iter()
            .filter(|f| f.ends_with(".png") || f.ends_with(".svg"))
            .collect();
        assert!(pictures.is_empty(), "{scene}: {pictures:?}");
        assert!(m.files.iter().any(|f| f == "series.csv"), "{scene}");
        assert!(
            m.files.iter().any(|f| f.ends_with(".vtu")),
            "{scene}: frames"
        );
        let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
        assert!(
            !summary.contains(".png") && !summary.contains(".svg"),
            "{summary}"
        );
    }
    let bad = monolayer(&[
        "run",
        "s5",
        "--format",
        "gif",
        "--out",
        dir.join("bad").to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(stderr.contains("png, svg, png,svg or none"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
