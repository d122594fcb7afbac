//! Topology events inside the step (issue 38, items 1–2; MODEL.md
//! §12b.9–10): remodelled scenes change their topology where the motion
//! does, never accept a folded state, and converge in `Δt`. Each scene runs
//! as a user runs it (`monolayer run … --set tissue.dt=…`); the folds are
//! counted from the series and recomputed from the frames it wrote, with
//! geometry of this file's own.

use std::path::{Path, PathBuf};
use std::process::Command;
use vtkio::model::{DataSet, Piece, VertexNumbers, Vtk};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("monolayer-events-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// `monolayer run scene --set …` into a fresh folder; its series as rows
/// of (column → value).
fn run(scene: &str, sets: &[&str], out: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_monolayer"));
    cmd.args(["run", scene, "--out"]).arg(out).arg("--force");
    for s in sets {
        cmd.args(["--set", s]);
    }
    let o = cmd.output().unwrap();
    assert!(
        o.status.success(),
        "{scene} {sets:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let csv = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

fn count(rows: &[std::collections::HashMap<String, String>], column: &str) -> usize {
    rows.iter()
        .map(|r| r[column].parse::<usize>().unwrap())
        .sum()
}

/// A frame's piece: its points (x, y) and its cells' point lists.
fn piece(path: &Path) -> (Vec<[f64; 2]>, Vec<Vec<usize>>) {
    let vtk = Vtk::import(path).unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
        panic!("not a grid")
    };
    let Piece::Inline(p) = pieces.into_iter().next().unwrap() else {
        panic!("not inline")
    };
    let xyz = p.points.cast_into::<f64>().unwrap();
    let points = xyz.chunks(3).map(|c| [c[0], c[1]]).collect();
    let (connectivity, offsets) = match p.cells.cell_verts {
        VertexNumbers::XML {
            connectivity,
            offsets,
        } => (connectivity, offsets),
        legacy => legacy.into_xml(),
    };
    let mut cells = Vec::new();
    let mut start = 0;
    for &end in &offsets {
        cells.push(
            connectivity[start as usize..end as usize]
                .iter()
                .map(|&i| i as usize)
                .collect(),
        );
        start = end;
    }
    (points, cells)
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// The folds of frame `step` in `dir`, recomputed: pairs of nodal bars
/// that cross (an inverted nodal triangle lays its bars over its
/// neighbours'), and cells whose polygon has a signed area ≤ 0.
fn folds(dir: &Path, step: usize) -> (usize, usize) {
    let (nodes, bars) = piece(&dir.join(format!("frame_{step:06}_nodal_bars.vtu")));
    let mut crossing = 0;
    for (i, a) in bars.iter().enumerate() {
        for b in &bars[i + 1..] {
            if a.iter().any(|p| b.contains(p)) {
                continue;
            }
            let (p, q, r, s) = (nodes[a[0]], nodes[a[1]], nodes[b[0]], nodes[b[1]]);
            if cross(p, q, r) * cross(p, q, s) < 0.0 && cross(r, s, p) * cross(r, s, q) < 0.0 {
                crossing += 1;
            }
        }
    }
    let (vertices, cells) = piece(&dir.join(format!("frame_{step:06}_cells.vtu")));
    let folded = cells
        .iter()
        .filter(|ring| {
            let area: f64 = (0..ring.len())
                .map(|k| {
                    let (p, q) = (vertices[ring[k]], vertices[ring[(k + 1) % ring.len()]]);
                    p[0] * q[1] - q[0] * p[1]
                })
                .sum();
            area <= 0.0
        })
        .count();
    (crossing, folded)
}

/// Every frame's folds, summed: (crossing bar pairs, cells of area ≤ 0).
fn all_folds(dir: &Path, steps: usize) -> (usize, usize) {
    (1..=steps)
        .map(|s| folds(dir, s))
        .fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
}

/// S7 (the default scene), s7-full and the remodelled 361-cell wound:
/// no converged step has an inverted nodal triangle or a cell of area ≤ 0,
/// in the series and recomputed from every frame. Once per step (the
/// source's update, `tissue.remodel_events = "per-step"`) S7 folds at 16
/// of its 102 steps, and the frames show it: the check can fail.
#[test]
fn remodelled_wounds_never_fold() {
    for scene in ["s7", "s7-full", "s7-large-remodel"] {
        let dir = scratch(scene);
        let rows = run(scene, &[], &dir);
        let series = (
            count(&rows, "inverted_triangles"),
            count(&rows, "nonpositive_cells"),
        );
        let frames = all_folds(&dir, rows.len());
        eprintln!("{scene}: series {series:?}, frames {frames:?}");
        assert_eq!(series, (0, 0), "{scene}: folds in the series");
        assert_eq!(frames, (0, 0), "{scene}: folds in the frames");
        let _ = std::fs::remove_dir_all(&dir);
    }
    let dir = scratch("s7-per-step");
    let rows = run("s7", &["tissue.remodel_events=\"per-step\""], &dir);
    let folded_steps = rows
        .iter()
        .filter(|r| r["inverted_triangles"] != "0" || r["nonpositive_cells"] != "0")
        .count();
    let frames = all_folds(&dir, rows.len());
    eprintln!("s7 per step: {folded_steps} folded steps, frames {frames:?}");
    assert_eq!(folded_steps, 16);
    assert!(frames.0 > 0 && frames.1 > 0, "{frames:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// s5-remodel and s5-split at Δt = 1, 0.5 and 0.25 (the ramp's physical
/// time kept: 60, 120 and 240 steps): no fold at any step, and final
/// reactions within 1e-5 of each other (measured: 2.2e-6 and 1.7e-6; the
/// acceptance asks 1 %).
#[test]
fn remodelled_stretches_converge_in_dt() {
    for scene in ["s5-remodel", "s5-split"] {
        let finals: Vec<f64> = ["1", "0.5", "0.25"]
            .iter()
            .map(|dt| {
                let dir = scratch(&format!("{scene}-{dt}"));
                let rows = run(scene, &[&format!("tissue.dt={dt}")], &dir);
                assert_eq!(count(&rows, "inverted_triangles"), 0, "{scene} Δt {dt}");
                assert_eq!(count(&rows, "nonpositive_cells"), 0, "{scene} Δt {dt}");
                assert!(count(&rows, "nodal_events") > 0, "{scene}: it remodels");
                let _ = std::fs::remove_dir_all(&dir);
                rows.last().unwrap()["reaction"].parse().unwrap()
            })
            .collect();
        let (lo, hi) = finals
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &r| (a.min(r), b.max(r)));
        eprintln!("{scene}: final reactions {finals:?}");
        assert!((hi - lo) / lo < 1e-5, "{scene}: {finals:?}");
    }
}

/// S7 and s7-full remodelled at Δt = 0.025 and 0.0125 (the phases kept in
/// time: 204 and 408 steps) run to the end with no folded step, the events
/// inside the step undoing every fold — also where a flip cycle ends a
/// step's event search (src/pipeline/events.rs: the search goes on while
/// the step's end is folded; without that, s7 was refused at steps 159 and
/// 348). Final `r_A` measured: s7 4.04 / 1.43 %, s7-full 3.66 / 0.50 %
/// (not converged in Δt: docs/STABILITY.md, "The wound-area ratio").
#[test]
fn remodelled_wounds_run_unfolded_at_smaller_time_steps() {
    for scene in ["s7", "s7-full"] {
        for (dt, steps) in [("0.025", 204), ("0.0125", 408)] {
            let dir = scratch(&format!("{scene}-{dt}"));
            let rows = run(scene, &[&format!("tissue.dt={dt}")], &dir);
            assert_eq!(rows.len(), steps, "{scene} Δt {dt}");
            assert_eq!(count(&rows, "inverted_triangles"), 0, "{scene} Δt {dt}");
            assert_eq!(count(&rows, "nonpositive_cells"), 0, "{scene} Δt {dt}");
            let r_a: f64 = rows.last().unwrap()["wound_ratio"].parse().unwrap();
            eprintln!("{scene} Δt {dt}: final r_A {:.2} %", 100.0 * r_a);
            assert!(r_a.is_finite() && r_a < 0.1, "{scene} Δt {dt}: r_A {r_a}");
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
}
