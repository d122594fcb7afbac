//! A snapshot of a tissue as plain data.

/// A named value per element (per nodal bar, per vertex bar, per cell, per
/// vertex or per node, depending on the list of the [`Frame`] it is in).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Field {
    /// The name (shown in ParaView and on plots), e.g. `"strain"`.
    pub name: String,
    /// One value per element, in the elements' order.
    pub values: Vec<f64>,
}

impl Field {
    /// A field named `name` with `values`.
    pub fn new(name: impl Into<String>, values: Vec<f64>) -> Self {
        Self {
            name: name.into(),
            values,
        }
    }
}

/// One snapshot of a tissue, for ParaView and pictures.
///
/// Nodes are the cell centres, vertices the cell corners; bars and cells
/// refer to them by index. Every field must have exactly one finite value
/// per element of its list ([`Frame::validate`] checks all of it, and every
/// writer calls it).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    /// Time (or load parameter) of the snapshot.
    pub time: f64,
    /// Node positions (cell centres), in space (`z = 0` in the plane).
    pub nodes: Vec<[f64; 3]>,
    /// Nodal bars as pairs of node indices.
    pub nodal_bars: Vec<[u32; 2]>,
    /// Vertex positions, in space (`z = 0` in the plane).
    pub vertices: Vec<[f64; 3]>,
    /// Vertex bars as pairs of vertex indices.
    pub vertex_bars: Vec<[u32; 2]>,
    /// Each cell's polygon as vertex indices, counter-clockwise, at least
    /// three.
    pub cells: Vec<Vec<u32>>,
    /// Tetrahedra of nodes (a 3D aggregate's connectivity), as node
    /// indices.
    pub tetrahedra: Vec<[u32; 4]>,
    /// Fields on the nodal bars, e.g. rest length, strain, tension.
    pub nodal_bar_fields: Vec<Field>,
    /// Fields on the vertex bars.
    pub vertex_bar_fields: Vec<Field>,
    /// Fields on the cells, e.g. area change, cell id.
    pub cell_fields: Vec<Field>,
    /// Fields on the vertices, e.g. the relaxed flag (0/1).
    pub vertex_fields: Vec<Field>,
    /// Fields on the nodes, e.g. the boundary flag (0/1).
    pub node_fields: Vec<Field>,
}

/// What is inconsistent in a [`Frame`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FrameError {
    /// A coordinate, the time or a field value is NaN or infinite.
    #[error("non-finite value {value} in {what} at index {index}")]
    NonFinite {
        /// Where: `"time"`, `"node positions"`, `"vertex positions"` or
        /// ``"field `strain` of the nodal bars"``.
        what: String,
        /// The element's index (0 for the time).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A field does not have one value per element.
    #[error(
        "field `{field}` of the {elements} has {found} values, but there are {expected} {elements}"
    )]
    FieldLength {
        /// The field.
        field: String,
        /// The elements it is on (`"nodal bars"`, `"cells"`, …).
        elements: &'static str,
        /// The number of elements.
        expected: usize,
        /// The number of values.
        found: usize,
    },
    /// Two fields of the same list share a name.
    #[error("two fields of the {elements} are named `{field}`")]
    DuplicateField {
        /// The name.
        field: String,
        /// The list (`"nodal bars"`, `"cells"`, …).
        elements: &'static str,
    },
    /// A field is named like an array the VTK writer adds itself.
    #[error("field `{field}` of the {elements}: the name is reserved")]
    ReservedName {
        /// The name.
        field: String,
        /// The list it is in.
        elements: &'static str,
    },
    /// A bar or a cell refers to a node or vertex that does not exist.
    #[error("{element} {index} refers to {points} {point}, but there are only {count}")]
    BadIndex {
        /// `"nodal bar"`, `"vertex bar"` or `"cell"`.
        element: &'static str,
        /// Its index.
        index: usize,
        /// `"node"` or `"vertex"`.
        points: &'static str,
        /// The index it refers to.
        point: u32,
        /// The number of nodes or vertices.
        count: usize,
    },
    /// A cell polygon has fewer than three vertices.
    #[error("cell {cell} has {vertices} vertices (a polygon needs at least 3)")]
    DegenerateCell {
        /// The cell.
        cell: usize,
        /// Its number of vertices.
        vertices: usize,
    },
}

/// The names the VTK writer uses for its own arrays.
pub(crate) const RESERVED: &[&str] = &["kind"];

impl Frame {
    /// Checks that the frame can be written: finite time, coordinates and
    /// field values; indices in range; polygons of at least three vertices;
    /// one value per element in every field; distinct field names within
    /// each list, none of them reserved (`"kind"`).
    pub fn validate(&self) -> Result<(), FrameError> {
        if !self.time.is_finite() {
            return Err(FrameError::NonFinite {
                what: "time".into(),
                index: 0,
                value: self.time,
            });
        }
        finite_points("node positions", &self.nodes)?;
        finite_points("vertex positions", &self.vertices)?;
        bars("nodal bar", "node", &self.nodal_bars, self.nodes.len())?;
        bars(
            "vertex bar",
            "vertex",
            &self.vertex_bars,
            self.vertices.len(),
        )?;
        for (c, cell) in self.cells.iter().enumerate() {
            if cell.len() < 3 {
                return Err(FrameError::DegenerateCell {
                    cell: c,
                    vertices: cell.len(),
                });
            }
            in_range("cell", c, "vertex", cell, self.vertices.len())?;
        }
        for (t, tet) in self.tetrahedra.iter().enumerate() {
            in_range("tetrahedron", t, "node", tet, self.nodes.len())?;
        }
        for (elements, fields, count) in self.field_lists() {
            fields_ok(elements, fields, count)?;
        }
        Ok(())
    }

    /// Every field list with the name of its elements and their number.
    pub(crate) fn field_lists(&self) -> [(&'static str, &[Field], usize); 5] {
        [
            ("nodal bars", &self.nodal_bar_fields, self.nodal_bars.len()),
            (
                "vertex bars",
                &self.vertex_bar_fields,
                self.vertex_bars.len(),
            ),
            ("cells", &self.cell_fields, self.cells.len()),
            ("vertices", &self.vertex_fields, self.vertices.len()),
            ("nodes", &self.node_fields, self.nodes.len()),
        ]
    }

    /// The cell field named `name`.
    pub fn cell_field(&self, name: &str) -> Option<&Field> {
        self.cell_fields.iter().find(|f| f.name == name)
    }
}

fn finite_points(what: &str, points: &[[f64; 3]]) -> Result<(), FrameError> {
    for (index, p) in points.iter().enumerate() {
        if let Some(&value) = p.iter().find(|v| !v.is_finite()) {
            return Err(FrameError::NonFinite {
                what: what.into(),
                index,
                value,
            });
        }
    }
    Ok(())
}

fn bars(
    element: &'static str,
    points: &'static str,
    bars: &[[u32; 2]],
    count: usize,
) -> Result<(), FrameError> {
    for (index, bar) in bars.iter().enumerate() {
        in_range(element, index, points, bar, count)?;
    }
    Ok(())
}

fn in_range(
    element: &'static str,
    index: usize,
    points: &'static str,
    refs: &[u32],
    count: usize,
) -> Result<(), FrameError> {
    match refs.iter().find(|&&p| p as usize >= count) {
        Some(&point) => Err(FrameError::BadIndex {
            element,
            index,
            points,
            point,
            count,
        }),
        None => Ok(()),
    }
}

fn fields_ok(elements: &'static str, fields: &[Field], count: usize) -> Result<(), FrameError> {
    for (k, field) in fields.iter().enumerate() {
        if RESERVED.contains(&field.name.as_str()) {
            return Err(FrameError::ReservedName {
                field: field.name.clone(),
                elements,
            });
        }
        if fields[..k].iter().any(|f| f.name == field.name) {
            return Err(FrameError::DuplicateField {
                field: field.name.clone(),
                elements,
            });
        }
        if field.values.len() != count {
            return Err(FrameError::FieldLength {
                field: field.name.clone(),
                elements,
                expected: count,
                found: field.values.len(),
            });
        }
        if let Some((index, &value)) = field
            .values
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(FrameError::NonFinite {
                what: format!("field `{}` of the {elements}", field.name),
                index,
                value,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Frame {
        Frame {
            nodes: vec![[0.5, 0.5, 0.0]],
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            vertex_bars: vec![[0, 1], [1, 2], [2, 3], [3, 0]],
            cells: vec![vec![0, 1, 2, 3]],
            ..Frame::default()
        }
    }

    #[test]
    fn a_consistent_frame_validates() {
        square().validate().unwrap();
        Frame::default().validate().unwrap();
    }

    #[test]
    fn every_inconsistency_is_named() {
        let mut f = square();
        f.vertex_bars.push([3, 4]);
        let e = f.validate().unwrap_err().to_string();
        assert!(e.contains("vertex bar 4") && e.contains("vertex 4"), "{e}");

        let mut f = square();
        f.cells.push(vec![0, 1]);
        assert_eq!(
            f.validate(),
            Err(FrameError::DegenerateCell {
                cell: 1,
                vertices: 2
            })
        );

        let mut f = square();
        f.vertices[2][1] = f64::NAN;
        let e = f.validate().unwrap_err().to_string();
        assert!(
            e.contains("vertex positions") && e.contains("index 2"),
            "{e}"
        );

        let mut f = square();
        f.cell_fields.push(Field::new("area", vec![1.0]));
        f.cell_fields.push(Field::new("area", vec![1.0]));
        assert!(matches!(
            f.validate(),
            Err(FrameError::DuplicateField { .. })
        ));

        let mut f = square();
        f.vertex_fields.push(Field::new("kind", vec![0.0; 4]));
        assert!(matches!(f.validate(), Err(FrameError::ReservedName { .. })));

        let mut f = square();
        f.vertex_bar_fields
            .push(Field::new("tension", vec![1.0, 2.0, f64::INFINITY, 0.0]));
        let e = f.validate().unwrap_err().to_string();
        assert!(e.contains("`tension`") && e.contains("index 2"), "{e}");

        let mut f = square();
        f.time = f64::NAN;
        assert!(f.validate().unwrap_err().to_string().contains("time"));
    }
}
