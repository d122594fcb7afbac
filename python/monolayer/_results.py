"""What a run gives back: its series (a pandas DataFrame, or a dict of
numpy arrays without pandas), its summary, and the frames asked for."""

import numpy as np

from . import _native


def read_series(path, as_frame=None):
    """Reads a run's ``series.csv`` with the types the writer gave it.

    Counts (``step``, ``newton_iterations``, ``cuts`` …) come back as
    integers (pandas ``Int64`` where a count may be missing), labels
    (``phase``) as categoricals, everything else as float64 with NaN where
    the CSV cell is empty. Numbers are parsed by Rust's exact parser: each
    is the very float the run wrote.

    ``as_frame``: ``True`` for a pandas DataFrame, ``False`` for a dict of
    numpy arrays (an int column with missing values as a masked array, a
    label column as an object array), ``None`` (default) for a DataFrame
    when pandas is installed.
    """
    columns = _native.read_series(str(path))
    if as_frame is None:
        try:
            import pandas  # noqa: F401

            as_frame = True
        except ImportError:
            as_frame = False
    if as_frame:
        import pandas as pd

        data = {}
        for name, kind, values, missing in columns:
            if kind == "int":
                data[name] = (
                    pd.array(values, dtype="int64")
                    if missing is None
                    else pd.arrays.IntegerArray(values, missing)
                )
            elif kind == "category":
                labels = list(dict.fromkeys(v for v in values if v is not None))
                data[name] = pd.Categorical(values, categories=labels)
            else:
                data[name] = values
        return pd.DataFrame(data)
    out = {}
    for name, kind, values, missing in columns:
        if kind == "int" and missing is not None:
            out[name] = np.ma.MaskedArray(values, mask=missing)
        elif kind == "category":
            out[name] = np.array(values, dtype=object)
        else:
            out[name] = values
    return out


class Frame:
    """One step's geometry, as numpy arrays.

    ``nodes`` (n, 3) are the cell centres (z = 0 in the plane),
    ``nodal_bars`` (m, 2) node index pairs, ``vertices`` (v, 3) the cell
    corners, ``vertex_bars`` (w, 2) vertex index pairs, ``cells`` a list of
    vertex-index arrays (each cell's polygon, counter-clockwise),
    ``tetrahedra`` (t, 4) for a 3D aggregate. The dicts
    ``nodal_bar_fields`` / ``vertex_bar_fields`` (``rest_length``,
    ``strain``, ``tension``), ``cell_fields`` (``cell_id`` = the cell's
    node, ``open`` = 1 where its ring is open at this step, ``area``,
    ``area_change`` = A/A0 − 1, and ``ablated`` in a wound),
    ``vertex_fields`` (``relaxed``) and ``node_fields`` (``node``,
    ``displacement`` (n, 3)) hold one value per element — the arrays the
    run's ParaView frame of the step holds. ``step`` and ``time`` say
    when; :meth:`tables` gives it as DataFrames.

    The cells are one per node that is or has been a cell centre, in node
    order: a cell keeps its row (and ``cell_id``) through remodelling, a
    ring open at this step is a row with ``open`` = 1 and ``area`` =
    ``area_change`` = 0 whose polygon is what is left of the ring.
    """

    def __init__(self, data, time):
        self.step = data["step"]
        self.time = time
        for key in (
            "nodes",
            "nodal_bars",
            "vertices",
            "vertex_bars",
            "tetrahedra",
            "cells",
            "nodal_bar_fields",
            "vertex_bar_fields",
            "cell_fields",
            "vertex_fields",
            "node_fields",
        ):
            setattr(self, key, data[key])

    def tables(self):
        """This frame as :class:`monolayer._open.FrameTables` — the tables
        ``monolayer.open(out).frame(step)`` reads from the run's files
        (cells with area, perimeter, centroid, neighbours; nodal and vertex
        edges with length; vertices; nodes), built the same way."""
        from ._open import FrameTables

        return FrameTables._of_live(self)

    def __repr__(self):
        return (
            f"Frame(step={self.step}, time={self.time}, nodes={len(self.nodes)}, "
            f"nodal_bars={len(self.nodal_bars)}, vertex_bars={len(self.vertex_bars)}, "
            f"cells={len(self.cells)})"
        )


class RunResult:
    """A finished run: ``series`` (one row per step, the columns of
    ``monolayer.columns()``), ``summary`` (the dict of ``summary.json``),
    ``frames`` (the :class:`Frame` of each step asked for, else empty) and
    ``out`` (the output folder, ``None`` when the run wrote into a temporary
    one, since removed)."""

    def __init__(self, series, summary, frames, out):
        self.series = series
        self.summary = summary
        self.frames = frames
        self.out = out

    def frame(self, step):
        """The frame of step ``step`` (it must have been asked for)."""
        for f in self.frames:
            if f.step == step:
                return f
        kept = [f.step for f in self.frames]
        raise KeyError(f"no frame of step {step} was kept (kept: {kept or 'none'}; pass frames=)")

    def __repr__(self):
        return (
            f"RunResult(scene={self.summary.get('scene')!r}, steps={self.summary.get('steps')}, "
            f"frames={len(self.frames)}, out={str(self.out) if self.out else None!r})"
        )
