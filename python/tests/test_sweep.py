"""``monolayer.sweep``: a sweep's points on a ``concurrent.futures``
executor (here a two-process ``dask.distributed.LocalCluster``) give the
table a serial sweep gives, bit for bit, and the table of the command
line's ``monolayer sweep`` for the same sweep file, byte for byte."""

import subprocess

import pandas as pd
import pytest

import monolayer

# 2 seeds × 2 stiffnesses of a 4-step S5: 4 points, ~1 s each
SWEEP_FILE = """base = "s5"
[keys]
"loading.steps" = [4]
"geometry.seed" = { from = 1, to = 2 }
"tissue.nodal[0].k" = [0.5, 1.0]
"""
KEYS = {"loading.steps": [4], "geometry.seed": {"from": 1, "to": 2}, "tissue.nodal[0].k": [0.5, 1.0]}


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    return monolayer.sweep("s5", KEYS, out=out, progress=False), out


def test_the_table_is_the_command_lines(serial, cli, tmp_path):
    table, out = serial
    assert list(table["point"]) == [0, 1, 2, 3]
    assert list(table["geometry.seed"]) == [1, 1, 2, 2]
    assert list(table["tissue.nodal[0].k"]) == [0.5, 1.0, 0.5, 1.0]
    assert list(table["status"]) == ["complete"] * 4
    assert list(table["steps"]) == [4] * 4
    # a stiffer nodal spring carries a larger reaction, each seed alike
    assert (table["final_reaction"] > 0).all()
    assert table["final_reaction"][1] > 1.5 * table["final_reaction"][0]
    assert table["final_reaction"][3] > 1.5 * table["final_reaction"][2]
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(SWEEP_FILE)
    cli_out = tmp_path / "cli"
    p = subprocess.run([str(cli), "sweep", str(sweep_file), "--out", str(cli_out)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert (cli_out / "sweep.csv").read_bytes() == (out / "sweep.csv").read_bytes()
    # the same sweep given as its file
    again = monolayer.sweep(file=sweep_file, out=tmp_path / "from-file", progress=False)
    pd.testing.assert_frame_equal(again, table, check_exact=True)


def test_a_dask_cluster_gives_the_serial_table_bit_for_bit(serial, tmp_path):
    distributed = pytest.importorskip("distributed")
    table, out = serial
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        with distributed.get_task_stream(client) as stream:
            spread = monolayer.sweep("s5", KEYS, executor=client.get_executor(), out=tmp_path / "dask", progress=False)
        workers = set(client.scheduler_info()["workers"])
    # each point was one task of the cluster's two worker processes, not run here
    assert len(workers) == 2 and len(stream.data) == 4, stream.data
    assert {t["worker"] for t in stream.data} <= workers
    assert (tmp_path / "dask" / "sweep.csv").read_bytes() == (out / "sweep.csv").read_bytes()
    pd.testing.assert_frame_equal(spread, table, check_exact=True)


def test_zip_mode_and_a_process_pool(tmp_path):
    from concurrent.futures import ProcessPoolExecutor

    keys = {"loading.steps": [3, 4], "geometry.seed": [5, 6]}
    with ProcessPoolExecutor(2) as pool:
        zipped = monolayer.sweep("s5", keys, executor=pool, mode="zip", progress=False)
    assert list(zipped["loading.steps"]) == [3, 4]
    assert list(zipped["geometry.seed"]) == [5, 6]
    assert list(zipped["steps"]) == [3, 4]
    alone = monolayer.run("s5", overrides={"loading.steps": 4}, seed=6, progress=False)
    assert zipped["final_reaction"][1] == alone.summary["final_reaction"]


def test_a_failed_point_is_a_row_and_an_error_naming_it(tmp_path):
    out = tmp_path / "failing"
    with pytest.raises(monolayer.RunError, match=r"1 of 2 points did not complete: loading.steps=3,tissue.dt=-1.0") as e:
        monolayer.sweep("s5", {"loading.steps": 3, "tissue.dt": [1.0, -1.0]}, out=out, progress=False)
    assert e.value.out == str(out.resolve())
    assert list(e.value.table["status"]) == ["complete", "failed"]
    assert "tissue.dt" in (out / "loading.steps=3,tissue.dt=-1.0" / "manifest.json").read_text()


@pytest.mark.parametrize(
    "args, message",
    [
        (dict(base="nope", keys={"tissue.dt": [1.0]}), "neither a built-in scene nor a file"),
        (dict(base="s5", keys={}), "at least one key"),
        (dict(base="s5", keys={"tissue.dt": [1.0, 1]}), "the same value"),
        (dict(base="s5", keys={"tissue.dt": [1.0]}, mode="all"), "grid"),
        (dict(base="s5", keys={"tissue.dt": [1.0]}, executor=4), "concurrent.futures.Executor"),
        (dict(base="s5", keys={"tissue.dt": [1.0]}, threads=0), "threads 0"),
        (dict(file="no/such/sweep.toml"), "cannot read the sweep file"),
    ],
)
def test_a_bad_sweep_is_a_scene_error_naming_its_cause(args, message):
    with pytest.raises(monolayer.SceneError, match=message):
        monolayer.sweep(progress=False, **args)
