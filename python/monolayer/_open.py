"""Run folders read back as tables: ``monolayer.open(run_dir)``.

A run folder holds everything a run wrote — ``manifest.json``,
``series.csv``, ``summary.json``, the ParaView frames (``frames.pvd``, one
``frame_NNNNNN.vtm`` per framed step and a ``.vtu`` per kind of element) —
whether the run completed, failed or was interrupted; a sweep folder holds
one run folder per point beside ``sweep.json`` and ``sweep.csv``. This
module reads them, with no re-simulation, into pandas DataFrames in the
manner of tyssue's ``face_df`` / ``edge_df`` / ``vert_df``: one row per
cell, edge, vertex and node, with their geometry and every array the frame's
VTU files hold.

The VTU files are the program's own (``src/output/vtk.rs``): VTK XML
unstructured grids, little-endian, every array base64-encoded raw binary
after a ``UInt64`` byte count, uncompressed. The small reader here reads
exactly that (and ASCII arrays and ``UInt32`` headers, which other writers
use), so values come back bit for bit: nothing is rounded through text.
"""

import base64
import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ._errors import MonolayerError
from ._results import read_series

__all__ = ["open", "Run", "Sweep", "FrameTables", "OpenError"]


class OpenError(MonolayerError, ValueError):
    """A folder cannot be read as a run or a sweep: it is missing, holds
    neither ``manifest.json`` nor ``sweep.json``, or one of its files is not
    what the program writes. The message names the file and what to do."""

    path = None


_DTYPES = {
    "Int8": "i1",
    "UInt8": "u1",
    "Int16": "i2",
    "UInt16": "u2",
    "Int32": "i4",
    "UInt32": "u4",
    "Int64": "i8",
    "UInt64": "u8",
    "Float32": "f4",
    "Float64": "f8",
}

# the pieces of a frame's multiblock, as src/output/vtk.rs's PIECES names them
_PIECES = ("nodes", "nodal_bars", "vertex_bars", "cells", "tetrahedra", "supports")


def _pandas():
    try:
        import pandas as pd
    except ImportError:  # pragma: no cover - pandas is a dependency
        raise ImportError("monolayer.open needs pandas: pip install pandas") from None
    return pd


def _data_array(element, path, header, order):
    """The values of one ``<DataArray>`` as a numpy array (``(n, k)`` for
    ``k`` components)."""
    kind = element.get("type")
    if kind not in _DTYPES:
        raise OpenError(
            f"{path}: DataArray {element.get('Name')!r} has type {kind!r}, which no monolayer writer writes",
            path=path,
        )
    dtype = np.dtype(_DTYPES[kind]).newbyteorder(order)
    text = (element.text or "").strip()
    encoding = element.get("format", "ascii")
    if encoding == "ascii":
        values = np.array(text.split(), dtype=dtype.newbyteorder("="))
    elif encoding == "binary":
        size = np.dtype(header).itemsize
        raw = base64.b64decode(text)
        count = int(np.frombuffer(raw[:size], dtype=header)[0]) if len(raw) >= size else -1
        if count == len(raw) - size:
            body = raw[size:]
        else:
            # VTK's own writer encodes the byte count and the data apart
            head = 4 * -(-size // 3)
            count = int(np.frombuffer(base64.b64decode(text[:head])[:size], dtype=header)[0])
            body = base64.b64decode(text[head:])
            if count != len(body):
                raise OpenError(
                    f"{path}: DataArray {element.get('Name')!r} says {count} bytes but holds {len(body)}: the "
                    "file is truncated; run the scene again",
                    path=path,
                )
        values = np.frombuffer(body, dtype=dtype).astype(dtype.newbyteorder("="))
    else:
        raise OpenError(
            f"{path}: DataArray {element.get('Name')!r} is stored as {encoding!r}; monolayer writes binary or "
            "ascii arrays only",
            path=path,
        )
    components = int(element.get("NumberOfComponents", "1"))
    return values.reshape(-1, components) if components > 1 else values


def read_vtu(path):
    """One unstructured grid (``.vtu``) as a dict: ``points`` (n, 3),
    ``connectivity`` and ``offsets`` (int64: cell ``c`` is
    ``connectivity[offsets[c-1]:offsets[c]]``), ``types`` (uint8),
    ``point_data`` and ``cell_data`` (name → array; ``(n, 3)`` for a
    vector). Values are exactly those written (binary arrays are copied,
    not parsed)."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        raise OpenError(
            f"{path}: not a readable VTK XML file ({e}); the run may have been killed while writing it", path=path
        ) from None
    if root.get("compressor"):
        raise OpenError(
            f"{path}: compressed ({root.get('compressor')}); monolayer writes uncompressed frames — re-save it "
            "uncompressed in ParaView",
            path=path,
        )
    order = "<" if root.get("byte_order", "LittleEndian") == "LittleEndian" else ">"
    header = np.dtype(_DTYPES.get(root.get("header_type", "UInt32"), "u4")).newbyteorder(order)
    piece = root.find("UnstructuredGrid/Piece")
    if piece is None:
        raise OpenError(f"{path}: no UnstructuredGrid piece", path=path)

    def arrays(tag):
        node = piece.find(tag)
        if node is None:
            return {}
        return {a.get("Name"): _data_array(a, path, header, order) for a in node.findall("DataArray")}

    points = piece.find("Points/DataArray")
    cells = arrays("Cells")
    n_points = int(piece.get("NumberOfPoints", "0"))
    return {
        "points": (
            _data_array(points, path, header, order).reshape(-1, 3)
            if points is not None
            else np.zeros((n_points, 3))
        ),
        "connectivity": cells.get("connectivity", np.zeros(0, dtype=np.int64)).astype(np.int64),
        "offsets": cells.get("offsets", np.zeros(0, dtype=np.int64)).astype(np.int64),
        "types": cells.get("types", np.zeros(0, dtype=np.uint8)),
        "point_data": arrays("PointData"),
        "cell_data": arrays("CellData"),
    }


def _columns(fields):
    """Fields (name → array) as DataFrame columns: a vector field ``v``
    becomes ``v_x``, ``v_y``, ``v_z``."""
    out = {}
    for name, values in fields.items():
        values = np.asarray(values)
        if values.ndim == 2:
            for k in range(values.shape[1]):
                out[f"{name}_{'xyz'[k] if values.shape[1] <= 3 else k}"] = values[:, k]
        else:
            out[name] = values
    return out


def _point_table(points, fields, index_name):
    pd = _pandas()
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    data = {"x": points[:, 0], "y": points[:, 1], "z": points[:, 2]}
    data.update(_columns(fields))
    table = pd.DataFrame(data)
    table.index.name = index_name
    return table


def _edge_table(pairs, points, fields, index_name):
    pd = _pandas()
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    d = points[pairs[:, 1]] - points[pairs[:, 0]]
    data = {"source": pairs[:, 0], "target": pairs[:, 1], "length": np.sqrt((d * d).sum(axis=1))}
    data.update(_columns(fields))
    table = pd.DataFrame(data)
    table.index.name = index_name
    return table


def _cell_table(connectivity, offsets, vertices, nodes, fields, space):
    """The cells' table: geometry from the polygons, then every field."""
    pd = _pandas()
    vertices = np.asarray(vertices, dtype=float).reshape(-1, 3)
    connectivity = np.asarray(connectivity, dtype=np.int64)
    offsets = np.asarray(offsets, dtype=np.int64)
    n = len(offsets)
    starts = np.concatenate(([0], offsets[:-1])).astype(np.int64)
    counts = offsets - starts
    owner = np.repeat(np.arange(n), counts)
    position = np.arange(len(connectivity))
    last = position == np.repeat(offsets - 1, counts)
    following = np.where(last, np.repeat(starts, counts), position + 1)
    p = vertices[connectivity]
    q = vertices[connectivity[following]] if len(connectivity) else p
    opened = np.asarray(fields.get("open", np.zeros(n)), dtype=bool)
    ids = np.asarray(fields.get("cell_id", np.arange(n)), dtype=np.int64)
    # an open ring's closing side is no side of it
    real = ~(last & opened[owner]) if n else np.zeros(0, dtype=bool)
    lengths = np.sqrt(((q - p) ** 2).sum(axis=1))
    perimeter = np.bincount(owner, weights=lengths * real, minlength=n)
    if "area" in fields:
        area = np.asarray(fields["area"], dtype=float)
    else:
        # ½ Σ p_k × p_(k+1): signed in the plane, its norm in space
        cross = np.cross(p, q) if len(p) else np.zeros((0, 3))
        vector = np.stack([np.bincount(owner, weights=cross[:, k], minlength=n) for k in range(3)], axis=1) * 0.5
        area = vector[:, 2] if not space else np.sqrt((vector**2).sum(axis=1))
        area = np.where(opened, 0.0, area)
    with np.errstate(invalid="ignore", divide="ignore"):
        centroid = (
            np.stack([np.bincount(owner, weights=p[:, k], minlength=n) for k in range(3)], axis=1)
            / np.maximum(counts, 1)[:, None]
        )
    empty = counts == 0
    if empty.any() and nodes is not None and len(nodes):
        centroid[empty] = np.asarray(nodes, dtype=float).reshape(-1, 3)[ids[empty]]
    neighbours = _neighbours(connectivity, owner, following, real, ids, n, space)
    data = {
        "cell_id": ids,
        "open": opened.astype(np.int32),
        "area": area,
        "perimeter": perimeter,
        "x": centroid[:, 0],
        "y": centroid[:, 1],
        "z": centroid[:, 2],
        "vertex_count": counts.astype(np.int64),
        "neighbours": neighbours,
    }
    for name, values in _columns(fields).items():
        if name not in ("cell_id", "open", "area"):
            data[name] = values
    table = pd.DataFrame(data)
    table.index.name = "cell"
    return table


def _neighbours(connectivity, owner, following, real, ids, n, space):
    """Per polygon, the sorted cell ids across its sides: in the plane the
    cells sharing a side (vertex bar) with it; for a 3D aggregate's
    Voronoi faces the region on the face's other side."""
    across = [set() for _ in range(n)]
    if space:
        faces = {}
        starts = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]]) if len(owner) else []
        for c, polygon in zip(
            owner[starts] if len(owner) else [], np.split(connectivity, starts[1:]) if len(owner) else []
        ):
            faces.setdefault(frozenset(polygon.tolist()), []).append(int(c))
        for members in faces.values():
            for c in members:
                across[c].update(int(ids[o]) for o in members if ids[o] != ids[c])
    else:
        a = connectivity[real]
        b = connectivity[following][real]
        keys = np.minimum(a, b) * (int(connectivity.max(initial=0)) + 1) + np.maximum(a, b)
        sides = {}
        for key, c in zip(keys.tolist(), owner[real].tolist()):
            sides.setdefault(key, []).append(c)
        for members in sides.values():
            for c in members:
                across[c].update(int(ids[o]) for o in members if ids[o] != ids[c])
    return [sorted(s) for s in across]


class FrameTables:
    """One framed step as pandas DataFrames, tyssue-style.

    ``cells``
        One row per cell polygon (``cell_id``: the cell's node, stable
        across remodelling; a cell whose ring is open at this step is a
        row with ``open`` = 1 and ``area`` = 0, never a missing row).
        Geometry: ``area`` (the model's cell area where the frame has it —
        signed in the plane — else the polygon's), ``perimeter`` (its
        sides' lengths; an open ring's closing side, which is no side of
        the tissue, excluded), centroid ``x``, ``y``, ``z`` (the mean of
        its vertices; the node's position for an empty one),
        ``vertex_count``, ``neighbours`` (the
        sorted ``cell_id`` of the cells sharing a side with it; for a 3D
        aggregate, whose rows are Voronoi faces, the region across the
        face). Then every cell array of the frame (``area_change``,
        ``ablated``, …).
    ``nodal_edges``, ``vertex_edges``
        One row per nodal / vertex bar: ``source``, ``target`` (node /
        vertex indices), ``length``, and the bar arrays (``rest_length``,
        ``strain``, ``tension``, ``ablated``, ``wound_ring``).
    ``vertices``, ``nodes``
        Positions ``x``, ``y``, ``z`` and the point arrays (``relaxed``;
        ``node``, ``displacement_x`` / ``_y`` / ``_z``, ``boundary``).
    ``supports``
        The supported nodes (``node``) with their arrays (``reaction_x``
        …) as the run's files hold them; ``None`` without supports, and for
        a live frame (``run(..., frames=...)`` keeps no reactions).
    ``tetrahedra``
        A 3D aggregate's tetrahedra, ``(t, 4)`` node indices.

    Vector arrays are split into ``_x``, ``_y``, ``_z`` columns, so every
    column is one number per row. ``step`` and ``time`` say when (the
    time ``frames.pvd`` gives the frame; a scene without a time gives its
    load parameter there, e.g. S2's force).
    """

    def __init__(self, step, time, geometry):
        space = len(geometry.get("tetrahedra", ())) > 0
        self.step = step
        self.time = time
        self.tetrahedra = np.asarray(geometry.get("tetrahedra", np.zeros((0, 4))), dtype=np.int64).reshape(-1, 4)
        self.nodes = _point_table(geometry["nodes"], geometry["node_fields"], "node")
        self.vertices = _point_table(geometry["vertices"], geometry["vertex_fields"], "vertex")
        self.nodal_edges = _edge_table(
            geometry["nodal_bars"], geometry["nodes"], geometry["nodal_bar_fields"], "nodal_edge"
        )
        self.vertex_edges = _edge_table(
            geometry["vertex_bars"], geometry["vertices"], geometry["vertex_bar_fields"], "vertex_edge"
        )
        self.cells = _cell_table(
            geometry["connectivity"],
            geometry["offsets"],
            geometry["vertices"],
            geometry["nodes"],
            geometry["cell_fields"],
            space,
        )
        self._geometry = geometry
        supports = geometry.get("supports")
        self.supports = None
        if supports is not None:
            table = _point_table(supports["points"], supports["fields"], "support")
            self.supports = table

    def arrays(self):
        """This step as the numpy arrays of a live :class:`monolayer.Frame`
        (what :func:`monolayer.plot.tissue` draws)."""
        from ._results import Frame

        g = self._geometry
        ends = np.asarray(g["offsets"], dtype=np.int64)
        starts = np.concatenate([[0], ends[:-1]]).astype(np.int64) if len(ends) else ends
        connectivity = np.asarray(g["connectivity"], dtype=np.int64)
        data = {
            "step": self.step,
            "nodes": np.asarray(g["nodes"]),
            "nodal_bars": np.asarray(g["nodal_bars"]),
            "vertices": np.asarray(g["vertices"]),
            "vertex_bars": np.asarray(g["vertex_bars"]),
            "tetrahedra": self.tetrahedra,
            "cells": [connectivity[a:b] for a, b in zip(starts, ends)],
            "nodal_bar_fields": g["nodal_bar_fields"],
            "vertex_bar_fields": g["vertex_bar_fields"],
            "cell_fields": g["cell_fields"],
            "vertex_fields": g["vertex_fields"],
            "node_fields": g["node_fields"],
        }
        return Frame(data, self.time)

    @classmethod
    def _of_live(cls, frame):
        """The tables of a live :class:`monolayer.Frame` (``run(...,
        frames=...)``), built as those of a frame read from its files."""
        counts = [len(c) for c in frame.cells]
        geometry = {
            "nodes": frame.nodes,
            "vertices": frame.vertices,
            "nodal_bars": frame.nodal_bars,
            "vertex_bars": frame.vertex_bars,
            "tetrahedra": frame.tetrahedra,
            "connectivity": (
                np.concatenate([np.asarray(c, dtype=np.int64) for c in frame.cells])
                if counts
                else np.zeros(0, dtype=np.int64)
            ),
            "offsets": np.cumsum(counts, dtype=np.int64),
            "node_fields": frame.node_fields,
            "vertex_fields": frame.vertex_fields,
            "nodal_bar_fields": frame.nodal_bar_fields,
            "vertex_bar_fields": frame.vertex_bar_fields,
            "cell_fields": frame.cell_fields,
        }
        return cls(frame.step, frame.time, geometry)

    def __repr__(self):
        return (
            f"FrameTables(step={self.step}, time={self.time}, cells={len(self.cells)}, "
            f"nodal_edges={len(self.nodal_edges)}, vertex_edges={len(self.vertex_edges)}, "
            f"vertices={len(self.vertices)}, nodes={len(self.nodes)})"
        )


def _read_json(path, what):
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as e:
        raise OpenError(f"{path}: not readable as the {what} ({e})", path=path) from None


class Run:
    """A run folder, read back (``monolayer.open(path)``).

    ``path``
        The folder.
    ``manifest``
        ``manifest.json`` as a dict (``None`` while the run runs, or if it
        was killed before writing it).
    ``state``
        ``"complete"``, ``"failed"``, ``"interrupted"`` (the manifest's
        ``status``) or ``"unfinished"`` (no manifest: running or killed).
        ``failed_at_step`` and ``cause`` say where and why a failed run
        stopped, ``interrupted_after_step`` the last step of an interrupted
        one (else ``None``).
    ``summary``
        ``summary.json`` as a dict (``None``: a failed or interrupted run
        writes none).
    ``series``
        ``series.csv`` as a DataFrame (one row per step the run completed;
        the very floats written).
    ``steps``
        The steps with a frame (``frames.pvd``'s entries), ascending.
    ``frame(step)``
        That step's :class:`FrameTables`.
    """

    def __init__(self, path):
        self.path = Path(path)
        self.manifest = _read_json(self.path / "manifest.json", "run's manifest")
        status = (self.manifest or {}).get("status")
        self.state = status if status else "unfinished"
        m = self.manifest or {}
        self.failed_at_step = m.get("failed_at_step")
        self.cause = m.get("cause")
        self.interrupted_after_step = m.get("interrupted_after_step")
        self.summary = _read_json(self.path / "summary.json", "run's summary")
        series = self.path / "series.csv"
        self.series = read_series(series, as_frame=True) if series.is_file() else _pandas().DataFrame()
        self._frames = {}
        pvd = self.path / "frames.pvd"
        if pvd.is_file():
            text = pvd.read_text()
            for time, file in re.findall(r'<DataSet timestep="([^"]*)"[^>]*file="([^"]*)"', text):
                found = re.search(r"(\d+)\.vtm$", file)
                if found and (self.path / file).is_file():
                    self._frames[int(found.group(1))] = (float(time), file)
        self.steps = sorted(self._frames)

    def frame(self, step):
        """The :class:`FrameTables` of step ``step``, read from its files."""
        if step not in self._frames:
            raise KeyError(
                f"{self.path}: no frame of step {step} (framed steps: {_span(self.steps)}; a run keeps every "
                "step's frame unless frames_every= thinned them)"
            )
        time, file = self._frames[step]
        vtm = self.path / file
        try:
            blocks = dict(re.findall(r'name="([^"]+)" file="([^"]+)"', vtm.read_text()))
        except OSError as e:
            raise OpenError(f"{vtm}: {e}", path=vtm) from None
        pieces = {name: read_vtu(vtm.parent / blocks[name]) for name in _PIECES if name in blocks}
        empty = {
            "points": np.zeros((0, 3)),
            "connectivity": np.zeros(0, dtype=np.int64),
            "offsets": np.zeros(0, dtype=np.int64),
            "point_data": {},
            "cell_data": {},
        }

        def piece(name):
            return pieces.get(name, empty)

        points = piece("nodes")["points"]
        if "nodes" not in pieces:
            for other in ("nodal_bars", "tetrahedra"):
                if other in pieces:
                    points = pieces[other]["points"]
                    break
        node_data = next((pieces[p]["point_data"] for p in ("nodes", "nodal_bars", "tetrahedra") if p in pieces), {})
        vertices = next((pieces[p]["points"] for p in ("cells", "vertex_bars") if p in pieces), np.zeros((0, 3)))
        vertex_data = next((pieces[p]["point_data"] for p in ("cells", "vertex_bars") if p in pieces), {})
        geometry = {
            "nodes": points,
            "vertices": vertices,
            "nodal_bars": piece("nodal_bars")["connectivity"].reshape(-1, 2),
            "vertex_bars": piece("vertex_bars")["connectivity"].reshape(-1, 2),
            "tetrahedra": piece("tetrahedra")["connectivity"].reshape(-1, 4),
            "connectivity": piece("cells")["connectivity"],
            "offsets": piece("cells")["offsets"],
            "node_fields": node_data,
            "vertex_fields": vertex_data,
            "nodal_bar_fields": piece("nodal_bars")["cell_data"],
            "vertex_bar_fields": piece("vertex_bars")["cell_data"],
            "cell_fields": piece("cells")["cell_data"],
        }
        if "supports" in pieces:
            geometry["supports"] = {
                "points": pieces["supports"]["points"],
                "fields": pieces["supports"]["point_data"],
            }
        return FrameTables(step, time, geometry)

    def frames(self):
        """Every framed step's :class:`FrameTables`, in step order (read
        one at a time)."""
        for step in self.steps:
            yield self.frame(step)

    def __repr__(self):
        return f"Run({str(self.path)!r}, state={self.state!r}, steps={len(self.series)}, frames={_span(self.steps)})"


class Sweep:
    """A sweep folder, read back (``monolayer.open(path)``).

    ``path``, ``base`` (the base scene), ``keys`` (the swept keys),
    ``info`` (``sweep.json`` as a dict); ``table``: ``sweep.csv`` as a
    DataFrame (one row per point: its values, ``status`` and the summary's
    numbers; ``None`` before ``monolayer sweep --collect`` wrote it);
    ``points``: point name → :class:`Run`, in point order, for every point
    whose folder exists (``missing``: the names of those that do not — a
    shard not run yet).
    """

    def __init__(self, path, info):
        self.path = Path(path)
        self.info = info
        self.base = info.get("base")
        self.keys = list(info.get("keys", []))
        table = self.path / "sweep.csv"
        self.table = read_series(table, as_frame=True) if table.is_file() else None
        self.points = {}
        self.missing = []
        for point in sorted(info.get("points", []), key=lambda p: p.get("index", 0)):
            name = point["name"]
            folder = self.path / name
            if folder.is_dir():
                self.points[name] = Run(folder)
            else:
                self.missing.append(name)

    def __repr__(self):
        return (
            f"Sweep({str(self.path)!r}, base={self.base!r}, keys={self.keys}, "
            f"points={len(self.points)}, missing={len(self.missing)})"
        )


def _span(steps):
    if not steps:
        return "none"
    if steps == list(range(steps[0], steps[-1] + 1)) and len(steps) > 3:
        return f"{steps[0]}–{steps[-1]}"
    return ", ".join(map(str, steps))


def open(run_dir):  # noqa: A001 - monolayer.open, as the issue names it
    """Reads a folder a run or a sweep wrote — complete, failed,
    interrupted or unfinished — with no re-simulation.

    Returns a :class:`Run` (``series``, ``summary``, ``manifest``,
    ``state``, ``steps``, ``frame(step)`` → :class:`FrameTables`) for a
    run folder (one with ``manifest.json``, ``series.csv`` or
    ``frames.pvd``), a :class:`Sweep` (``table``: ``sweep.csv``;
    ``points``: name → :class:`Run`) for a sweep folder (one with
    ``sweep.json``). Frames are read when asked for, from the files the run
    wrote, bit for bit: ``open(out).frame(s).cells["area"]`` equals the
    ``area`` of ``monolayer.run(..., frames=[s]).frame(s).tables().cells``
    exactly.

    A folder that does not exist, or holds none of these files, is an
    :class:`OpenError` (a ``ValueError``) saying so.
    """
    path = Path(run_dir)
    if not path.is_dir():
        raise OpenError(
            f"{path}: no such folder; pass the folder a run or a sweep wrote (run(..., out=...), monolayer run "
            "--out)",
            path=path,
        )
    sweep = _read_json(path / "sweep.json", "sweep's description")
    if sweep is not None:
        return Sweep(path, sweep)
    if any((path / f).is_file() for f in ("manifest.json", "series.csv", "frames.pvd")):
        return Run(path)
    raise OpenError(
        f"{path}: neither a run folder (no manifest.json, series.csv or frames.pvd) nor a sweep folder (no "
        "sweep.json); pass the folder a run or a sweep wrote",
        path=path,
    )
