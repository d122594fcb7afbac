//! A snapshot of a tissue as plain data.

/// What a [`Field`]'s values are: it decides the VTK array's type and
/// shape.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FieldKind {
    /// A real number per element (`Float64`).
    #[default]
    Real,
    /// An integer per element: an id, a count, a 0/1 flag (`Int32`, so
    /// that ParaView colours it by category).
    Integer,
    /// A vector in space per element, three values each (`Float64`, three
    /// components: Warp By Vector, Glyph).
    Vector,
}

/// A named value per element (per nodal bar, per vertex bar, per cell, per
/// vertex, per node or per support, depending on the list of the
/// [`Frame`] it is in).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Field {
    /// The name (shown in ParaView and on plots), e.g. `"strain"`.
    pub name: String,
    /// One value per element in the elements' order (three per element,
    /// `x, y, z`, for a [`FieldKind::Vector`]).
    pub values: Vec<f64>,
    /// What the values are.
    pub kind: FieldKind,
}

impl Field {
    /// A real field named `name` with `values`.
    pub fn new(name: impl Into<String>, values: Vec<f64>) -> Self {
        Self {
            name: name.into(),
            values,
            kind: FieldKind::Real,
        }
    }

    /// An integer field (an id, a count, a flag).
    pub fn integer(name: impl Into<String>, values: impl IntoIterator<Item = i32>) -> Self {
        Self {
            name: name.into(),
            values: values.into_iter().map(f64::from).collect(),
            kind: FieldKind::Integer,
        }
    }

    /// A 0/1 flag per element.
    pub fn flag(name: impl Into<String>, values: impl IntoIterator<Item = bool>) -> Self {
        Self::integer(name, values.into_iter().map(i32::from))
    }

    /// A vector field: one vector in space per element.
    pub fn vectors(name: impl Into<String>, values: &[[f64; 3]]) -> Self {
        Self {
            name: name.into(),
            values: values.iter().flatten().copied().collect(),
            kind: FieldKind::Vector,
        }
    }

    /// Values per element: 3 for a vector field, else 1.
    pub fn components(&self) -> usize {
        match self.kind {
            FieldKind::Vector => 3,
            FieldKind::Real | FieldKind::Integer => 1,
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
    /// three — unless the cell field `open` flags the cell (an open ring:
    /// the polygon of what is left of it, possibly fewer, even none).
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
    /// Fields on the nodes, e.g. the displacement.
    pub node_fields: Vec<Field>,
    /// The nodes with a prescribed (fixed or moved) component, as node
    /// indices: where the constraints act.
    pub supports: Vec<u32>,
    /// Fields on the supports, e.g. the reaction vector.
    pub support_fields: Vec<Field>,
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
    /// A field does not have one value per element (three for a vector).
    #[error(
        "field `{field}` of the {elements} has {found} values, but {expected} are needed (one per element, three per element for a vector)"
    )]
    FieldLength {
        /// The field.
        field: String,
        /// The elements it is on (`"nodal bars"`, `"cells"`, …).
        elements: &'static str,
        /// The number of values needed.
        expected: usize,
        /// The number of values.
        found: usize,
    },
    /// An integer field holds a value that is not an integer of 32 bits.
    #[error(
        "field `{field}` of the {elements} is an integer field, but holds {value} at index {index}"
    )]
    NotInteger {
        /// The field.
        field: String,
        /// The list it is in.
        elements: &'static str,
        /// The element's index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// Two fields of the same list share a name.
    #[error("two fields of the {elements} are named `{field}`")]
    DuplicateField {
        /// The name.
        field: String,
        /// The list (`"nodal bars"`, `"cells"`, …).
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
    /// A cell polygon has fewer than three vertices, and is not flagged
    /// `open`.
    #[error(
        "cell {cell} has {vertices} vertices (a polygon needs at least 3, unless the cell field `open` flags it)"
    )]
    DegenerateCell {
        /// The cell.
        cell: usize,
        /// Its number of vertices.
        vertices: usize,
    },
}

impl Frame {
    /// Checks that the frame can be written: finite time, coordinates and
    /// field values; indices in range; polygons of at least three vertices
    /// (but those the cell field `open` flags);
    /// one value per element in every field (three for a vector), integral
    /// values in integer fields; distinct field names within each list.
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
        let open = self.cell_field("open").map(|f| f.values.as_slice());
        for (c, cell) in self.cells.iter().enumerate() {
            let is_open = open.and_then(|o| o.get(c)).is_some_and(|&v| v != 0.0);
            if cell.len() < 3 && !is_open {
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
        for (s, &node) in self.supports.iter().enumerate() {
            in_range("support", s, "node", &[node], self.nodes.len())?;
        }
        for (elements, fields, count) in self.field_lists() {
            fields_ok(elements, fields, count)?;
        }
        Ok(())
    }

    /// Every field list with the name of its elements and their number.
    pub(crate) fn field_lists(&self) -> [(&'static str, &[Field], usize); 6] {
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
            ("supports", &self.support_fields, self.supports.len()),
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
        if fields[..k].iter().any(|f| f.name == field.name) {
            return Err(FrameError::DuplicateField {
                field: field.name.clone(),
                elements,
            });
        }
        if field.values.len() != count * field.components() {
            return Err(FrameError::FieldLength {
                field: field.name.clone(),
                elements,
                expected: count * field.components(),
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
        if field.kind == FieldKind::Integer {
            let integral = |v: f64| v.fract() == 0.0 && v.abs() <= f64::from(i32::MAX);
            if let Some((index, &value)) = field
                .values
                .iter()
                .enumerate()
                .find(|(_, v)| !integral(**v))
            {
                return Err(FrameError::NotInteger {
                    field: field.name.clone(),
                    elements,
                    index,
                    value,
                });
            }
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

        // an open ring may be shorter
        let mut f = square();
        f.cells.push(vec![0, 1]);
        f.cell_fields.push(Field::flag("open", [false, true]));
        f.validate().unwrap();
        f.cell_fields[0].values[1] = 0.0;
        assert!(matches!(
            f.validate(),
            Err(FrameError::DegenerateCell { cell: 1, .. })
        ));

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
        f.vertex_fields
            .push(Field::integer("relaxed", [0, 1, 0, 0]));
        f.vertex_fields[0].values[2] = 0.5;
        let e = f.validate().unwrap_err().to_string();
        assert!(e.contains("`relaxed`") && e.contains("0.5"), "{e}");

        let mut f = square();
        f.node_fields
            .push(Field::vectors("displacement", &[[0.0; 3]]));
        f.validate().unwrap();
        f.node_fields[0].values.pop();
        let e = f.validate().unwrap_err().to_string();
        assert!(
            e.contains("`displacement`") && e.contains("2 values"),
            "{e}"
        );

        let mut f = square();
        f.supports.push(1);
        assert!(matches!(f.validate(), Err(FrameError::BadIndex { .. })));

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
