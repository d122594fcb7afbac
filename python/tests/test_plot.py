"""monolayer.plot draws with the command line's choices: signed fields on a
diverging map centred on 0 over ±max|v|, ablated cells grey and outside
the colour range, one colour range (and bar) per quantity across stages,
layers that can be left out, runs compared, time in minutes."""

import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import monolayer  # noqa: E402
from monolayer import plot  # noqa: E402


def strip(values, ablated=None, tensions=None, step=1):
    """A row of unit square cells, their area changes ``values``, a node
    in each, the bars' tension ``tensions(k)``."""
    n = len(values)
    vertices = np.array([[i, j, 0.0] for j in (0, 1) for i in range(n + 1)], dtype=float)
    v = lambda i, j: j * (n + 1) + i  # noqa: E731
    cells = [np.array([v(i, 0), v(i + 1, 0), v(i + 1, 1), v(i, 1)]) for i in range(n)]
    vertex_bars = np.array([[v(i, j), v(i + 1, j)] for j in (0, 1) for i in range(n)] + [[v(i, 0), v(i, 1)] for i in range(n + 1)])
    nodes = np.array([[i + 0.5, 0.5, 0.0] for i in range(n)])
    nodal_bars = np.array([[i, i + 1] for i in range(n - 1)])
    t = tensions or (lambda k: 0.0)
    cell_fields = {"area_change": np.array(values, dtype=float)}
    if ablated is not None:
        cell_fields["ablated"] = np.array(ablated, dtype=float)
    data = {
        "step": step,
        "nodes": nodes,
        "nodal_bars": nodal_bars,
        "vertices": vertices,
        "vertex_bars": vertex_bars,
        "tetrahedra": np.zeros((0, 4), dtype=int),
        "cells": cells,
        "nodal_bar_fields": {"tension": np.array([t(k) for k in range(len(nodal_bars))], dtype=float)},
        "vertex_bar_fields": {"tension": np.array([t(k) for k in range(len(vertex_bars))], dtype=float)},
        "cell_fields": cell_fields,
        "vertex_fields": {},
        "node_fields": {},
    }
    return monolayer.Frame(data, 0.05 * step)


def test_signed_fields_are_on_a_diverging_map_centred_on_zero():
    frame = strip([-0.5, 0.0, 0.2, -0.2], tensions=lambda k: [-2.0, 1.0, 0.0][k % 3])
    p = plot.tissue(frame)
    assert p.limits == {"cells": (-0.5, 0.5), "nodal_bars": (-2.0, 2.0), "vertex_bars": (-2.0, 2.0)}
    cmap = matplotlib.colormaps["RdBu_r"]
    faces = p.cells.get_facecolors()
    # 0 is the map's centre, ±0.2 its mirror places 0.5 ± 0.2, −0.5 its end
    np.testing.assert_allclose(faces[1], cmap(0.5))
    np.testing.assert_allclose(faces[2], cmap(0.7))
    np.testing.assert_allclose(faces[3], cmap(0.3))
    np.testing.assert_allclose(faces[0], cmap(0.0))
    # a bar of no tension is white-ish (the centre), −2 the blue end
    bars = p.vertex_bars.get_colors()
    np.testing.assert_allclose(bars[2], cmap(0.5))
    np.testing.assert_allclose(bars[0], cmap(0.0))
    # an unsigned field: sequential, over its own range
    frame.cell_fields["size"] = np.array([1.0, 2.0, 3.0, 4.0])
    p = plot.tissue(frame, cells="size", edges=None)
    assert p.limits == {"cells": (1.0, 4.0)}
    np.testing.assert_allclose(p.cells.get_facecolors()[0], matplotlib.colormaps["viridis"](0.0))
    plt.close("all")


def test_ablated_cells_are_grey_and_set_no_limit():
    frame = strip([0.1, 3.0, -0.3], ablated=[0, 1, 0])
    p = plot.tissue(frame)
    assert p.limits["cells"] == (-0.3, 0.3), "3.0 is an ablated cell's"
    faces = p.cells.get_facecolors()
    np.testing.assert_allclose(faces[1][:3], plot.EXCLUDED_FILL)
    np.testing.assert_allclose(faces[2], matplotlib.colormaps["RdBu_r"](0.0))
    assert plot.colour_range([0.1, 3.0, -0.3], [0, 1, 0]) == (-0.3, 0.3)
    assert plot.colour_range([0.1, 3.0], [1, 1]) is None
    plt.close("all")


def test_stages_share_one_colour_range_and_bar_per_quantity():
    early = strip([0.0, 0.1, -0.05], tensions=lambda k: 0.5, step=1)
    late = strip([0.4, -0.2, 0.0], tensions=lambda k: [1.0, -3.0][k % 2], step=2)
    panels = plot.stages([early, late])
    shared = {"cells": (-0.4, 0.4), "nodal_bars": (-3.0, 3.0), "vertex_bars": (-3.0, 3.0)}
    assert plot.shared_limits([early, late]) == shared
    for p in panels:
        assert p.limits == shared
    # one colour bar per quantity, for both panels
    for network in shared:
        assert panels[0].colorbars[network] is panels[1].colorbars[network]
    fig = panels[0].ax.figure
    assert len(fig.axes) == 2 + 3, [a.get_label() for a in fig.axes]
    # each stage's own range is inside the shared one
    for f in (early, late):
        for network, (a, b) in plot.shared_limits([f]).items():
            lo, hi = shared[network]
            assert lo <= a and b <= hi
    plt.close("all")


def test_fixed_limits_layers_and_bad_values():
    frame = strip([0.0, 0.1, -0.05], tensions=lambda k: 0.5)
    p = plot.tissue(frame, clim={"tension": (-1.0, 3.0), "cells": (-0.25, 0.25)})
    assert p.limits == {"cells": (-0.25, 0.25), "nodal_bars": (-1.0, 3.0), "vertex_bars": (-1.0, 3.0)}
    # asymmetric limits keep 0 at the centre: 0 → 0.5, 3 → 1, −1 → 0
    norm = p.colorbars["vertex_bars"].norm
    assert (norm(0.0), norm(3.0), norm(-1.0)) == (0.5, 1.0, 0.0)
    p = plot.tissue(frame, layers=("cells",))
    assert p.vertex_bars is None and p.nodal_bars is None and set(p.limits) == {"cells"}
    with pytest.raises(ValueError, match="unknown layers"):
        plot.tissue(frame, layers=("cells", "glow"))
    with pytest.raises(ValueError, match="3.0:1.0"):
        plot.tissue(frame, clim=(3.0, 1.0))
    with pytest.raises(KeyError, match="pressure"):
        plot.tissue(frame, cells="pressure")
    plt.close("all")


def test_s7_stages_and_runs_compared():
    r = monolayer.run("s7", frames=[51, 63, 102])
    ring = r.frame(63)
    area = ring.cell_fields["area_change"]
    intact = ring.cell_fields["ablated"] == 0
    m = float(np.abs(area[intact]).max())
    assert float(np.abs(area).max()) > 1.2 * m, "the ablated cells' change dominates"
    assert plot.shared_limits([ring])["cells"] == (-m, m)
    widest = max(float(np.abs(f.cell_fields["area_change"][f.cell_fields["ablated"] == 0]).max()) for f in r.frames)
    assert plot.shared_limits(r.frames)["cells"] == (-widest, widest)
    plot.stages(r.frames)
    # runs compared: one line per run, r_A in percent from the ablation on,
    # the time in minutes with the conversion stated
    fixed = monolayer.run("s7-fixed")
    ax = plot.series({"remodelled": r, "fixed": fixed}, "wound_ratio", minutes_per_unit=2.0)
    lines = ax.get_lines()
    assert [line.get_label() for line in lines] == ["remodelled", "fixed"]
    x, y = lines[0].get_data()
    ratio = np.asarray(r.series["wound_ratio"], dtype=float)
    assert len(x) == int(np.isfinite(ratio).sum()) == 52, "steps 51 to 102"
    assert math.isclose(x[-1], 2.0 * 5.1) and math.isclose(y[-1], 100.0 * ratio[-1])
    assert "1 T = 2 min" in ax.get_xlabel()
    with pytest.raises(KeyError, match="no column"):
        plot.series(r, "pressure")
    plt.close("all")


def test_an_opened_run_is_drawn_as_the_live_one(tmp_path):
    r = monolayer.run("s7", out=tmp_path / "s7", frames=[63], progress=False)
    opened = monolayer.open(tmp_path / "s7").frame(63)
    live = r.frame(63)
    assert plot.shared_limits([opened]) == plot.shared_limits([live])
    drawn = plot.tissue(opened)
    assert drawn is not None
    a = opened.arrays()
    np.testing.assert_array_equal(a.vertices, live.vertices)
    assert len(a.cells) == len(live.cells)
    for p, q in zip(a.cells, live.cells):
        np.testing.assert_array_equal(p, q)
    plt.close("all")
