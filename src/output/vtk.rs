//! Frames for ParaView: each frame a VTK XML multiblock (`.vtm`) of one
//! unstructured grid (`.vtu`) per kind of element, and the time collection
//! of the frames (`.pvd`).
//!
//! One dataset per kind, so that every array of a piece applies to every
//! element of it: colouring the nodal bars by `tension` colours bars only,
//! with no placeholder values for what a field is not defined on.

use super::frame::{Field, FieldKind, Frame};
use super::{OutputError, create, format_f64, io_error};
use rayon::prelude::*;
use std::borrow::Cow;
use std::io::Write;
use std::path::{Path, PathBuf};
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, UnstructuredGridPiece, Version,
    VertexNumbers, Vtk,
};

/// The pieces of a frame's multiblock, in its order: what each holds.
///
/// | piece | points | VTK cells | point data | cell data |
/// |---|---|---|---|---|
/// | `nodes` | nodes | `VTK_VERTEX` per node | node fields | — |
/// | `nodal_bars` | nodes | `VTK_LINE` per nodal bar | node fields | nodal-bar fields |
/// | `vertex_bars` | vertices | `VTK_LINE` per vertex bar | vertex fields | vertex-bar fields |
/// | `cells` | vertices | `VTK_POLYGON` per cell | vertex fields | cell fields |
/// | `tetrahedra` | nodes | `VTK_TETRA` per tetrahedron | node fields | — |
/// | `supports` | the supported nodes | `VTK_VERTEX` per support | support fields | — |
///
/// A piece with no elements is not written.
pub const PIECES: [&str; 6] = [
    "nodes",
    "nodal_bars",
    "vertex_bars",
    "cells",
    "tetrahedra",
    "supports",
];

/// One piece: its points, its VTK cells (connectivity into the points)
/// and its arrays.
struct Piece<'a> {
    points: Cow<'a, [[f64; 3]]>,
    cells: Connectivity,
    kind: CellType,
    point_fields: &'a [Field],
    cell_fields: &'a [Field],
}

/// VTK cells as VTK XML stores them: the points of every cell one after
/// the other, and where each cell ends.
struct Connectivity {
    points: Vec<u64>,
    ends: Vec<u64>,
}

impl Connectivity {
    /// Cells of the points listed by `cells`.
    fn of<'c, C: AsRef<[u32]> + 'c>(cells: impl ExactSizeIterator<Item = &'c C>) -> Self {
        let mut connectivity = Self {
            points: Vec::new(),
            ends: Vec::with_capacity(cells.len()),
        };
        for cell in cells {
            connectivity
                .points
                .extend(cell.as_ref().iter().map(|&i| u64::from(i)));
            connectivity.ends.push(connectivity.points.len() as u64);
        }
        connectivity
    }

    /// `n` cells of one point each, the points in order.
    fn singles(n: usize) -> Self {
        Self {
            points: (0..n as u64).collect(),
            ends: (1..=n as u64).collect(),
        }
    }

    fn is_empty(&self) -> bool {
        self.ends.is_empty()
    }
}

/// The non-empty pieces of `frame`, named as in [`PIECES`].
fn pieces(frame: &Frame) -> Vec<(&'static str, Piece<'_>)> {
    let all = [
        Piece {
            points: Cow::Borrowed(&frame.nodes),
            cells: Connectivity::singles(frame.nodes.len()),
            kind: CellType::Vertex,
            point_fields: &frame.node_fields,
            cell_fields: &[],
        },
        Piece {
            points: Cow::Borrowed(&frame.nodes),
            cells: Connectivity::of(frame.nodal_bars.iter()),
            kind: CellType::Line,
            point_fields: &frame.node_fields,
            cell_fields: &frame.nodal_bar_fields,
        },
        Piece {
            points: Cow::Borrowed(&frame.vertices),
            cells: Connectivity::of(frame.vertex_bars.iter()),
            kind: CellType::Line,
            point_fields: &frame.vertex_fields,
            cell_fields: &frame.vertex_bar_fields,
        },
        Piece {
            points: Cow::Borrowed(&frame.vertices),
            cells: Connectivity::of(frame.cells.iter()),
            kind: CellType::Polygon,
            point_fields: &frame.vertex_fields,
            cell_fields: &frame.cell_fields,
        },
        Piece {
            points: Cow::Borrowed(&frame.nodes),
            cells: Connectivity::of(frame.tetrahedra.iter()),
            kind: CellType::Tetra,
            point_fields: &frame.node_fields,
            cell_fields: &[],
        },
        Piece {
            points: frame
                .supports
                .iter()
                .map(|&i| frame.nodes[i as usize])
                .collect(),
            cells: Connectivity::singles(frame.supports.len()),
            kind: CellType::Vertex,
            point_fields: &frame.support_fields,
            cell_fields: &[],
        },
    ];
    PIECES
        .into_iter()
        .zip(all)
        .filter(|(_, p)| !p.cells.is_empty())
        .collect()
}

/// The file of piece `piece` of the multiblock `vtm`:
/// `{stem}_{piece}.vtu` beside it (`frame_000012.vtm` →
/// `frame_000012_cells.vtu`).
pub fn piece_file(vtm: &Path, piece: &str) -> PathBuf {
    let stem = vtm.file_stem().unwrap_or_default().to_string_lossy();
    vtm.with_file_name(format!("{stem}_{piece}.vtu"))
}

/// Writes `frame` as a VTK XML multiblock at `path` (a `.vtm`): one
/// unstructured grid per non-empty piece of [`PIECES`], each at
/// [`piece_file`], then the `.vtm` naming them. Returns the pieces
/// written, by name. The pieces are written in parallel.
///
/// Integer fields are `Int32` arrays, real fields `Float64`, vectors
/// `Float64` with three components; arrays are base64-encoded binary
/// (a `UInt64` byte count, then the little-endian values; uncompressed), so
/// values read back exactly — `monolayer.open` in the Python package reads
/// this layout with its own small reader (`python/monolayer/_open.py`). The frame is validated first
/// ([`Frame::validate`]): nothing non-finite is written. Every file is
/// written under a temporary name and renamed into place, the `.vtm`
/// last: a `.vtm` on disk has all its pieces.
pub fn write_vtm(path: impl AsRef<Path>, frame: &Frame) -> Result<Vec<&'static str>, OutputError> {
    let path = path.as_ref();
    frame.validate().map_err(|source| OutputError::Frame {
        path: path.to_path_buf(),
        source,
    })?;
    let mut xml = String::from(
        "<?xml version=\"1.0\"?>\n\
         <VTKFile type=\"vtkMultiBlockDataSet\" version=\"1.0\" byte_order=\"LittleEndian\">\n\
         \x20 <vtkMultiBlockDataSet>\n",
    );
    let pieces = pieces(frame);
    let written: Vec<&'static str> = pieces.iter().map(|(name, _)| *name).collect();
    pieces
        .into_par_iter()
        .try_for_each(|(name, piece)| write_grid(&piece_file(path, name), to_vtk(piece)))?;
    for (index, name) in written.iter().enumerate() {
        let file = piece_file(path, name);
        let relative = file.file_name().unwrap_or_default().to_string_lossy();
        xml.push_str(&format!(
            "    <DataSet index=\"{index}\" name=\"{name}\" file=\"{}\"/>\n",
            escape(&relative)
        ));
    }
    xml.push_str("  </vtkMultiBlockDataSet>\n</VTKFile>\n");
    write_text(path, &xml)?;
    Ok(written)
}

/// Writes one grid at `path`, renamed into place.
///
/// The topology arrays are declared `Int64`, as VTK itself writes them
/// (`vtkIdType`), not vtkio's `UInt64`: the same bytes (every index is far
/// below 2⁶³), but readers that compute with them in signed arithmetic
/// (meshio's polygon reader) fail on unsigned ones.
///
/// The declaration is changed in place, keeping the attribute's width
/// (`<DataArray type="UInt64" Name="offsets"` becomes `<DataArray
/// type="Int64" Name="offsets"` with two spaces before `type`): a grid of
/// 10⁵ cells is tens of MB, not to be copied again.
fn write_grid(path: &Path, (vtk, bytes): (Vtk, usize)) -> Result<(), OutputError> {
    // base64 takes 4 bytes for 3, and the XML around the arrays ~1 kB each
    let mut xml = Vec::with_capacity(bytes / 3 * 4 + (1 << 16));
    vtk.write_xml(&mut xml).map_err(|e| OutputError::Vtk {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    for name in ["connectivity", "offsets"] {
        let unsigned = format!(r#" type="UInt64" Name="{name}""#);
        if let Some(at) = memchr::memmem::find(&xml, unsigned.as_bytes()) {
            let signed = format!(r#"  type="Int64" Name="{name}""#);
            xml[at..at + signed.len()].copy_from_slice(signed.as_bytes());
        }
    }
    write_bytes(path, &xml)
}

/// Writes `text` at `path`, renamed into place.
fn write_text(path: &Path, text: &str) -> Result<(), OutputError> {
    write_bytes(path, text.as_bytes())
}

/// Writes `bytes` at `path`, renamed into place.
fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    super::write_atomically(path, |tmp| {
        let mut out = create(tmp).map_err(|e| renamed(e, path))?;
        out.write_all(bytes)
            .and_then(|()| out.flush())
            .map_err(|e| io_error(path, e))
    })
}

/// An error about a temporary file, named by the file it stands for.
fn renamed(e: OutputError, path: &Path) -> OutputError {
    match e {
        OutputError::Io { source, .. } => io_error(path, source),
        other => other,
    }
}

/// The grid of `piece`, and the bytes of its arrays.
fn to_vtk(piece: Piece<'_>) -> (Vtk, usize) {
    let Connectivity {
        points: connectivity,
        ends: offsets,
    } = piece.cells;
    let cells = offsets.len();
    let field_bytes = |fields: &[Field]| fields.iter().map(|f| 8 * f.values.len()).sum::<usize>();
    let bytes = 8 * (3 * piece.points.len() + connectivity.len() + offsets.len())
        + cells
        + field_bytes(piece.point_fields)
        + field_bytes(piece.cell_fields);
    let attributes = |fields: &[Field]| fields.iter().map(attribute).collect::<Vec<_>>();
    let vtk = Vtk {
        version: Version::new((1, 0)),
        title: String::from("monolayer frame"),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: piece
                .points
                .iter()
                .flatten()
                .copied()
                .collect::<Vec<f64>>()
                .into(),
            cells: Cells {
                cell_verts: VertexNumbers::XML {
                    connectivity,
                    offsets,
                },
                types: vec![piece.kind; cells],
            },
            data: Attributes {
                point: attributes(piece.point_fields),
                cell: attributes(piece.cell_fields),
            },
        }),
    };
    (vtk, bytes)
}

/// A field as a VTK array of its kind.
fn attribute(field: &Field) -> Attribute {
    match field.kind {
        FieldKind::Real => {
            Attribute::generic(field.name.as_str(), 1).with_data(field.values.clone())
        }
        // validated integral and within i32
        FieldKind::Integer => Attribute::generic(field.name.as_str(), 1)
            .with_data(field.values.iter().map(|&v| v as i32).collect::<Vec<i32>>()),
        FieldKind::Vector => {
            Attribute::generic(field.name.as_str(), 3).with_data(field.values.clone())
        }
    }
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

    /// The conventional file name of frame `index`: `{stem}_{index:06}.vtm`.
    pub fn frame_name(stem: &str, index: usize) -> String {
        format!("{stem}_{index:06}.vtm")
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

    /// Writes `frame` as the multiblock `file` (relative to the `.pvd`'s
    /// folder, see [`write_vtm`]), records it at `frame.time` and rewrites
    /// the `.pvd`, so that the collection on disk always lists every frame
    /// written. Returns the path of the `.vtm`.
    pub fn write_frame(
        &mut self,
        file: impl Into<String>,
        frame: &Frame,
    ) -> Result<PathBuf, OutputError> {
        let file = file.into();
        let vtm = self.folder().join(&file);
        write_vtm(&vtm, frame)?;
        self.add(frame.time, file)?;
        self.write()?;
        Ok(vtm)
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
        write_text(&self.path, &xml)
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
    fn xml_attribute_values_are_escaped() {
        assert_eq!(escape("a&b<\"c\">.vtu"), "a&amp;b&lt;&quot;c&quot;&gt;.vtu");
    }

    #[test]
    fn an_empty_frame_has_no_pieces() {
        assert!(pieces(&Frame::default()).is_empty());
    }

    #[test]
    fn pieces_are_named_beside_their_multiblock() {
        assert_eq!(
            piece_file(Path::new("out/frame_000012.vtm"), "cells"),
            Path::new("out/frame_000012_cells.vtu")
        );
    }
}
