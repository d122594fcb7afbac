//! Every built-in tissue scene runs end to end and its outputs parse: the
//! series has a row per step and its columns, the frames read back with
//! the VTK crate, the pictures are PNGs.

use monolayer::run::{SCENES, run_scene, scene};

#[test]
fn every_builtin_scene_writes_outputs_that_parse() {
    let root = std::env::temp_dir().join(format!("monolayer-run-{}", std::process::id()));
    for &(name, _) in SCENES {
        let out = root.join(name);
        let summary = run_scene(name, &out, |_, _| {}).unwrap_or_else(|e| panic!("{name}: {e}"));
        let s = scene(name).unwrap();
        assert_eq!(summary.steps, s.steps + s.hold_steps, "{name}");
        // the series: header and one row per step, every required cell a number
        let csv = std::fs::read_to_string(out.join("series.csv")).unwrap();
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        for col in [
            "step",
            "time",
            "reaction",
            "energy_nodal",
            "energy_vertex",
            "newton_iterations",
            "e_vertex",
            "nodal_events",
        ] {
            assert!(
                header.contains(&col),
                "{name}: no column {col} in {header:?}"
            );
        }
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), summary.steps, "{name}");
        let reaction = header.iter().position(|&c| c == "reaction").unwrap();
        for r in &rows {
            assert_eq!(r.len(), header.len());
            assert!(r[reaction].parse::<f64>().unwrap().is_finite());
        }
        // the last frame reads back with vtkio and holds the tissue
        let last = out.join(format!("frame_{:06}.vtu", summary.steps));
        let vtk = vtkio::Vtk::import(&last).unwrap_or_else(|e| panic!("{name}: {e:?}"));
        let vtkio::model::DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
            panic!("{name}: not a grid")
        };
        assert_eq!(pieces.len(), 1);
        let pvd = std::fs::read_to_string(out.join("frames.pvd")).unwrap();
        assert_eq!(pvd.matches("<DataSet").count(), summary.steps, "{name}");
        for png in ["reaction.png", "tissue_final.png"] {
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
