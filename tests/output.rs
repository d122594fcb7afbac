//! The files a run writes: CSV series, JSON summaries, VTK frames with
//! their `.pvd` collection, PNG/SVG pictures — written, read back, and
//! checked for the errors they must give.

use monolayer::output::{
    Colouring, Column, DEFAULT_PLOT_SIZE, Field, Frame, FrameError, Mark, OutputError, PvdWriter,
    SeriesWriter, TissueFigure, piece_file, plot_frame, plot_series, plot_series_with_events,
    plot_tissue, write_summary_json, write_vtm,
};
use std::path::{Path, PathBuf};
use vtkio::model::{Attribute, CellType, DataSet, IOBuffer, Piece, VertexNumbers, Vtk};

/// A fresh empty folder for one test.
fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("monolayer-output-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Values that do not survive a short decimal print: exact round trips
/// need every digit.
const AWKWARD: [f64; 7] = [
    0.1 + 0.2,
    1.0 / 3.0,
    -2.0 / 7.0,
    1e-300,
    -2.5e300,
    5e-324,
    123_456_789.123_456_78,
];

/// Four nodes on a 2×2 grid joined by five nodal bars (a triangulated
/// square); six vertices making two square cells side by side, joined by
/// seven vertex bars.
fn synthetic() -> Frame {
    Frame {
        time: 0.1 + 0.2,
        nodes: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ],
        nodal_bars: vec![[0, 1], [1, 3], [3, 2], [2, 0], [0, 3]],
        vertices: vec![
            [-0.5, -0.5, 0.0],
            [0.5, -0.5, 0.0],
            [1.0 / 3.0 + 1.0, -0.5, 0.0],
            [-0.5, 0.5, 0.0],
            [0.5, 0.5, 0.0],
            [1.5, 0.5, 0.0],
        ],
        vertex_bars: vec![[0, 1], [1, 2], [2, 5], [5, 4], [4, 3], [3, 0], [1, 4]],
        cells: vec![vec![0, 1, 4, 3], vec![1, 2, 5, 4]],
        tetrahedra: Vec::new(),
        nodal_bar_fields: vec![
            Field::new("strain", AWKWARD[..5].to_vec()),
            Field::new("tension", vec![1.0, 2.0, 3.0, 4.0, 5.0]),
        ],
        vertex_bar_fields: vec![Field::new(
            "tension",
            vec![10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0],
        )],
        cell_fields: vec![
            Field::new("area change", vec![AWKWARD[5], AWKWARD[6]]),
            Field::integer("cell id", [0, 1]),
        ],
        vertex_fields: vec![Field::flag(
            "relaxed",
            [true, false, true, false, false, true],
        )],
        node_fields: vec![
            Field::flag("boundary", [true, true, false, true]),
            Field::vectors(
                "displacement",
                &[[0.0; 3], [AWKWARD[0], 0.0, 0.0], [0.0; 3], [0.0, -1.0, 2.0]],
            ),
        ],
        supports: vec![0, 2],
        support_fields: vec![Field::vectors(
            "reaction",
            &[[-1.5, 0.0, 0.0], [AWKWARD[1], 2.0, 0.0]],
        )],
    }
}

/// A tissue-like frame: nodes on a jittered `m × m` grid joined by the
/// grid's bars, a vertex at the centroid of each grid square, and a quad
/// cell around each interior node (field `area change`).
fn tissue(m: usize) -> Frame {
    let jitter = |i: usize, j: usize, s: u64| {
        let h = (i as u64 * 73_856_093) ^ (j as u64 * 19_349_663) ^ (s * 83_492_791);
        ((h % 1000) as f64 / 1000.0 - 0.5) * 0.2
    };
    let node = |i: usize, j: usize| i * m + j;
    let mut f = Frame {
        time: 1.0,
        ..Frame::default()
    };
    for i in 0..m {
        for j in 0..m {
            f.nodes
                .push([j as f64 + jitter(i, j, 1), i as f64 + jitter(i, j, 2), 0.0]);
        }
    }
    for i in 0..m {
        for j in 0..m {
            if j + 1 < m {
                f.nodal_bars
                    .push([node(i, j) as u32, node(i, j + 1) as u32]);
            }
            if i + 1 < m {
                f.nodal_bars
                    .push([node(i, j) as u32, node(i + 1, j) as u32]);
            }
        }
    }
    // A vertex at the centre of each grid square.
    let q = m - 1;
    let vert = |i: usize, j: usize| (i * q + j) as u32;
    for i in 0..q {
        for j in 0..q {
            let c = [
                node(i, j),
                node(i, j + 1),
                node(i + 1, j),
                node(i + 1, j + 1),
            ];
            let mut p = [0.0, 0.0, 0.0];
            for k in c {
                p[0] += 0.25 * f.nodes[k][0];
                p[1] += 0.25 * f.nodes[k][1];
            }
            f.vertices.push(p);
            if j + 1 < q {
                f.vertex_bars.push([vert(i, j), vert(i, j + 1)]);
            }
            if i + 1 < q {
                f.vertex_bars.push([vert(i, j), vert(i + 1, j)]);
            }
        }
    }
    // A cell around each interior node, counter-clockwise.
    let mut area = Vec::new();
    for i in 1..q {
        for j in 1..q {
            let poly = vec![
                vert(i - 1, j - 1),
                vert(i - 1, j),
                vert(i, j),
                vert(i, j - 1),
            ];
            let mut a = 0.0;
            for k in 0..4 {
                let (p, r) = (
                    f.vertices[poly[k] as usize],
                    f.vertices[poly[(k + 1) % 4] as usize],
                );
                a += 0.5 * (p[0] * r[1] - r[0] * p[1]);
            }
            area.push(a - 1.0);
            f.cells.push(poly);
        }
    }
    f.cell_fields.push(Field::new("area change", area));
    f
}

fn piece(path: &Path) -> vtkio::model::UnstructuredGridPiece {
    let vtk = Vtk::import(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    match vtk.data {
        DataSet::UnstructuredGrid { mut pieces, .. } => {
            assert_eq!(pieces.len(), 1);
            match pieces.remove(0) {
                Piece::Inline(p) => *p,
                other => panic!("not an inline piece: {other:?}"),
            }
        }
        other => panic!("not an unstructured grid: {other:?}"),
    }
}

fn array(attributes: &[Attribute], name: &str) -> IOBuffer {
    attributes
        .iter()
        .find_map(|a| match a {
            Attribute::DataArray(d) if d.name == name => Some(d.data.clone()),
            _ => None,
        })
        .unwrap_or_else(|| panic!("no array `{name}`"))
}

fn f64s(buf: IOBuffer) -> Vec<f64> {
    match buf {
        IOBuffer::F64(v) => v,
        other => panic!("not Float64: {other:?}"),
    }
}

fn i32s(buf: IOBuffer) -> Vec<i32> {
    match buf {
        IOBuffer::I32(v) => v,
        other => panic!("not Int32: {other:?}"),
    }
}

/// Every array of `attributes` with its number of components and values.
fn shapes(attributes: &[Attribute]) -> Vec<(String, u32, usize)> {
    attributes
        .iter()
        .map(|a| match a {
            Attribute::DataArray(d) => {
                let n = d.data.clone().cast_into::<f64>().unwrap();
                assert!(n.iter().all(|x| x.is_finite()), "{}", d.name);
                let components = match d.elem {
                    vtkio::model::ElementType::Generic(c) => c,
                    ref other => panic!("{}: {other:?}", d.name),
                };
                (d.name.clone(), components, n.len())
            }
            other => panic!("not a data array: {other:?}"),
        })
        .collect()
}

fn connectivity(p: &vtkio::model::UnstructuredGridPiece) -> Vec<u64> {
    match p.cells.cell_verts.clone() {
        VertexNumbers::XML { connectivity, .. } => connectivity,
        legacy => legacy.into_xml().0,
    }
}

#[test]
fn a_multiblock_holds_one_piece_per_kind_each_field_on_its_own_elements() {
    let dir = scratch("vtm");
    let frame = synthetic();
    let path = dir.join("frame.vtm");
    let written = write_vtm(&path, &frame).unwrap();
    assert_eq!(
        written,
        ["nodes", "nodal_bars", "vertex_bars", "cells", "supports"],
        "no tetrahedra, so no such piece"
    );
    let xml = std::fs::read_to_string(&path).unwrap();
    assert!(xml.contains("type=\"vtkMultiBlockDataSet\""), "{xml}");
    let blocks = parse_datasets(&xml);
    for (k, (attrs, name)) in blocks.iter().zip(&written).enumerate() {
        let get = |key: &str| attrs.iter().find(|(a, _)| a == key).unwrap().1.clone();
        assert_eq!(get("index"), k.to_string());
        assert_eq!(get("name"), *name);
        assert_eq!(dir.join(get("file")), piece_file(&path, name));
    }
    let read = |name: &str| piece(&piece_file(&path, name));
    let flat = |p: &[[f64; 3]]| p.iter().flatten().copied().collect::<Vec<f64>>();

    // nodes: a VTK_VERTEX per node; the node fields as point data, the
    // flag as Int32, the displacement a 3-vector read back exactly
    let nodes = read("nodes");
    assert_eq!(f64s(nodes.points.clone()), flat(&frame.nodes));
    assert_eq!(nodes.cells.types, [CellType::Vertex; 4]);
    assert_eq!(i32s(array(&nodes.data.point, "boundary")), [1, 1, 0, 1]);
    assert_eq!(
        f64s(array(&nodes.data.point, "displacement")),
        frame.node_fields[1].values
    );
    assert_eq!(
        shapes(&nodes.data.point),
        [("boundary".into(), 1, 4), ("displacement".into(), 3, 12)]
    );
    assert!(nodes.data.cell.is_empty());

    // nodal bars: lines over the nodes, only their own fields
    let bars = read("nodal_bars");
    assert_eq!(f64s(bars.points.clone()), flat(&frame.nodes));
    assert_eq!(bars.cells.types, [CellType::Line; 5]);
    assert_eq!(&connectivity(&bars)[..4], &[0, 1, 1, 3]);
    assert_eq!(
        f64s(array(&bars.data.cell, "strain")),
        &AWKWARD[..5],
        "bit-exact round trip"
    );
    assert_eq!(
        shapes(&bars.data.cell),
        [("strain".into(), 1, 5), ("tension".into(), 1, 5)]
    );

    // vertex bars: lines over the vertices (indices from 0), their tension
    let vbars = read("vertex_bars");
    assert_eq!(f64s(vbars.points.clone()), flat(&frame.vertices));
    assert_eq!(&connectivity(&vbars)[..2], &[0, 1]);
    assert_eq!(
        f64s(array(&vbars.data.cell, "tension")),
        [10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0]
    );
    assert_eq!(
        i32s(array(&vbars.data.point, "relaxed")),
        [1, 0, 1, 0, 0, 1]
    );

    // cells: polygons over the vertices, the integer id as Int32
    let cells = read("cells");
    assert_eq!(cells.cells.types, [CellType::Polygon; 2]);
    assert_eq!(connectivity(&cells), [0, 1, 4, 3, 1, 2, 5, 4]);
    assert_eq!(f64s(array(&cells.data.cell, "area change")), &AWKWARD[5..7]);
    assert_eq!(i32s(array(&cells.data.cell, "cell id")), [0, 1]);
    assert_eq!(cells.data.cell.len(), 2);
    // the topology declared signed, as VTK writes it (meshio's polygon
    // reader computes with it in signed arithmetic)
    for name in written.iter().map(|n| piece_file(&path, n)) {
        let xml = std::fs::read_to_string(&name).unwrap();
        for array in ["connectivity", "offsets"] {
            assert!(
                xml.contains(&format!(r#"type="Int64" Name="{array}""#))
                    && !xml.contains(&format!(r#"type="UInt64" Name="{array}""#)),
                "{}: {array}",
                name.display()
            );
        }
    }

    // supports: the supported nodes' positions and their reactions
    let supports = read("supports");
    assert_eq!(
        f64s(supports.points.clone()),
        flat(&[frame.nodes[0], frame.nodes[2]])
    );
    assert_eq!(
        f64s(array(&supports.data.point, "reaction")),
        frame.support_fields[0].values
    );
}

#[test]
fn an_empty_frame_and_a_bars_only_frame_are_valid_multiblocks() {
    let dir = scratch("vtm-empty");
    assert!(
        write_vtm(dir.join("empty.vtm"), &Frame::default())
            .unwrap()
            .is_empty()
    );
    assert!(parse_datasets(&std::fs::read_to_string(dir.join("empty.vtm")).unwrap()).is_empty());

    let bars = Frame {
        nodes: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]],
        nodal_bars: vec![[0, 1]],
        ..Frame::default()
    };
    let path = dir.join("bars.vtm");
    assert_eq!(write_vtm(&path, &bars).unwrap(), ["nodes", "nodal_bars"]);
    let p = piece(&piece_file(&path, "nodal_bars"));
    assert_eq!(p.num_points(), 2);
    assert_eq!(p.cells.types, [CellType::Line]);
}

/// A minimal XML check: tags nest and close; returns the attributes of
/// every `DataSet` tag (of a `.pvd` or a `.vtm`).
fn parse_datasets(xml: &str) -> Vec<Vec<(String, String)>> {
    let mut stack: Vec<String> = Vec::new();
    let mut datasets = Vec::new();
    let mut rest = xml;
    while let Some(start) = rest.find('<') {
        let end = rest[start..].find('>').expect("unclosed tag") + start;
        let tag = &rest[start + 1..end];
        rest = &rest[end + 1..];
        if tag.starts_with('?') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(name.trim()),
                "mismatched </{name}>"
            );
            continue;
        }
        let self_closing = tag.ends_with('/');
        let tag = tag.trim_end_matches('/');
        let name = tag.split_whitespace().next().unwrap().to_string();
        let mut attributes = Vec::new();
        let mut attrs = tag[name.len()..].trim();
        while !attrs.is_empty() {
            let eq = attrs.find("=\"").expect("attribute without a quoted value");
            let key = attrs[..eq].trim().to_string();
            let close = attrs[eq + 2..].find('"').expect("unterminated value") + eq + 2;
            attributes.push((key, attrs[eq + 2..close].to_string()));
            attrs = attrs[close + 1..].trim();
        }
        if name == "DataSet" {
            assert!(self_closing);
            datasets.push(attributes);
        }
        if !self_closing {
            stack.push(name);
        }
    }
    assert!(stack.is_empty(), "unclosed: {stack:?}");
    datasets
}

#[test]
fn pvd_lists_every_frame_with_its_time() {
    let dir = scratch("pvd");
    let mut pvd = PvdWriter::new(dir.join("frames.pvd"));
    let times = [0.0, 0.1, 0.1 + 0.2, 1e-7];
    for (k, &t) in times.iter().enumerate() {
        let frame = Frame {
            time: t,
            ..synthetic()
        };
        let name = PvdWriter::frame_name("frame", k);
        let vtm = pvd.write_frame(&name, &frame).unwrap();
        assert_eq!(vtm, dir.join(&name));
        assert_eq!(piece(&piece_file(&vtm, "cells")).num_points(), 6);
    }
    let xml = std::fs::read_to_string(dir.join("frames.pvd")).unwrap();
    assert!(xml.contains("type=\"Collection\""), "{xml}");
    let datasets = parse_datasets(&xml);
    assert_eq!(datasets.len(), times.len());
    for (k, (attrs, &t)) in datasets.iter().zip(&times).enumerate() {
        let get = |key: &str| {
            attrs
                .iter()
                .find(|(a, _)| a == key)
                .map(|(_, v)| v.clone())
                .unwrap_or_else(|| panic!("no {key} in {attrs:?}"))
        };
        assert_eq!(get("file"), format!("frame_{k:06}.vtm"));
        assert!(dir.join(get("file")).is_file());
        assert_eq!(get("timestep").parse::<f64>().unwrap(), t, "exact time");
    }

    // A non-finite time is refused, and a name is escaped.
    assert!(pvd.add(f64::NAN, "x.vtm").is_err());
    pvd.add(2.0, "a&b.vtm").unwrap();
    pvd.write().unwrap();
    let xml = std::fs::read_to_string(dir.join("frames.pvd")).unwrap();
    assert!(xml.contains("file=\"a&amp;b.vtm\""));
    assert_eq!(parse_datasets(&xml).len(), 5);
}

#[test]
fn csv_round_trips_exactly() {
    let dir = scratch("csv");
    let path = dir.join("series.csv");
    let mut w = SeriesWriter::create(&path, ["step", "time", "reaction"]).unwrap();
    let rows: Vec<[f64; 3]> = (0..AWKWARD.len())
        .map(|k| [k as f64, AWKWARD[k], -AWKWARD[(k + 3) % AWKWARD.len()]])
        .collect();
    for r in &rows {
        w.row(r).unwrap();
    }
    assert_eq!(w.rows(), rows.len());
    w.finish().unwrap();

    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("step,time,reaction"));
    let back: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|c| c.parse::<f64>().unwrap()).collect())
        .collect();
    let rows: Vec<Vec<f64>> = rows.iter().map(|r| r.to_vec()).collect();
    assert_eq!(back, rows, "bit-exact");
}

#[test]
fn csv_refuses_nan_naming_column_and_row_unless_optional() {
    let dir = scratch("csv-nan");
    let path = dir.join("series.csv");
    let mut w = SeriesWriter::create(
        &path,
        [
            Column::required("step"),
            Column::optional("wound area ratio"),
            Column::required("reaction"),
        ],
    )
    .unwrap();
    w.row(&[0.0, 1.0, 0.5]).unwrap();
    let e = w.row(&[1.0, 0.9, f64::NAN]).unwrap_err();
    match &e {
        OutputError::NonFinite { column, row, .. } => {
            assert_eq!(column, "reaction");
            assert_eq!(*row, 1);
        }
        other => panic!("{other:?}"),
    }
    let msg = e.to_string();
    assert!(msg.contains("`reaction`") && msg.contains("row 1"), "{msg}");
    assert!(msg.contains(&path.display().to_string()), "{msg}");
    let e = w.row(&[1.0, 0.9, f64::INFINITY]).unwrap_err().to_string();
    assert!(e.contains("inf"), "{e}");

    // Optional: NaN (or None) is an empty cell.
    w.row(&[1.0, f64::NAN, 0.25]).unwrap();
    w.row_with(&[Some(2.0), None, Some(0.125)]).unwrap();
    assert!(
        w.row_with(&[None, None, Some(1.0)]).is_err(),
        "step required"
    );
    // A row of the wrong width is refused.
    assert!(w.row(&[1.0, 2.0]).is_err());
    w.finish().unwrap();
    assert_eq!(
        std::fs::read_to_string(&path).unwrap(),
        "step,wound area ratio,reaction\n0.0,1.0,0.5\n1.0,,0.25\n2.0,,0.125\n"
    );

    // A bad header is refused before anything is written.
    assert!(SeriesWriter::create(dir.join("dup.csv"), ["a", "a"]).is_err());
    assert!(SeriesWriter::create(dir.join("none.csv"), Vec::<Column>::new()).is_err());
}

#[test]
fn summary_json_reads_back() {
    let dir = scratch("json");
    let value = serde_json::json!({
        "scene": "S5",
        "reaction": [0.0, 0.1 + 0.2],
        "converged": true,
    });
    write_summary_json(dir.join("summary.json"), &value).unwrap();
    let back: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(back, value);
}

/// The width and height in a PNG's IHDR chunk (after checking the
/// signature).
fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert!(bytes.len() > 24, "{} is too short", path.display());
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |k: usize| u32::from_be_bytes(bytes[k..k + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn plot_series_writes_a_png_of_the_requested_size() {
    let dir = scratch("plot-series");
    let curve = |f: fn(f64) -> f64| {
        (0..=60)
            .map(|k| (k as f64 / 60.0 * 0.3, f(k as f64 / 60.0)))
            .collect::<Vec<_>>()
    };
    let series = [
        ("k_V = 0", curve(|t| 0.8 * t)),
        ("k_V = 0.5", curve(|t| t + 0.3 * t * t)),
        ("k_V = 1", curve(|t| 1.2 * t + 0.8 * t * t)),
    ];
    let path = dir.join("reaction.png");
    plot_series(
        &path,
        "Reaction of the pulled side",
        "stretch",
        "reaction",
        &series,
        (900, 600),
    )
    .unwrap();
    assert_eq!(png_size(&path), (900, 600));
    // Lines, text and a legend: far from a blank picture (~3 kB).
    assert!(std::fs::metadata(&path).unwrap().len() > 15_000);

    let svg = dir.join("reaction.svg");
    plot_series(
        &svg,
        "Reaction",
        "stretch",
        "reaction",
        &series,
        DEFAULT_PLOT_SIZE,
    )
    .unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg") && text.contains("Reaction") && text.contains("k_V = 0.5"));
}

#[test]
fn degenerate_series_still_make_a_picture() {
    let dir = scratch("plot-degenerate");
    let flat = [("flat", vec![(0.0, 2.0), (1.0, 2.0), (2.0, 2.0)])];
    plot_series(dir.join("flat.png"), "flat", "t", "y", &flat, (400, 300)).unwrap();
    assert_eq!(png_size(&dir.join("flat.png")), (400, 300));

    let point = [("one point", vec![(1.0, 0.0)])];
    plot_series(dir.join("point.png"), "point", "t", "y", &point, (400, 300)).unwrap();
    assert_eq!(png_size(&dir.join("point.png")), (400, 300));

    let none: [(&str, Vec<(f64, f64)>); 0] = [];
    plot_series(dir.join("none.png"), "nothing", "t", "y", &none, (400, 300)).unwrap();
    assert_eq!(png_size(&dir.join("none.png")), (400, 300));
    let empty = [("empty", Vec::new()), ("", Vec::new())];
    plot_series(dir.join("empty.png"), "empty", "t", "y", &empty, (400, 300)).unwrap();
    assert_eq!(png_size(&dir.join("empty.png")), (400, 300));

    let nan = [("reaction", vec![(0.0, 1.0), (1.0, f64::NAN)])];
    let e = plot_series(dir.join("nan.png"), "nan", "t", "y", &nan, (400, 300))
        .unwrap_err()
        .to_string();
    assert!(e.contains("`reaction`") && e.contains("point 1"), "{e}");
    assert!(
        !dir.join("nan.png").exists(),
        "nothing written for bad data"
    );

    let e = plot_series(dir.join("tiny.png"), "t", "t", "y", &flat, (0, 0)).unwrap_err();
    assert!(matches!(e, OutputError::Invalid { .. }), "{e}");
    let e = plot_series(dir.join("plot.jpg"), "t", "t", "y", &flat, (400, 300)).unwrap_err();
    assert!(e.to_string().contains(".png"), "{e}");
}

#[test]
fn plot_frame_draws_the_tissue() {
    let dir = scratch("plot-frame");
    let frame = tissue(9);
    let path = dir.join("tissue.png");
    plot_frame(
        &path,
        &frame,
        Some("area change"),
        "Tissue at t = 1",
        (800, 700),
    )
    .unwrap();
    assert_eq!(png_size(&path), (800, 700));
    assert!(std::fs::metadata(&path).unwrap().len() > 15_000);

    plot_frame(dir.join("plain.png"), &frame, None, "plain", (500, 500)).unwrap();
    assert_eq!(png_size(&dir.join("plain.png")), (500, 500));
    plot_frame(
        dir.join("tissue.svg"),
        &frame,
        Some("area change"),
        "svg",
        (500, 500),
    )
    .unwrap();

    // A uniform field (zero range), an empty frame: still pictures.
    let mut uniform = synthetic();
    uniform.cell_fields[0].values = vec![0.5, 0.5];
    plot_frame(
        dir.join("uniform.png"),
        &uniform,
        Some("area change"),
        "uniform",
        (400, 400),
    )
    .unwrap();
    assert_eq!(png_size(&dir.join("uniform.png")), (400, 400));
    plot_frame(
        dir.join("empty.png"),
        &Frame::default(),
        None,
        "empty",
        (400, 400),
    )
    .unwrap();
    assert_eq!(png_size(&dir.join("empty.png")), (400, 400));

    // A field the frame lacks is named, with those it has.
    let e = plot_frame(dir.join("x.png"), &frame, Some("pressure"), "x", (400, 400))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`pressure`") && e.contains("`area change`"),
        "{e}"
    );
}

/// The RGB pixels of a PNG, row by row, and its width.
fn pixels(path: &Path) -> (Vec<[u8; 3]>, usize) {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let px = buf[..info.buffer_size()]
        .chunks(channels)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    (px, info.width as usize)
}

/// [`tissue`] wounded: its central cell ablated, the vertex bars around it
/// the wound ring, every bar with a tension, cells with signed area
/// changes (one exactly 0).
fn wounded(m: usize) -> (Frame, usize) {
    let mut f = tissue(m);
    let centre = f.cells.len() / 2;
    f.cell_fields[0].values = (0..f.cells.len())
        .map(|c| {
            if c == 0 {
                0.0
            } else {
                0.4 * ((c as f64) * 1.3).sin()
            }
        })
        .collect();
    f.cell_fields.push(Field::flag(
        "ablated",
        (0..f.cells.len()).map(|c| c == centre),
    ));
    let ring = f.cells[centre].clone();
    f.vertex_bar_fields.push(Field::flag(
        "wound_ring",
        f.vertex_bars
            .iter()
            .map(|b| ring.contains(&b[0]) && ring.contains(&b[1])),
    ));
    let vb = f.vertex_bars.len();
    f.vertex_bar_fields.push(Field::new(
        "tension",
        (0..vb).map(|k| 1.0 + (k % 7) as f64).collect(),
    ));
    f.nodal_bar_fields
        .push(Field::new("tension", vec![0.5; f.nodal_bars.len()]));
    (f, centre)
}

/// The figure of the wound: hatching inside the ablated cell and nowhere
/// else, the magenta ring around it and only there, white at zero area
/// change, red for growth and blue for shrinkage; SVG too.
#[test]
fn a_tissue_figure_marks_the_wound_and_colours_each_network() {
    let dir = scratch("figure");
    let (frame, centre) = wounded(9);
    let figure = TissueFigure {
        title: "wounded",
        cells: Some(Colouring::centred("area change", "cells: A/A0 − 1")),
        nodal_bars: Some(Colouring::new("tension", "nodal-bar tension (E/ℓ)")),
        vertex_bars: Some(Colouring::new("tension", "vertex-bar tension (E/ℓ)")),
        hatched: Some(Mark {
            field: "ablated",
            legend: "ablated cells",
        }),
        outlined: Some(Mark {
            field: "wound_ring",
            legend: "wound ring",
        }),
        excluded: None,
    };
    let path = dir.join("wound.png");
    let view = plot_tissue(&path, &frame, &figure, (1000, 700)).unwrap();
    let (px, width) = pixels(&path);
    let at = |(x, y): (i32, i32)| px[y as usize * width + x as usize];
    const HATCH: [u8; 3] = [60, 60, 60];
    const OUTLINE: [u8; 3] = [255, 0, 255];
    // a cell's centroid, and a window of 0.3 cell sizes about it
    let centroid = |c: usize| {
        let corners = &frame.cells[c];
        let n = corners.len() as f64;
        let (x, y) = corners.iter().fold((0.0, 0.0), |(x, y), &v| {
            let p = frame.vertices[v as usize];
            (x + p[0] / n, y + p[1] / n)
        });
        (x, y)
    };
    let half = (0.3 * view.scale()) as i32;
    assert!(half >= 10, "cells on screen: {half}");
    let window = |c: usize| {
        let (x, y) = centroid(c);
        let (cx, cy) = view.pixel(x, y);
        let mut colours = Vec::new();
        for dy in -half..=half {
            for dx in -half..=half {
                colours.push(at((cx + dx, cy + dy)));
            }
        }
        colours
    };
    let count = |colours: &[[u8; 3]], c: [u8; 3]| colours.iter().filter(|&&p| p == c).count();
    let inside = window(centre);
    assert!(
        count(&inside, HATCH) > 20,
        "hatched: {}",
        count(&inside, HATCH)
    );
    for c in (0..frame.cells.len()).filter(|&c| c != centre) {
        assert_eq!(count(&window(c), HATCH), 0, "cell {c} is not ablated");
    }
    // the ring: magenta only along the wound's edges
    let ring: Vec<(i32, i32)> = frame.cells[centre]
        .iter()
        .map(|&v| {
            let p = frame.vertices[v as usize];
            view.pixel(p[0], p[1])
        })
        .collect();
    let (x0, x1) = (
        ring.iter().map(|p| p.0).min().unwrap(),
        ring.iter().map(|p| p.0).max().unwrap(),
    );
    let (y0, y1) = (
        ring.iter().map(|p| p.1).min().unwrap(),
        ring.iter().map(|p| p.1).max().unwrap(),
    );
    // below the legend (its swatch is magenta too)
    let top = frame
        .nodes
        .iter()
        .map(|p| view.pixel(p[0], p[1]).1)
        .min()
        .unwrap()
        - 10;
    let mut near = 0;
    for (k, p) in px.iter().enumerate() {
        if *p == OUTLINE {
            let (x, y) = ((k % width) as i32, (k / width) as i32);
            if y > top {
                assert!(
                    (x0 - 6..=x1 + 6).contains(&x) && (y0 - 6..=y1 + 6).contains(&y),
                    "magenta at ({x}, {y}), away from the wound [{x0}, {x1}] × [{y0}, {y1}]"
                );
                near += 1;
            }
        }
    }
    assert!(near > 100, "the ring is drawn: {near} pixels");
    // diverging: white at 0, red above, blue below (sampled off the bars)
    let sample = |c: usize| {
        let (x, y) = centroid(c);
        at(view.pixel(x + 0.2, y + 0.2))
    };
    assert_eq!(sample(0), [247, 247, 247], "zero area change is white");
    let values = &frame.cell_fields[0].values;
    let (up, down) = (
        (1..values.len())
            .find(|&c| values[c] > 0.3 && c != centre)
            .unwrap(),
        (1..values.len())
            .find(|&c| values[c] < -0.3 && c != centre)
            .unwrap(),
    );
    let (r, b) = (sample(up), sample(down));
    assert!(r[0] > r[2] + 40, "growth is red: {r:?}");
    assert!(b[2] > b[0] + 40, "shrinkage is blue: {b:?}");
    // the vertex bars follow their tension on viridis (1 … 7 here): at
    // the midpoint of a least-tense bar its dark purple end, of a most
    // tense one its yellow end, and never the other (ring bars, magenta,
    // left out)
    let tension = &frame.vertex_bar_fields[1].values;
    let in_ring = &frame.vertex_bar_fields[0].values;
    let midpoint = |b: usize| {
        let [p, q] = frame.vertex_bars[b].map(|v| frame.vertices[v as usize]);
        let (cx, cy) = view.pixel(0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1]));
        (-1..=1)
            .flat_map(|dy| (-1..=1).map(move |dx| (cx + dx, cy + dy)))
            .map(at)
            .collect::<Vec<_>>()
    };
    let near = |c: [u8; 3], target: [u8; 3]| {
        c.iter()
            .zip(target)
            .all(|(&a, b)| (i32::from(a) - i32::from(b)).abs() <= 12)
    };
    const LOW: [u8; 3] = [68, 1, 84];
    const HIGH: [u8; 3] = [253, 231, 37];
    let (mut lows, mut highs) = (0, 0);
    for b in (0..tension.len()).filter(|&b| in_ring[b] == 0.0) {
        let colours = midpoint(b);
        let (low, high) = (
            colours.iter().any(|&c| near(c, LOW)),
            colours.iter().any(|&c| near(c, HIGH)),
        );
        if tension[b] == 1.0 {
            assert!(low && !high, "bar {b} (tension 1): {colours:?}");
            lows += 1;
        } else if tension[b] == 7.0 {
            assert!(high && !low, "bar {b} (tension 7): {colours:?}");
            highs += 1;
        }
    }
    assert!(
        lows >= 5 && highs >= 5,
        "{lows} low and {highs} high bars checked"
    );
    // not a blank picture: many colours (three colour bars, two networks)
    let mut distinct = px.clone();
    distinct.sort_unstable();
    distinct.dedup();
    assert!(distinct.len() > 200, "{} colours", distinct.len());

    // SVG: the same figure as vector graphics
    let svg = dir.join("wound.svg");
    plot_tissue(&svg, &frame, &figure, (1000, 700)).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
    assert!(text.to_ascii_uppercase().contains("#FF00FF"), "the ring");
    assert!(text.matches("<polygon").count() >= frame.cells.len());

    // a mark or colouring of a field the frame lacks is named
    let bad = TissueFigure {
        outlined: Some(Mark {
            field: "ring",
            legend: "",
        }),
        ..figure
    };
    let e = plot_tissue(dir.join("bad.png"), &frame, &bad, (400, 400))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`ring`") && e.contains("vertex bars") && e.contains("`wound_ring`"),
        "{e}"
    );
}

/// Events are dashed lines in the plot's range, and a non-finite one is
/// an error.
#[test]
fn a_series_plot_marks_its_events() {
    let dir = scratch("events");
    let line = [("r", vec![(0.0, 1.0), (1.0, 2.0), (2.0, 0.5)])];
    let plain = dir.join("plain.png");
    let marked = dir.join("marked.png");
    plot_series(&plain, "t", "x", "y", &line, (600, 400)).unwrap();
    plot_series_with_events(&marked, "t", "x", "y", &line, &[(1.5, "ring")], (600, 400)).unwrap();
    let (a, _) = pixels(&plain);
    let (b, _) = pixels(&marked);
    let grey = |p: &[u8; 3]| *p == [110, 110, 110];
    let (a, b) = (
        a.iter().filter(|p| grey(p)).count(),
        b.iter().filter(|p| grey(p)).count(),
    );
    assert!(
        a < 20 && b > a + 100,
        "the dashed line and its label: {a} → {b}"
    );
    let e = plot_series_with_events(
        dir.join("x.png"),
        "t",
        "x",
        "y",
        &line,
        &[(f64::NAN, "ring")],
        (600, 400),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("`ring`"), "{e}");
}

#[test]
fn writing_into_a_missing_folder_names_the_path() {
    let dir = scratch("missing").join("no such folder");
    let check = |e: OutputError, file: &str| {
        let path = dir.join(file);
        assert!(matches!(e, OutputError::Io { .. }), "{e:?}");
        assert_eq!(e.path(), path);
        assert!(e.to_string().contains(&path.display().to_string()), "{e}");
    };
    check(
        write_vtm(dir.join("f.vtm"), &synthetic()).unwrap_err(),
        "f_nodes.vtu",
    );
    check(
        SeriesWriter::create(dir.join("s.csv"), ["a"]).unwrap_err(),
        "s.csv",
    );
    check(
        write_summary_json(dir.join("s.json"), &serde_json::json!({})).unwrap_err(),
        "s.json",
    );
    check(
        PvdWriter::new(dir.join("f.pvd")).write().unwrap_err(),
        "f.pvd",
    );
    let series = [("a", vec![(0.0, 1.0), (1.0, 2.0)])];
    check(
        plot_series(dir.join("p.png"), "t", "x", "y", &series, (300, 200)).unwrap_err(),
        "p.png",
    );
    check(
        plot_frame(dir.join("f.png"), &synthetic(), None, "t", (300, 200)).unwrap_err(),
        "f.png",
    );
}

#[test]
fn a_field_of_the_wrong_length_is_named() {
    let dir = scratch("length");
    let mut frame = synthetic();
    frame.nodal_bar_fields[0].values.pop();
    let e = write_vtm(dir.join("f.vtm"), &frame).unwrap_err();
    match &e {
        OutputError::Frame {
            source:
                FrameError::FieldLength {
                    field,
                    elements,
                    expected,
                    found,
                },
            ..
        } => {
            assert_eq!(field, "strain");
            assert_eq!(*elements, "nodal bars");
            assert_eq!((*expected, *found), (5, 4));
        }
        other => panic!("{other:?}"),
    }
    let msg = e.to_string();
    assert!(msg.contains("`strain`") && msg.contains("f.vtm"), "{msg}");
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "nothing written for a bad frame"
    );

    let mut frame = synthetic();
    frame.cell_fields[1].values.push(2.0);
    let e = plot_frame(dir.join("f.png"), &frame, Some("cell id"), "t", (300, 300))
        .unwrap_err()
        .to_string();
    assert!(e.contains("`cell id`") && e.contains("cells"), "{e}");

    // A NaN in a field is refused too, naming it.
    let mut frame = synthetic();
    frame.vertex_fields[0].values[3] = f64::NAN;
    let e = write_vtm(dir.join("g.vtm"), &frame)
        .unwrap_err()
        .to_string();
    assert!(e.contains("`relaxed`") && e.contains("index 3"), "{e}");
}

/// Writes sample pictures for a human to look at, when asked:
/// `MONOLAYER_OUTPUT_SAMPLES=/some/folder cargo test --test output samples`.
#[test]
fn samples() {
    let Some(dir) = std::env::var_os("MONOLAYER_OUTPUT_SAMPLES") else {
        return;
    };
    let dir = PathBuf::from(dir);
    std::fs::create_dir_all(&dir).unwrap();
    let curve = |f: fn(f64) -> f64| {
        (0..=60)
            .map(|k| (k as f64 / 200.0, f(k as f64 / 60.0)))
            .collect::<Vec<_>>()
    };
    let series = [
        ("k_V = 0", curve(|t| 0.8 * t)),
        ("k_V = 0.5", curve(|t| t + 0.3 * t * t)),
        ("k_V = 1", curve(|t| 1.2 * t + 0.8 * t * t)),
    ];
    plot_series(
        dir.join("series.png"),
        "Reaction of the pulled side",
        "stretch",
        "reaction",
        &series,
        DEFAULT_PLOT_SIZE,
    )
    .unwrap();
    plot_frame(
        dir.join("tissue.png"),
        &tissue(12),
        Some("area change"),
        "Tissue, cells coloured by area change",
        DEFAULT_PLOT_SIZE,
    )
    .unwrap();
    plot_frame(
        dir.join("synthetic.png"),
        &synthetic(),
        Some("area change"),
        "Synthetic frame",
        (800, 600),
    )
    .unwrap();
    plot_frame(dir.join("plain.png"), &tissue(6), None, "Plain", (600, 600)).unwrap();
    let hybrid = hybrid_frame(&monolayer::tissue::points::perturbed_grid(10, 0.2, 3));
    plot_frame(
        dir.join("hybrid.png"),
        &hybrid,
        Some("area"),
        "Hybrid tissue (S5 geometry), cells coloured by area",
        DEFAULT_PLOT_SIZE,
    )
    .unwrap();
    write_vtm(dir.join("hybrid.vtm"), &hybrid).unwrap();
    let flat = [("flat", vec![(0.0, 2.0), (1.0, 2.0), (2.0, 2.0)])];
    plot_series(dir.join("flat.png"), "flat", "t", "y", &flat, (500, 350)).unwrap();
    let none: [(&str, Vec<(f64, f64)>); 0] = [];
    plot_series(dir.join("none.png"), "nothing", "t", "y", &none, (500, 350)).unwrap();
}

/// The hybrid frame of `points` at rest, from the project's topology: a
/// vertex at each triangle's barycentre, vertex bars across interior
/// edges, a cell per interior node (the ring of its triangles).
fn hybrid_frame(points: &[[f64; 2]]) -> Frame {
    let topo =
        monolayer::topology::Topology::build(points, monolayer::topology::DEFAULT_TOL_R).unwrap();
    let vertices: Vec<[f64; 2]> = topo
        .triangles()
        .iter()
        .map(|t| {
            let p = t.map(|n| points[n as usize]);
            [
                (p[0][0] + p[1][0] + p[2][0]) / 3.0,
                (p[0][1] + p[1][1] + p[2][1]) / 3.0,
            ]
        })
        .collect();
    let cells: Vec<Vec<u32>> = topo.cells().iter().map(|c| c.ring.clone()).collect();
    let area = cells
        .iter()
        .map(|c| {
            (0..c.len())
                .map(|k| {
                    let (p, q) = (
                        vertices[c[k] as usize],
                        vertices[c[(k + 1) % c.len()] as usize],
                    );
                    0.5 * (p[0] * q[1] - q[0] * p[1])
                })
                .sum()
        })
        .collect();
    Frame {
        time: 0.0,
        nodes: points.iter().map(|p| [p[0], p[1], 0.0]).collect(),
        nodal_bars: topo.edges().iter().map(|e| e.nodes).collect(),
        vertex_bars: topo.interior_edges().map(|e| e.triangles).collect(),
        vertices: vertices.iter().map(|p| [p[0], p[1], 0.0]).collect(),
        cell_fields: vec![
            Field::new("area", area),
            Field::new(
                "cell id",
                topo.cells().iter().map(|c| f64::from(c.node)).collect(),
            ),
        ],
        cells,
        ..Frame::default()
    }
}
