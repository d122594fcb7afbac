"""Figures of runs with matplotlib, drawn with the command line's choices,
so that a notebook's figure and ``monolayer run``'s pictures agree:

* a signed quantity (``area_change`` = A/A0 − 1, ``tension``, ``strain``)
  on a diverging map centred on 0 (``RdBu_r``: white at 0, blue below,
  red above) over limits symmetric about 0, ``±max|v|``; any other field on
  a sequential map (``viridis``) over its range;
* ablated cells (the ``ablated`` flag) grey and outside the colour range
  (they set no limit), hatched;
* several stages (:func:`stages`) share one colour range per quantity and
  one colour bar for it;
* the time in the scene's unit ``T``, or in minutes with the conversion
  stated (``minutes_per_unit``).

::

    import monolayer
    from monolayer import plot
    r = monolayer.run("s7", frames=[51, 63, 102])
    plot.tissue(r.frame(63), cells="area_change", edges="tension")
    plot.stages(r.frames)                       # one colour bar per quantity
    plot.series({"s7": r, "s7-fixed": monolayer.run("s7-fixed")}, "wound_ratio")

matplotlib is needed (``pip install "monolayer[all]"``); it is imported
when a figure is drawn, not with this module.
"""

import numpy as np

__all__ = ["SIGNED", "LAYERS", "colour_range", "shared_limits", "tissue", "stages", "series"]

#: The fields with a sign: drawn on a diverging map centred on 0.
SIGNED = frozenset({"area_change", "tension", "strain"})

#: What :func:`tissue` can draw; pass a subset as ``layers=`` to leave the
#: rest out.
LAYERS = ("cells", "nodal_bars", "vertex_bars", "nodes", "ablated", "ring", "scale_bar")

#: The cell flag left out of the colour range (and drawn grey, hatched).
EXCLUDED = "ablated"

#: The fill of excluded cells: a neutral grey, neither end of any map
#: (the command line's 205/255).
EXCLUDED_FILL = (205 / 255, 205 / 255, 205 / 255)

#: The networks :func:`tissue` colours, with the frame's dict of their
#: fields.
_NETWORKS = {
    "cells": "cell_fields",
    "nodal_bars": "nodal_bar_fields",
    "vertex_bars": "vertex_bar_fields",
}


def colour_range(values, excluded=None, centred=True):
    """The colour range of ``values`` as a picture shows them: over the
    finite values whose flag in ``excluded`` (same length) is 0, and, when
    ``centred``, symmetric about 0 (``(-m, m)``, ``m = max|v|``). ``None``
    when no value counts."""
    v = np.asarray(values, dtype=float)
    keep = np.isfinite(v)
    if excluded is not None:
        keep &= np.asarray(excluded) == 0
    if not keep.any():
        return None
    lo, hi = float(v[keep].min()), float(v[keep].max())
    if centred:
        m = max(abs(lo), abs(hi))
        return (-m, m)
    return (lo, hi)


def _union(a, b):
    if a is None:
        return b
    if b is None:
        return a
    return (min(a[0], b[0]), max(a[1], b[1]))


def _arrays(frame):
    """A live frame as it is; an opened run's step as its arrays."""
    return frame.arrays() if hasattr(frame, "arrays") else frame


def _excluded(frame):
    return frame.cell_fields.get(EXCLUDED)


def _field(frame, network, name):
    """The field ``name`` of ``network`` in ``frame``, or a ``KeyError``
    naming those there are."""
    fields = getattr(frame, _NETWORKS[network])
    if name not in fields:
        raise KeyError(f"the frame's {network.replace('_', ' ')} have no field {name!r} (they have: {', '.join(sorted(fields)) or 'none'})")
    return np.asarray(fields[name], dtype=float)


def _wanted(frame, cells, edges):
    """``{network: field}`` of what a figure colours (the networks the
    frame has)."""
    out = {}
    if cells is not None:
        out["cells"] = cells
    if edges is not None:
        for network in ("nodal_bars", "vertex_bars"):
            if len(getattr(frame, network)) and edges in getattr(frame, _NETWORKS[network]):
                out[network] = edges
    return out


def shared_limits(frames, cells="area_change", edges="tension"):
    """``{network: (lo, hi)}``: the colour range of each coloured network
    over all of ``frames`` (ablated cells left out, signed fields
    symmetric about 0) — one range per quantity for the stages of a
    figure, as ``monolayer run`` draws its pictures."""
    frames = [_arrays(f) for f in frames]
    limits = {}
    for f in frames:
        for network, name in _wanted(f, cells, edges).items():
            excluded = _excluded(f) if network == "cells" else None
            r = colour_range(_field(f, network, name), excluded, name in SIGNED)
            limits[network] = _union(limits.get(network), r)
    return {k: v for k, v in limits.items() if v is not None}


def _clim_of(clim, network, name):
    """The user's limits of ``name`` on ``network`` in ``clim``: a
    ``(lo, hi)`` pair (the cells'), or a dict keyed by network
    (``"cells"``, ``"nodal_bars"``, ``"vertex_bars"``), by field
    (``"tension"``: both bar networks) or by ``"network.field"``."""
    if clim is None:
        return None
    if not isinstance(clim, dict):
        return tuple(clim) if network == "cells" else None
    for key in (f"{network}.{name}", network, name):
        if key in clim:
            return tuple(clim[key])
    return None


def _norm(name, limits):
    """The norm of field ``name`` over ``limits``: a two-slope norm
    centred on 0 for a signed field (0 white under asymmetric limits too),
    linear otherwise; a zero range widened as the command line does."""
    from matplotlib import colors

    lo, hi = limits
    if not (np.isfinite(lo) and np.isfinite(hi)) or lo > hi:
        raise ValueError(f"colour limits of {name!r}: {lo}:{hi} are not two finite numbers, the first below the second")
    if hi == lo:
        pad = 1.0 if lo == 0 else 0.05 * abs(lo)
        lo, hi = lo - pad, hi + pad
    if name in SIGNED and lo < 0 < hi:
        return colors.TwoSlopeNorm(vcenter=0.0, vmin=lo, vmax=hi)
    return colors.Normalize(vmin=lo, vmax=hi)


def _cmap(name):
    import matplotlib

    return matplotlib.colormaps["RdBu_r" if name in SIGNED else "viridis"]


_LABELS = {
    "area_change": "area change A/A0 − 1",
    "tension": "tension (E/ℓ)",
    "strain": "strain",
}


class TissuePlot:
    """What :func:`tissue` drew: ``ax``; ``cells``, ``nodal_bars``,
    ``vertex_bars`` (the matplotlib collections, ``None`` when not drawn);
    ``limits`` (``{network: (lo, hi)}`` of each coloured network) and
    ``colorbars`` (``{network: Colorbar}``)."""

    def __init__(self, ax):
        self.ax = ax
        self.cells = None
        self.nodal_bars = None
        self.vertex_bars = None
        self.limits = {}
        self.colorbars = {}

    def __repr__(self):
        return f"TissuePlot(limits={self.limits})"


def tissue(
    frame,
    cells="area_change",
    edges="tension",
    clim=None,
    ax=None,
    layers=LAYERS,
    colorbar=True,
    limits=None,
):
    """Draws ``frame`` (a :class:`monolayer.Frame`) as the command line
    draws a tissue: cells filled by the cell field ``cells``, nodal and
    vertex bars coloured by their field ``edges`` (``None``: plain), ablated
    cells grey and hatched outside the colour range, the wound ring
    outlined in magenta, nodes as dots, a scale bar; equal axes, no ticks.

    ``clim``: fixed colour limits — ``(lo, hi)`` for the cells, or a dict
    keyed by ``"cells"``, ``"nodal_bars"``, ``"vertex_bars"``, a field
    name (``"tension"``: both bar networks) or ``"network.field"``.
    ``limits``: ranges shared with other panels (``{network: (lo, hi)}``,
    :func:`shared_limits`), under ``clim``. Otherwise each network's own
    range (:func:`colour_range`).

    ``layers``: which of :data:`LAYERS` to draw (``"ablated"``: the
    hatching; ablated cells stay grey and out of the range without it).
    ``colorbar``: a colour
    bar per coloured network beside ``ax``. Returns a :class:`TissuePlot`.
    ``frame`` is a live :class:`monolayer.Frame` or a step of an opened run
    (``monolayer.open(folder).frame(step)``).
    """
    frame = _arrays(frame)
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PolyCollection

    unknown = set(layers) - set(LAYERS)
    if unknown:
        raise ValueError(f"unknown layers {sorted(unknown)} (known: {', '.join(LAYERS)})")
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 5))
    out = TissuePlot(ax)
    wanted = {k: v for k, v in _wanted(frame, cells, edges).items() if k in layers}
    excluded = _excluded(frame)
    for network, name in wanted.items():
        values = _field(frame, network, name)
        own = colour_range(values, excluded if network == "cells" else None, name in SIGNED)
        lim = _clim_of(clim, network, name) or (limits or {}).get(network) or own or (0.0, 0.0)
        out.limits[network] = (float(lim[0]), float(lim[1]))

    vertices = np.asarray(frame.vertices, dtype=float)[:, :2]
    nodes = np.asarray(frame.nodes, dtype=float)[:, :2]
    mappables = {}
    if "cells" in layers and len(frame.cells):
        polygons = [vertices[np.asarray(c, dtype=int)] for c in frame.cells]
        if "cells" in wanted:
            name = wanted["cells"]
            norm, cmap = _norm(name, out.limits["cells"]), _cmap(name)
            faces = cmap(norm(_field(frame, "cells", name)))
            mappables["cells"] = (norm, cmap, name)
        else:
            faces = np.tile([222 / 255, 226 / 255, 206 / 255, 1.0], (len(polygons), 1))
        if excluded is not None and "cells" in wanted:
            faces[np.asarray(excluded) != 0] = (*EXCLUDED_FILL, 1.0)
        out.cells = PolyCollection(polygons, facecolors=faces, edgecolors="none", zorder=1)
        ax.add_collection(out.cells)
        if excluded is not None and "ablated" in layers and np.any(np.asarray(excluded) != 0):
            hatched = [p for p, e in zip(polygons, excluded) if e != 0]
            ax.add_collection(
                PolyCollection(hatched, facecolors="none", edgecolors=(60 / 255,) * 3, hatch="////", linewidths=0, zorder=2, label="ablated cells")
            )
    # line widths (points) from the cells across: 2 pt for 3 × 3 cells,
    # 0.67 pt for 9 × 9, never under 0.5 pt (readable in print)
    width = float(np.clip(6.0 / np.sqrt(max(len(frame.cells), len(nodes), 1)), 0.5, 2.0))
    for network, points, z in (("nodal_bars", nodes, 3), ("vertex_bars", vertices, 5)):
        bars = np.asarray(getattr(frame, network), dtype=int)
        if network not in layers or not len(bars):
            continue
        segments = points[bars]
        if network == "vertex_bars" and "ring" in layers and "wound_ring" in frame.vertex_bar_fields:
            ring = np.asarray(frame.vertex_bar_fields["wound_ring"]) != 0
            if ring.any():
                ax.add_collection(LineCollection(segments[ring], colors="magenta", linewidths=width * 2.6, zorder=4, label="wound ring"))
        if network in wanted:
            name = wanted[network]
            norm, cmap = _norm(name, out.limits[network]), _cmap(name)
            colours = cmap(norm(_field(frame, network, name)))
            mappables[network] = (norm, cmap, name)
        else:
            colours = (175 / 255,) * 3 if network == "nodal_bars" else (25 / 255,) * 3
        lines = LineCollection(segments, colors=colours, linewidths=width * (0.5 if network == "nodal_bars" else 1.0), zorder=z)
        ax.add_collection(lines)
        setattr(out, network, lines)
    if "nodes" in layers and len(nodes):
        ax.scatter(nodes[:, 0], nodes[:, 1], s=width * 3, color=(200 / 255, 30 / 255, 30 / 255), zorder=6, linewidths=0)
    pts = np.vstack([p for p in (nodes, vertices) if len(p)]) if (len(nodes) or len(vertices)) else np.zeros((1, 2))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.03 * max(float((hi - lo).max()), 1e-12)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - 4 * pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_axis_off()
    if "scale_bar" in layers:
        length = _scale_bar_length(float((hi - lo).max()))
        y = lo[1] - 2.5 * pad
        ax.plot([lo[0], lo[0] + length], [y, y], color="black", linewidth=2.5, solid_capstyle="butt")
        ax.text(lo[0] + length + pad, y, f"{length:g} ℓ", va="center")
    if colorbar:
        from matplotlib.cm import ScalarMappable

        titles = {"cells": "", "nodal_bars": "nodal-bar ", "vertex_bars": "vertex-bar "}
        caxes = _colour_bar_axes(ax, len(mappables))
        for cax, (network, (norm, cmap, name)) in zip(caxes, mappables.items()):
            bar = ax.figure.colorbar(ScalarMappable(norm=norm, cmap=cmap), cax=cax)
            bar.set_label(titles[network] + _LABELS.get(name, name))
            out.colorbars[network] = bar
    return out


def _colour_bar_axes(ax, count):
    """``count`` narrow axes right of ``ax`` for colour bars, each with
    room for the ticks and title of the one before."""
    from mpl_toolkits.axes_grid1 import make_axes_locatable

    divider = make_axes_locatable(ax)
    return [divider.append_axes("right", size="4%", pad=0.1 if k == 0 else 0.75) for k in range(count)]


def _scale_bar_length(extent):
    """A round length about a fifth of ``extent``: 1, 2 or 5 times a power
    of ten (the command line's)."""
    target = max(extent / 5.0, np.finfo(float).tiny)
    p = 10.0 ** np.floor(np.log10(target))
    for m in (5.0, 2.0, 1.0):
        if m * p <= target:
            return m * p
    return p


def stages(frames, cells="area_change", edges="tension", clim=None, axes=None, titles=None, layers=LAYERS):
    """The tissue at several stages (frames), side by side, in one colour
    range per quantity (:func:`shared_limits`, under ``clim``) with one
    colour bar per quantity for the row. ``titles``: one per frame
    (default: ``step k (t = …)``). Returns the :class:`TissuePlot` of each
    panel."""
    frames = [_arrays(f) for f in frames]
    import matplotlib.pyplot as plt

    frames = list(frames)
    if not frames:
        raise ValueError("stages: no frame to draw")
    limits = shared_limits(frames, cells, edges)
    caxes = None
    if axes is None:
        # the panels, then a narrow column per colour bar
        q = len(limits)
        fig = plt.figure(figsize=(4.2 * len(frames) + 1.4 * q, 4.4))
        grid = fig.add_gridspec(1, len(frames) + q, width_ratios=[1.0] * len(frames) + [0.05] * q, wspace=0.45)
        axes = [fig.add_subplot(grid[0, k]) for k in range(len(frames))]
        caxes = [fig.add_subplot(grid[0, len(frames) + k]) for k in range(q)]
    if len(axes) != len(frames):
        raise ValueError(f"stages: {len(frames)} frames but {len(axes)} axes")
    panels = []
    for k, (f, ax) in enumerate(zip(frames, axes)):
        p = tissue(f, cells, edges, clim=clim, ax=ax, layers=layers, colorbar=False, limits=limits)
        ax.set_title(titles[k] if titles else f"step {f.step} (t = {f.time:g})")
        panels.append(p)
    # one colour bar per quantity, for all the panels
    from matplotlib.cm import ScalarMappable

    first = panels[0]
    names = _wanted(frames[0], cells, edges)
    titles_of = {"cells": "", "nodal_bars": "nodal-bar ", "vertex_bars": "vertex-bar "}
    if caxes is None:
        caxes = _colour_bar_axes(axes[-1], len(first.limits))
    for cax, (network, lim) in zip(caxes, first.limits.items()):
        name = names[network]
        bar = axes[0].figure.colorbar(ScalarMappable(norm=_norm(name, lim), cmap=_cmap(name)), cax=cax)
        bar.set_label(titles_of[network] + _LABELS.get(name, name))
        for p in panels:
            p.colorbars[network] = bar
    return panels


def _runs(runs):
    """``[(label, series)]`` of a run, a list of runs or a dict ``{label:
    run}`` (a run: a :class:`monolayer.RunResult`, its series, or a run
    folder's path)."""
    from pathlib import Path

    from ._results import RunResult, read_series

    def one(r):
        if isinstance(r, RunResult):
            return r.series
        if isinstance(r, (str, Path)):
            return read_series(Path(r) / "series.csv")
        return r

    def label(r, k):
        if isinstance(r, RunResult):
            return str(r.summary.get("scene", f"run {k + 1}"))
        if isinstance(r, (str, Path)):
            return Path(r).name
        return f"run {k + 1}"

    if isinstance(runs, dict):
        return [(str(k), one(v)) for k, v in runs.items()]
    if isinstance(runs, (list, tuple)):
        return [(label(r, k), one(r)) for k, r in enumerate(runs)]
    return [(label(runs, 0), one(runs))]


#: The series columns :func:`series` draws in percent.
_PERCENT = {"wound_ratio": "wound-area ratio r_A (%)"}


def series(runs, column="wound_ratio", ax=None, x="time", minutes_per_unit=None):
    """Compares runs: column ``column`` of each run's series against
    ``x`` (``"time"`` by default), one line per run with its label —
    ``runs``: a run, a list of runs, or ``{label: run}`` (a run: a
    :class:`monolayer.RunResult`, its ``series``, or a run folder).
    ``wound_ratio`` is drawn in percent, steps without it (before the
    ablation) left out. ``minutes_per_unit``: the time axis in minutes,
    the conversion in its label. Returns ``ax``."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4))
    if minutes_per_unit is not None and not (np.isfinite(minutes_per_unit) and minutes_per_unit > 0):
        raise ValueError(f"minutes_per_unit = {minutes_per_unit}: expected a number of minutes > 0")
    for label, s in _runs(runs):
        if column not in s or x not in s:
            have = ", ".join(list(s.keys()) if hasattr(s, "keys") else s.columns)
            raise KeyError(f"run {label!r} has no column {column if column not in s else x!r} (it has: {have})")
        xs = np.asarray(s[x], dtype=float)
        ys = np.asarray(s[column], dtype=float)
        if x == "time" and minutes_per_unit is not None:
            xs = xs * minutes_per_unit
        if column in _PERCENT:
            ys = 100.0 * ys
        keep = np.isfinite(xs) & np.isfinite(ys)
        ax.plot(xs[keep], ys[keep], label=label)
    if x == "time":
        ax.set_xlabel("time t (T)" if minutes_per_unit is None else f"time t (min; 1 T = {minutes_per_unit:g} min)")
    else:
        ax.set_xlabel(x)
    ax.set_ylabel(_PERCENT.get(column, column))
    ax.legend()
    ax.grid(True, color="0.9")
    return ax
