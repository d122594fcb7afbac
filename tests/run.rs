//! Every built-in tissue scene runs end to end and its outputs parse: the
//! series has a row per step and its columns, the frames read back with
//! the VTK crate, the pictures are PNGs.

use monolayer::run::{SCENES, builtin, run_scene};
use monolayer::scenes::Scene;

#[test]
fn every_builtin_scene_writes_outputs_that_parse() {
    let root = std::env::temp_dir().join(format!("monolayer-run-{}", std::process::id()));
    for &(name, _) in SCENES {
        let out = root.join(name);
        let summary = run_scene(name, &out, |_, _| {}).unwrap_or_else(|e| panic!("{name}: {e}"));
        let s = builtin(name).unwrap();
        assert_eq!(summary.steps, s.steps(), "{name}");
        let (columns, pngs): (&[&str], &[&str]) = match s {
            Scene::Stretch(_) => (
                &["reaction", "energy_vertex", "e_vertex", "nodal_events"],
                &["reaction.png", "tissue_final.png"],
            ),
            Scene::Extension(_) => (
                &["force", "displacement"][..],
                &["force_displacement.png"][..],
            ),
            Scene::Aggregate(_) => (
                &["displacement", "force", "reaction", "bars"][..],
                &["displacement.png", "aggregate_final.png"][..],
            ),
            Scene::Wound(_) => (
                &[
                    "wound_ratio",
                    "ring_tension",
                    "energy_area",
                    "remodelling_events",
                ],
                &[
                    "wound_ratio.png",
                    "tissue_ablation.png",
                    "tissue_ring.png",
                    "tissue_final.png",
                ],
            ),
        };
        // the series: header and one row per step, every required cell a number
        let csv = std::fs::read_to_string(out.join("series.csv")).unwrap();
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let common: &[&str] = match s {
            Scene::Extension(_) | Scene::Aggregate(_) => &["step"],
            _ => &[
                "step",
                "time",
                "energy_nodal",
                "newton_iterations",
                "e_nodal",
            ],
        };
        for &col in common.iter().chain(columns) {
            assert!(
                header.contains(&col),
                "{name}: no column {col} in {header:?}"
            );
        }
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), summary.steps, "{name}");
        let measure = header.iter().position(|&c| c == columns[0]).unwrap();
        for r in &rows {
            assert_eq!(r.len(), header.len());
            // every cell is a finite number or empty (no value at that step)
            for cell in r {
                assert!(cell.is_empty() || cell.parse::<f64>().unwrap().is_finite());
            }
        }
        // the headline measure is there at the end
        let last_row = rows.last().unwrap();
        assert!(
            last_row[measure].parse::<f64>().unwrap().is_finite(),
            "{name}"
        );
        // the last frame reads back with vtkio and holds the tissue
        let last = out.join(format!("frame_{:06}.vtu", summary.steps));
        let vtk = vtkio::Vtk::import(&last).unwrap_or_else(|e| panic!("{name}: {e:?}"));
        let vtkio::model::DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
            panic!("{name}: not a grid")
        };
        assert_eq!(pieces.len(), 1);
        let pvd = std::fs::read_to_string(out.join("frames.pvd")).unwrap();
        assert_eq!(pvd.matches("<DataSet").count(), summary.steps, "{name}");
        for png in pngs {
            let bytes = std::fs::read(out.join(png)).unwrap();
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{name}: {png}");
        }
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(json["scene"], name);
    }
    let err = run_scene("nope", &root, |_, _| {}).unwrap_err().to_string();
    assert!(
        err.contains("unknown scene 'nope'") && err.contains("s5"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&root);
}
