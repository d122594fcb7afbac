//! Frames as VTK XML unstructured grids (`.vtu`) and their time collection
//! (`.pvd`) for ParaView.

use super::frame::{Field, Frame};
use super::{OutputError, create, format_f64, io_error};
use std::io::Write;
use std::path::{Path, PathBuf};
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, UnstructuredGridPiece, Version,
    VertexNumbers, Vtk,
};

/// `kind` of a nodal bar (cell data).
const KIND_NODAL_BAR: i32 = 0;
/// `kind` of a vertex bar (cell data).
const KIND_VERTEX_BAR: i32 = 1;
/// `kind` of a cell polygon (cell data).
const KIND_CELL: i32 = 2;
/// `kind` of a tetrahedron (cell data).
const KIND_TETRAHEDRON: i32 = 3;

/// Writes `frame` as one VTK XML unstructured grid (`.vtu`) at `path`.
///
/// * Points: the nodes, then the vertices (vertex `v` is point
///   `nodes.len() + v`), in space (`z = 0` for a planar tissue).
/// * VTK cells: the nodal bars (`VTK_LINE`), then the vertex bars
///   (`VTK_LINE`), then the cell polygons (`VTK_POLYGON`), then the
///   tetrahedra of an aggregate (`VTK_TETRA`, of nodes).
/// * Cell data: `kind` (`0` nodal bar, `1` vertex bar, `2` cell polygon,
///   `3` tetrahedron),
///   then each nodal-bar, vertex-bar and cell field as a `Float64` array
///   over *every* VTK cell, holding **0 where the field does not apply**
///   (a nodal-bar field is 0 on the vertex bars and the polygons; filter
///   on `kind` in ParaView). Fields of the same name on different element
///   kinds share one array (e.g. `tension` of both networks).
/// * Point data: `kind` (`0` node, `1` vertex), then each node and vertex
///   field over every point, 0 where it does not apply (a vertex field is
///   0 on the nodes), merged by name in the same way.
///
/// Arrays are base64-encoded binary, so values read back exactly. The frame
/// is validated first ([`Frame::validate`]): nothing non-finite is written.
/// The file is written under a temporary name and renamed into place.
pub fn write_vtu(path: impl AsRef<Path>, frame: &Frame) -> Result<(), OutputError> {
    let path = path.as_ref();
    frame.validate().map_err(|source| OutputError::Frame {
        path: path.to_path_buf(),
        source,
    })?;
    let vtk = to_vtk(frame);
    super::run_dir::write_atomically(path, |tmp| {
        let mut out = create(tmp).map_err(|e| renamed(e, path))?;
        vtk.write_xml(&mut out).map_err(|e| OutputError::Vtk {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        out.flush().map_err(|e| io_error(path, e))
    })
}

/// An error about a temporary file, named by the file it stands for.
fn renamed(e: OutputError, path: &Path) -> OutputError {
    match e {
        OutputError::Io { source, .. } => io_error(path, source),
        other => other,
    }
}

fn to_vtk(frame: &Frame) -> Vtk {
    let n = frame.nodes.len() as u64;
    let points: Vec<f64> = frame
        .nodes
        .iter()
        .chain(&frame.vertices)
        .flat_map(|p| *p)
        .collect();

    let (nb, vb, nc) = (
        frame.nodal_bars.len(),
        frame.vertex_bars.len(),
        frame.cells.len(),
    );
    let mut connectivity = Vec::with_capacity(2 * (nb + vb) + 6 * nc);
    let mut offsets = Vec::with_capacity(nb + vb + nc);
    let mut types = Vec::with_capacity(nb + vb + nc);
    let mut kind = Vec::with_capacity(nb + vb + nc);
    for bar in &frame.nodal_bars {
        connectivity.extend(bar.iter().map(|&i| u64::from(i)));
        offsets.push(connectivity.len() as u64);
        types.push(CellType::Line);
        kind.push(KIND_NODAL_BAR);
    }
    for bar in &frame.vertex_bars {
        connectivity.extend(bar.iter().map(|&i| n + u64::from(i)));
        offsets.push(connectivity.len() as u64);
        types.push(CellType::Line);
        kind.push(KIND_VERTEX_BAR);
    }
    for cell in &frame.cells {
        connectivity.extend(cell.iter().map(|&i| n + u64::from(i)));
        offsets.push(connectivity.len() as u64);
        types.push(CellType::Polygon);
        kind.push(KIND_CELL);
    }
    for tet in &frame.tetrahedra {
        connectivity.extend(tet.iter().map(|&i| u64::from(i)));
        offsets.push(connectivity.len() as u64);
        types.push(CellType::Tetra);
        kind.push(KIND_TETRAHEDRON);
    }
    let nt = frame.tetrahedra.len();
    let no_fields = Vec::new();

    let mut cell_data = vec![Attribute::generic("kind", 1).with_data(kind)];
    cell_data.extend(
        merged(&[
            (0, nb, &frame.nodal_bar_fields),
            (nb, vb, &frame.vertex_bar_fields),
            (nb + vb, nc, &frame.cell_fields),
            (nb + vb + nc, nt, &no_fields),
        ])
        .into_iter()
        .map(|(name, values)| Attribute::generic(name, 1).with_data(values)),
    );

    let nv = frame.vertices.len();
    let n = frame.nodes.len();
    let point_kind: Vec<i32> = std::iter::repeat_n(0, n)
        .chain(std::iter::repeat_n(1, nv))
        .collect();
    let mut point_data = vec![Attribute::generic("kind", 1).with_data(point_kind)];
    point_data.extend(
        merged(&[(0, n, &frame.node_fields), (n, nv, &frame.vertex_fields)])
            .into_iter()
            .map(|(name, values)| Attribute::generic(name, 1).with_data(values)),
    );

    Vtk {
        version: Version::new((1, 0)),
        title: String::from("monolayer frame"),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: points.into(),
            cells: Cells {
                cell_verts: VertexNumbers::XML {
                    connectivity,
                    offsets,
                },
                types,
            },
            data: Attributes {
                point: point_data,
                cell: cell_data,
            },
        }),
    }
}

/// Fields of consecutive blocks `(start, len, fields)` merged by name into
/// arrays over all blocks, 0 outside the blocks a field is given on; in
/// order of first appearance.
fn merged(blocks: &[(usize, usize, &Vec<Field>)]) -> Vec<(String, Vec<f64>)> {
    let total: usize = blocks.iter().map(|b| b.1).sum();
    let mut arrays: Vec<(String, Vec<f64>)> = Vec::new();
    for &(start, len, fields) in blocks {
        for field in fields {
            let k = match arrays.iter().position(|(name, _)| *name == field.name) {
                Some(k) => k,
                None => {
                    arrays.push((field.name.clone(), vec![0.0; total]));
                    arrays.len() - 1
                }
            };
            arrays[k].1[start..start + len].copy_from_slice(&field.values);
        }
    }
    arrays
}

/// The `.pvd` time collection of a run's frames: `(time, file)` entries,
/// each file relative to the `.pvd`'s folder.
#[derive(Clone, Debug, PartialEq)]
pub struct PvdWriter {
    path: PathBuf,
    entries: Vec<(f64, String)>,
}

impl PvdWriter {
    /// A collection to be written at `path` (nothing is written yet).
    pub fn new(path: impl AsRef<Path>) -> Self {
        Self {
            path: path.as_ref().to_path_buf(),
            entries: Vec::new(),
        }
    }

    /// The conventional file name of frame `index`: `{stem}_{index:06}.vtu`.
    pub fn frame_name(stem: &str, index: usize) -> String {
        format!("{stem}_{index:06}.vtu")
    }

    /// Records a frame already written at `file` (relative to the `.pvd`'s
    /// folder) for `time`. A non-finite time or an empty file name is an
    /// error.
    pub fn add(&mut self, time: f64, file: impl Into<String>) -> Result<(), OutputError> {
        let file = file.into();
        if file.is_empty() {
            return Err(self.invalid("a collection entry needs a file name".into()));
        }
        if !time.is_finite() {
            return Err(self.invalid(format!("time of `{file}` is {time}")));
        }
        self.entries.push((time, file));
        Ok(())
    }

    /// Writes `frame` as `file` (relative to the `.pvd`'s folder, see
    /// [`write_vtu`]), records it at `frame.time` and rewrites the `.pvd`,
    /// so that the collection on disk always lists every frame written.
    /// Returns the path of the `.vtu`.
    pub fn write_frame(
        &mut self,
        file: impl Into<String>,
        frame: &Frame,
    ) -> Result<PathBuf, OutputError> {
        let file = file.into();
        let vtu = self.folder().join(&file);
        write_vtu(&vtu, frame)?;
        self.add(frame.time, file)?;
        self.write()?;
        Ok(vtu)
    }

    /// Writes (overwrites) the `.pvd` with every entry recorded so far.
    pub fn write(&self) -> Result<(), OutputError> {
        let mut xml = String::from(
            "<?xml version=\"1.0\"?>\n\
             <VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n\
             \x20 <Collection>\n",
        );
        for (time, file) in &self.entries {
            xml.push_str(&format!(
                "    <DataSet timestep=\"{}\" group=\"\" part=\"0\" file=\"{}\"/>\n",
                format_f64(*time),
                escape(file)
            ));
        }
        xml.push_str("  </Collection>\n</VTKFile>\n");
        // renamed into place: the collection on disk is always whole
        super::run_dir::write_atomically(&self.path, |tmp| {
            let mut out = create(tmp).map_err(|e| renamed(e, &self.path))?;
            out.write_all(xml.as_bytes())
                .and_then(|()| out.flush())
                .map_err(|e| io_error(&self.path, e))
        })
    }

    /// The `(time, file)` entries recorded so far.
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// The `.pvd` file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The folder of the `.pvd` (frames' names are relative to it).
    pub fn folder(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new(""))
    }

    fn invalid(&self, what: String) -> OutputError {
        OutputError::Invalid {
            path: self.path.clone(),
            what,
        }
    }
}

/// `s` escaped for an XML attribute value.
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_merge_by_name_and_pad_with_zero() {
        let a = vec![
            Field::new("t", vec![1.0, 2.0]),
            Field::new("l0", vec![3.0, 4.0]),
        ];
        let b = vec![Field::new("t", vec![5.0])];
        let m = merged(&[(0, 2, &a), (2, 1, &b), (3, 2, &Vec::new())]);
        assert_eq!(
            m,
            vec![
                ("t".to_string(), vec![1.0, 2.0, 5.0, 0.0, 0.0]),
                ("l0".to_string(), vec![3.0, 4.0, 0.0, 0.0, 0.0]),
            ]
        );
    }

    #[test]
    fn xml_attribute_values_are_escaped() {
        assert_eq!(escape("a&b<\"c\">.vtu"), "a&amp;b&lt;&quot;c&quot;&gt;.vtu");
    }

    #[test]
    fn an_empty_frame_converts() {
        let vtk = to_vtk(&Frame::default());
        let mut bytes = Vec::new();
        vtk.write_xml(&mut bytes).unwrap();
        assert!(
            String::from_utf8(bytes)
                .unwrap()
                .contains("UnstructuredGrid")
        );
    }
}
