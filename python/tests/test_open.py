"""``monolayer.open``: run and sweep folders read back as tables, with no
re-simulation — equal to the frames the live run returned, bit for bit,
for a wound (s7), a remodelled stretch (s5-remodel), a 3D aggregate (s2)
and a sweep's points; stable cell ids through remodelling; failed and
interrupted folders."""

import subprocess

import numpy as np
import pandas as pd
import pytest

import monolayer

TABLES = ("cells", "nodal_edges", "vertex_edges", "vertices", "nodes")


def assert_tables_equal(opened, live):
    """Every table of the opened frame equals the live frame's: the same
    columns, every value identical (binary arrays are read back exactly:
    stricter than the 1e-12 the issue asks)."""
    for name in TABLES:
        a, b = getattr(opened, name), getattr(live, name)
        assert list(a.columns) == list(b.columns), name
        assert len(a) == len(b), name
        for column in a.columns:
            if column == "neighbours":
                assert a[column].tolist() == b[column].tolist(), name
            else:
                np.testing.assert_array_equal(a[column].to_numpy(), b[column].to_numpy(), err_msg=f"{name}.{column}")


def polygon_geometry(frame, c):
    """Area (shoelace, in the plane) and perimeter of live cell ``c``, from
    the raw arrays, independently of the tables' code."""
    ring = frame.vertices[frame.cells[c]]
    nxt = np.roll(ring, -1, axis=0)
    area = 0.5 * np.sum(ring[:, 0] * nxt[:, 1] - nxt[:, 0] * ring[:, 1])
    return area, np.linalg.norm(nxt - ring, axis=1).sum()


def check_run(out, live, steps):
    opened = monolayer.open(out)
    assert opened.state == "complete" and opened.summary == live.summary
    pd.testing.assert_frame_equal(opened.series, live.series)
    for step in steps:
        f, g = opened.frame(step), live.frame(step)
        t = g.tables()
        assert_tables_equal(f, t)
        # the areas, perimeters and tensions are those of the live arrays
        np.testing.assert_array_equal(f.nodal_edges["tension"], g.nodal_bar_fields["tension"])
        if len(g.vertex_bars):
            np.testing.assert_array_equal(f.vertex_edges["tension"], g.vertex_bar_fields["tension"])
        if "area" in g.cell_fields:
            np.testing.assert_array_equal(f.cells["area"], g.cell_fields["area"])
            closed = np.flatnonzero(g.cell_fields["open"] == 0)
            assert len(closed) > 0
            for c in closed[:: max(1, len(closed) // 20)]:
                area, perimeter = polygon_geometry(g, c)
                assert f.cells["area"].iloc[c] == pytest.approx(area, rel=1e-12)
                assert f.cells["perimeter"].iloc[c] == pytest.approx(perimeter, rel=1e-12)
        # 2-D fields are split into columns: a plain DataFrame
        displacement = f.nodes[["displacement_x", "displacement_y", "displacement_z"]].to_numpy()
        np.testing.assert_array_equal(displacement, g.node_fields["displacement"])
    return opened


def test_s7_opened_equals_the_live_frames(tmp_path):
    out = tmp_path / "s7"
    live = monolayer.run("s7", out=out, progress=False, frames=[50, 51, 102])
    opened = check_run(out, live, [50, 51, 102])
    assert opened.steps == list(range(1, 103))
    cells = opened.frame(102).cells
    assert len(cells) == 81 and cells["ablated"].sum() == 5
    # a cell's neighbours share a vertex bar with it, both ways
    by_id = dict(zip(cells["cell_id"], cells["neighbours"]))
    assert all(c in by_id[n] for c, ns in by_id.items() for n in ns)
    assert cells["neighbours"].map(len).between(2, 12).all()
    # the series and the summary are the files'
    assert opened.series["wound_ratio"].iloc[-1] == opened.summary["final_wound_ratio"]


def test_every_cell_of_s7_is_a_row_at_every_step(tmp_path):
    # remodelled per step (the events not inside the step), S7's step 84
    # re-triangulates edge 65–75 to 64–76, and the boundary filter peels the
    # new boundary triangle (64, 65, 76) (q = 2r/R = 0.509 < tol_R = 0.54):
    # intact cell 64's node is on the boundary, its ring open, at steps
    # 84–90 and 92
    out = tmp_path / "s7"
    live = monolayer.run("s7", out=out, progress=False, frames=[84], overrides={"tissue.remodel_events": "per-step"})
    opened = check_run(out, live, [84])
    ids, seen_open = None, []
    for f in opened.frames():
        rows = f.cells
        assert rows["cell_id"].is_unique
        ids = ids or set(rows["cell_id"])
        assert set(rows["cell_id"]) == ids, f.step
        flagged = rows[rows["open"] == 1]
        assert (flagged["area"] == 0).all() and (flagged["area_change"] == 0).all()
        # the closed rows are the model's cells: its folds are theirs
        folded = ((rows["open"] == 0) & (rows["area"] <= 0)).sum()
        assert folded == opened.series["nonpositive_cells"].iloc[f.step - 1], f.step
        seen_open += [(f.step, c) for c in flagged["cell_id"]]
    assert len(ids) == 81
    assert (84, 64) in seen_open, seen_open
    # the live frame carries the same id and flag
    g = live.frame(84)
    row = list(g.cell_fields["cell_id"]).index(64)
    assert g.cell_fields["open"][row] == 1 and len(g.cells[row]) >= 3
    cell = opened.frame(84).cells.query("cell_id == 64").iloc[0]
    assert cell["vertex_count"] == len(g.cells[row]) and cell["perimeter"] > 0


def test_s5_remodel_opened_equals_the_live_frames(tmp_path):
    out = tmp_path / "s5r"
    live = monolayer.run("s5-remodel", out=out, progress=False, frames=[6, 12], overrides={"loading.steps": 12})
    opened = check_run(out, live, [6, 12])
    assert len(opened.frame(12).cells) == 81
    assert opened.frame(12).supports is not None


def test_s2_aggregate_opened_equals_the_live_frames(tmp_path):
    # a 3D aggregate's cells are Voronoi regions: one row per face, cell_id
    # its node, the neighbour the region across the face
    out = tmp_path / "s2"
    live = monolayer.run("s2", out=out, progress=False, frames=[5, 10], overrides={"force.steps": 10})
    opened = check_run(out, live, [5, 10])
    f = opened.frame(10)
    assert f.tetrahedra.shape[1] == 4 and len(f.tetrahedra) > 0
    assert f.time == 4.0, "a load-parameter scene's frames are at its force"
    faces = f.cells
    assert set(faces["cell_id"]) == set(range(225))
    assert (faces["area"] >= 0).all() and (faces["area"] > 1e-9).mean() > 0.9
    assert (faces["z"].abs() > 0).any()
    shared = faces[faces["neighbours"].map(len) > 0]
    assert len(shared) > len(faces) / 2
    # a face and its twin: the same area, each the other's neighbour
    twin = shared.iloc[0]
    other = faces[
        (faces["cell_id"] == twin["neighbours"][0]) & faces["neighbours"].map(lambda n: twin["cell_id"] in n)
    ]
    assert np.isclose(other["area"], twin["area"], rtol=1e-12).any()


def test_a_sweep_folder_opens_as_its_points(cli, tmp_path):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('base = "s5"\n[keys]\n"loading.steps" = [6]\n"tissue.vertex[0].k" = [0.5, 1.0]\n')
    out = tmp_path / "swept"
    p = subprocess.run(
        [str(cli), "sweep", str(sweep), "--out", str(out), "--jobs", "1"], capture_output=True, text=True
    )
    assert p.returncode == 0, p.stderr
    opened = monolayer.open(out)
    assert isinstance(opened, monolayer._open.Sweep) and opened.missing == []
    assert opened.base == "s5" and opened.keys == ["loading.steps", "tissue.vertex[0].k"]
    assert list(opened.table["point"]) == [0, 1]
    assert list(opened.points) == [
        "loading.steps=6,tissue.vertex[0].k=0.5",
        "loading.steps=6,tissue.vertex[0].k=1.0",
    ]
    for (name, run), k, row in zip(opened.points.items(), (0.5, 1.0), opened.table.itertuples()):
        live = monolayer.run(
            "s5", progress=False, frames=[3, 6], overrides={"loading.steps": 6, "tissue.vertex[0].k": k}
        )
        assert row.final_reaction == run.summary["final_reaction"] == live.summary["final_reaction"]
        for step in (3, 6):
            assert_tables_equal(run.frame(step), live.frame(step).tables())


def test_a_failed_run_opens_and_says_so(tmp_path):
    out = tmp_path / "failed"
    with pytest.raises(monolayer.RunError) as e:
        # step 68 needs more than 8 Newton iterations
        monolayer.run("s7", out=out, progress=False, overrides={"newton.max_iterations": 8})
    opened = monolayer.open(out)
    assert opened.state == "failed" and opened.failed_at_step == e.value.step == 68
    assert "did not converge" in opened.cause and opened.summary is None
    assert len(opened.series) == 67 and opened.steps == list(range(1, 68))
    assert len(opened.frame(67).cells) == 81
    with pytest.raises(KeyError, match="no frame of step 68.*1–67"):
        opened.frame(68)


def test_an_interrupted_run_opens_and_says_so(tmp_path):
    out = tmp_path / "stopped"

    class Stop(Exception):
        pass

    def progress(step, total, iterations, residual):
        if step == 3:
            raise Stop

    with pytest.raises(Stop):
        monolayer.run("s5", out=out, progress=progress, overrides={"loading.steps": 40})
    opened = monolayer.open(out)
    assert opened.state == "interrupted"
    last = opened.interrupted_after_step
    assert last >= 3 and opened.summary["steps"] == len(opened.series) == last
    assert opened.steps == list(range(1, last + 1))
    assert (opened.frame(last).nodal_edges["tension"] != 0).any()


def test_bad_folders_are_named(tmp_path):
    with pytest.raises(ValueError, match="no such folder"):
        monolayer.open(tmp_path / "nowhere")
    with pytest.raises(monolayer.MonolayerError, match="neither a run folder"):
        monolayer.open(tmp_path)
    # a frame cut short (a killed run's last file) is an error naming it
    out = tmp_path / "s5"
    monolayer.run("s5", out=out, progress=False, overrides={"loading.steps": 2})
    piece = out / "frame_000002_cells.vtu"
    piece.write_text(piece.read_text()[:2000])
    with pytest.raises(monolayer.MonolayerError, match="frame_000002_cells.vtu"):
        monolayer.open(out).frame(2)
    assert len(monolayer.open(out).frame(1).cells) == 81
    # no manifest yet: a run in progress, or killed
    (out / "manifest.json").unlink()
    opened = monolayer.open(out)
    assert opened.state == "unfinished" and opened.manifest is None and len(opened.series) == 2
