"""Scenes from Python: the same results, files and messages as the command
line, overrides, seeds, frames, interruption."""

import csv
import json
import math
import os
import signal
import tomllib

import numpy as np
import pandas as pd
import pytest

import monolayer


def cli_series(folder):
    """The CLI's series.csv as {column: [str]} (compared after exact
    parsing)."""
    with open(folder / "series.csv", newline="") as f:
        rows = list(csv.reader(f))
    return {name: [r[k] for r in rows[1:]] for k, name in enumerate(rows[0])}


def same_value(cell, value):
    """A CSV cell of the CLI equals a value from Python exactly (NaN for
    an empty cell)."""
    if cell == "":
        return value is None or value is pd.NA or (isinstance(value, float) and math.isnan(value))
    try:
        return float(cell) == float(value)
    except (TypeError, ValueError):
        return cell == value


@pytest.mark.parametrize("scene", ["s5", "s7", "s8"])
def test_results_equal_the_command_lines_bit_for_bit(scene, run_cli):
    folder = run_cli(scene)
    r = monolayer.run(scene, progress=False)
    cli = cli_series(folder)
    assert list(r.series.columns) == list(cli), "the same columns in the same order"
    assert len(r.series) == len(cli["step"]) > 0
    for name, cells in cli.items():
        column = r.series[name].tolist()
        bad = [(k, c, v) for k, (c, v) in enumerate(zip(cells, column)) if not same_value(c, v)]
        assert not bad, f"{scene}: column {name} differs at (row, CLI, Python) {bad[:3]}"
    summary = json.loads((folder / "summary.json").read_text())
    timings = {
        "seconds",
        "solve_seconds",
        "remodel_seconds",
        "seconds_per_iteration",
        "seconds_per_remodelled_step",
        "remodel_stages",
        "peak_memory_bytes",
    }
    assert {k: v for k, v in r.summary.items() if k not in timings} == {
        k: v for k, v in summary.items() if k not in timings
    }
    # the headline number, to the last digit
    key = "final_wound_ratio" if scene == "s7" else "final_reaction"
    assert repr(r.summary[key]) == repr(summary[key])


def test_series_types_follow_the_csv():
    r = monolayer.run("s7", progress=False)
    s = r.series
    assert s["step"].dtype == np.int64 and s["newton_iterations"].dtype == np.int64
    assert isinstance(s["phase"].dtype, pd.CategoricalDtype)
    assert list(s["phase"].cat.categories) == ["contraction", "wounded", "ring"]
    # r_A is empty before the ablation: NaN there, a ratio after
    before = s["phase"] == "contraction"
    assert s.loc[before, "wound_ratio"].isna().all() and s.loc[~before, "wound_ratio"].notna().all()
    plain = monolayer.run("s7", progress=False, as_frame=False).series
    assert plain["step"].dtype == np.int64 and plain["phase"].dtype == object
    assert np.array_equal(plain["ring_tension"], s["ring_tension"].to_numpy())


def test_a_seed_sweep_in_joblib_threads_equals_a_loop():
    from joblib import Parallel, delayed

    seeds = [1, 2, 3]
    over = {"loading.steps": 10}

    def final(seed):
        return monolayer.run("s5", overrides=over, seed=seed, progress=False).summary["final_reaction"]

    loop = [final(s) for s in seeds]
    threads = Parallel(n_jobs=2, backend="threading")(delayed(final)(s) for s in seeds)
    assert threads == loop
    assert len(set(loop)) == 3, "each seed perturbs the tissue differently"


def test_a_scene_as_a_dict_or_a_file_runs_as_the_built_in(tmp_path):
    text = monolayer.template("s5")
    as_dict = tomllib.loads(text)
    over = {"loading": {"steps": 6}}
    a = monolayer.run("s5", overrides=over, progress=False).summary["final_reaction"]
    b = monolayer.run(as_dict, overrides=over, progress=False).summary["final_reaction"]
    path = tmp_path / "mine.toml"
    path.write_text(text)
    c = monolayer.run(path, overrides={"loading.steps": 6}, progress=False)
    assert a == b == c.summary["final_reaction"]
    assert c.summary["scene"] == "mine"
    assert "steps = 6" in monolayer.scene_file("s5", overrides=over)


def test_an_override_changes_the_run_and_a_bad_one_names_itself(run_cli):
    base = monolayer.run("s5", overrides={"loading.steps": 6}, progress=False)
    stiffer = monolayer.run("s5", overrides={"loading.steps": 6, "tissue.nodal[0].k": 2.0}, progress=False)
    assert stiffer.summary["final_reaction"] > 1.5 * base.summary["final_reaction"]
    with pytest.raises(monolayer.SceneError) as e:
        monolayer.run("s5", overrides={"tissue.dt": -1.0}, progress=False)
    assert "tissue.dt" in str(e.value) and "out of range" in str(e.value)
    assert isinstance(e.value, ValueError) and e.value.key == "tissue.dt"
    p, _ = run_cli("s5", "--set", "tissue.dt=-1.0", check=False)
    assert p.returncode != 0 and p.stderr.strip() == f"error: {e.value}"


def test_numpy_values_are_read_as_python_values_and_bad_arguments_named():
    # a sweep over np.arange hands numpy integers and floats
    a = monolayer.run("s5", overrides={"loading.steps": np.int64(3), "tissue.dt": np.float64(1.0)},
                      seed=np.int64(2), progress=False)
    b = monolayer.run("s5", overrides={"loading.steps": 3, "tissue.dt": 1.0}, seed=2, progress=False)
    assert a.summary["final_reaction"] == b.summary["final_reaction"]
    for bad, match in [
        (dict(seed=2**63), r"seed .*\[0, 2\^63\)"),
        (dict(seed=-1), r"seed -1"),
        (dict(seed=True), r"seed True"),
        (dict(frames_every=-1), r"frames_every -1"),
        (dict(frames=[1.5]), r"frames: step 1.5"),
        (dict(frames=np.array([0, 2])), r"frames: step 0"),
        (dict(max_memory=float("nan")), r"max_memory nan"),
    ]:
        with pytest.raises(monolayer.SceneError, match=match):
            monolayer.run("s5", overrides={"loading.steps": 2}, progress=False, **bad)
    with pytest.raises(monolayer.SceneError, match=r"seed -1"):
        monolayer.validate("s5", seed=-1)
    # a failed run in a temporary folder says the folder is gone
    with pytest.raises(monolayer.RunError) as e:
        monolayer.run("s5", overrides={"loading.steps": 2}, max_memory=1, progress=False)
    assert e.value.out is None and "pass out= to keep it" in str(e.value)


def test_errors_carry_the_command_lines_messages(tmp_path, run_cli):
    with pytest.raises(monolayer.SceneError, match="unknown scene 'nope'"):
        monolayer.run("nope", progress=False)
    bad = tmp_path / "bad.toml"
    bad.write_text(monolayer.template("s5").replace("dt = 1.0", "dt = \"fast\"", 1))
    with pytest.raises(monolayer.SceneError) as e:
        monolayer.run(bad, progress=False)
    line = next(k for k, t in enumerate(bad.read_text().splitlines(), 1) if t.startswith('dt = "fast"'))
    assert e.value.line == line and e.value.key == "tissue.dt", (e.value.line, e.value.key, str(e.value))
    p, _ = run_cli(str(bad), check=False)
    assert p.stderr.strip() == f"error: {e.value}"
    # a folder holding other files is refused before any step
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "notes.txt").write_text("mine")
    with pytest.raises(monolayer.RunError) as e:
        monolayer.run("s5", out=taken, progress=False)
    assert "notes.txt" in str(e.value) or "not written by" in str(e.value), str(e.value)
    assert (taken / "notes.txt").read_text() == "mine"
    with pytest.raises(monolayer.SceneError, match="frames"):
        monolayer.run("s5", frames="some", progress=False)


def test_a_run_into_a_folder_keeps_its_files(tmp_path):
    out = tmp_path / "s5"
    r = monolayer.run("s5", out=out, overrides={"loading.steps": 4}, progress=False)
    assert r.out == out
    assert json.loads((out / "manifest.json").read_text())["status"] == "complete"
    assert (out / "frames.pvd").is_file() and (out / "series.csv").is_file()
    assert monolayer.read_series(out / "series.csv")["step"].tolist() == [1, 2, 3, 4]


def test_frames_every_thins_the_frames_and_the_disk_estimate(tmp_path):
    out = tmp_path / "thinned"
    r = monolayer.run("s5", out=out, overrides={"loading.steps": 12}, progress=False, frames_every=5)
    assert r.series["step"].tolist() == list(range(1, 13)), "the series keeps every step"
    assert sorted(p.name for p in out.glob("frame_*.vtm")) == [f"frame_{s:06}.vtm" for s in (5, 10, 12)]
    every, thinned = (monolayer.validate("s5", frames_every=n)["disk"] for n in (None, 10))
    assert thinned < every
    with pytest.raises(monolayer.RunError, match="--frames-every"):
        monolayer.validate("s5", frames_every=0)


def test_frames_hold_the_geometry_of_the_series():
    r = monolayer.run("s5", progress=False, frames="all", overrides={"loading.steps": 8})
    assert [f.step for f in r.frames] == r.series["step"].tolist()
    last = r.frames[-1]
    assert last.time == r.series["time"].iloc[-1]
    assert last.nodes.shape == (121, 3) and last.nodal_bars.shape[1] == 2
    assert len(last.nodal_bar_fields["tension"]) == len(last.nodal_bars)
    change = last.cell_fields["area_change"]
    assert len(change) == len(last.cells) == 81
    # the series' largest and mean |A/A0 − 1| are the frame's
    assert np.max(np.abs(change)) == pytest.approx(r.series["max_area_change"].iloc[-1], rel=1e-12)
    assert np.mean(np.abs(change)) == pytest.approx(r.series["mean_area_change"].iloc[-1], rel=1e-12)
    # the pulled side moved by the prescribed extension
    initial = last.nodes - last.node_fields["displacement"]
    right = initial[:, 0] > initial[:, 0].max() - 0.5
    assert right.sum() == 11
    assert np.allclose(last.node_fields["displacement"][right, 0], r.series["u_x"].iloc[-1])
    wound = monolayer.run("s7", progress=False, frames=[60])
    assert wound.frame(60).cell_fields["ablated"].sum() > 0, "a wound frame marks its ablated cells"
    with pytest.raises(KeyError, match="kept: \\[60\\]"):
        wound.frame(3)


def test_ctrl_c_stops_after_the_step_and_leaves_a_consistent_folder(tmp_path):
    out = tmp_path / "stopped"
    seen = []

    def progress(step, total, iterations, residual):
        seen.append(step)
        if step == 3:
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(KeyboardInterrupt) as e:
        monolayer.run("s5", out=out, progress=progress)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "interrupted", manifest
    rows = monolayer.read_series(out / "series.csv")
    assert 3 <= len(rows) < 60 and rows["step"].tolist() == list(range(1, len(rows) + 1))
    assert "interrupted after step" in str(e.value)


def test_an_exception_in_the_callback_stops_the_run_and_is_raised(tmp_path):
    class Enough(Exception):
        pass

    def progress(step, total, iterations, residual):
        if step == 2:
            raise Enough("stop here")

    out = tmp_path / "cb"
    with pytest.raises(Enough, match="stop here"):
        monolayer.run("s5", out=out, progress=progress)
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"


def test_a_run_releases_the_gil():
    # while a run goes on in a thread, this thread keeps running Python:
    # between the progress calls of steps 10 and 50 (the Rust steps in
    # between) it spins, which it could not if the run held the GIL
    import threading

    spins = [0]
    seen = {}

    def progress(step, total, iterations, residual):
        if step in (10, 50):
            seen[step] = spins[0]

    worker = threading.Thread(target=lambda: monolayer.run("s5", progress=progress))
    worker.start()
    while worker.is_alive():
        spins[0] += 1
    worker.join()
    assert seen.keys() == {10, 50}
    assert seen[50] - seen[10] > 10_000, f"the main thread ran {seen[50] - seen[10]} loops during 40 steps"


def test_validate_is_a_dry_run():
    d = monolayer.validate("s5")
    assert d["steps"] == 60 and d["nodes"] == 121 and d["unknowns"] > 0
    # the estimate's pieces, as `monolayer validate` prints them: its first
    # steps solved to time a step, and the whole run from them (set-up,
    # steps, remodelling, frames, pictures)
    assert d["probed_steps"] >= 4 and d["remodel_seconds"] == 0.0
    pieces = d["setup_seconds"] + d["steps"] * d["step_seconds"] + d["remodel_seconds"]
    assert 0.0 < pieces <= d["seconds"] <= pieces + d["steps"] * d["frame_seconds"] + 10.0
    with pytest.raises(monolayer.SceneError):
        monolayer.validate("s5", overrides={"loading.steps": 0})


def test_the_documented_api():
    assert "s5" in monolayer.scenes() and monolayer.DEFAULT_SCENE in monolayer.scenes()
    doc = monolayer.run.__doc__
    assert "table.key=value" in doc and "tissue.nodal[0].k" in doc
    for name in monolayer.__all__:
        obj = getattr(monolayer, name)
        if callable(obj):
            assert obj.__doc__, f"{name} has no docstring"
    assert "| `tissue.dt`" in monolayer.keys() or "dt" in monolayer.keys()
    assert "wound_ratio" in monolayer.columns()
