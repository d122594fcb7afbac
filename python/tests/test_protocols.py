"""Protocols scripted from Python (issue 40, item 4): ``monolayer.run(scene,
on_step=f)`` — the callback sees every step's state and row, and its
changes act from the next step on."""

import json
import math

import numpy as np
import pytest

import monolayer

# S7 shortened: 20 steps of contraction, the ring after 3 more (from step
# 24), 6 of healing: 29 steps
SHORT = {"wound.contract_steps": 20, "wound.ring_delay": 3, "wound.heal_steps": 6}


def same(a, b):
    """Two series cells equal bit for bit (NaN equal to NaN)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def assert_series_equal(a, b):
    assert list(a.columns) == list(b.columns)
    assert len(a) == len(b)
    for column in a.columns:
        for k, (x, y) in enumerate(zip(a[column].tolist(), b[column].tolist())):
            assert same(x, y), f"{column}, row {k}: {x!r} != {y!r}"


def test_a_callback_reproducing_the_ring_step_gives_s7_bit_for_bit():
    seen = []

    def source_step(step, state):
        seen.append(state)
        # the ring's ε_c ×5 from step 63 on, as s7's own schedule (the
        # ablation at step 51, the ring 12 steps later)
        return {"wound.ring_factor": 5.0} if step == 62 else None

    # the whole built-in s7, remodelled with its events inside the steps
    plain = monolayer.run("s7", progress=False)
    steered = monolayer.run("s7", progress=False, on_step=source_step)
    assert len(plain.series) == 102
    assert_series_equal(plain.series, steered.series)
    # the callback saw every step, with its state and row so far
    assert [s["step"] for s in seen] == list(range(1, 103))
    last = seen[-1]
    assert last["time"] == pytest.approx(102 * 0.05, abs=1e-12)
    assert last["nodes"].shape == (121, 2)
    assert len(last["cell_id"]) == len(last["cell_area"]) == 81
    assert 60 in last["cell_id"].tolist()
    row = last["row"]
    for column in ("wound_area", "ring_tension", "energy_vertex", "e_nodal"):
        assert row[column] == steered.series[column].iloc[-1], column
    assert row["phase"] == "ring" and seen[0]["row"]["wound_ratio"] is None
    # positions: the clamped boundary node 0 stays where the grid put it
    assert np.all(np.abs(seen[0]["nodes"][0] - seen[-1]["nodes"][0]) == 0)


def test_a_linear_ring_ramp_raises_the_ring_tension_monotonically():
    # s7 on a fixed topology: the ring phase is steps 63–102; the factor of
    # step s + 1 returned at step s, 1 → 5 linearly over the 40 steps
    def ramp(step, state):
        nxt = step + 1
        if nxt < 63:
            return None
        return {"wound.ring_factor": 1.0 + 4.0 * (nxt - 62) / 40}

    r = monolayer.run("s7-fixed", progress=False, on_step=ramp)
    ring = r.series[r.series["phase"] == "ring"]["ring_tension"].tolist()
    assert len(ring) == 40
    assert all(b > a for a, b in zip(ring, ring[1:])), ring
    assert ring[-1] > 2.0 * ring[0], (ring[0], ring[-1])
    # the source's step (×5 at once) starts the ring phase higher:
    # measured 3.371 against the ramp's 2.951 (factor 1.1)
    plain = monolayer.run("s7-fixed", progress=False).series
    source = plain[plain["phase"] == "ring"]["ring_tension"].tolist()
    assert source[0] > 1.1 * ring[0], (source[0], ring[0])


def test_a_stiffness_change_acts_from_the_next_step():
    def stiffer(step, state):
        return {"tissue.nodal[0].k": 0.3, "tissue.vertex[0].k": 2.5} if step == 10 else None

    plain = monolayer.run("s7", overrides=SHORT, progress=False).series
    steered = monolayer.run("s7", overrides=SHORT, progress=False, on_step=stiffer).series
    # steps 1–10 the same, bit for bit; from step 11 the energies differ
    assert_series_equal(plain.iloc[:10].reset_index(drop=True), steered.iloc[:10].reset_index(drop=True))
    for column in ("energy_nodal", "energy_vertex"):
        a, b = plain[column].iloc[10], steered[column].iloc[10]
        assert abs(a - b) > 1e-3 * abs(a), (column, a, b)


def test_bad_callbacks_stop_the_run_with_a_clear_error(tmp_path):
    with pytest.raises(monolayer.SceneError, match=r"on_step at step 3: wound\.ring_tension is not a parameter"):
        monolayer.run("s7", overrides=SHORT, progress=False,
                      on_step=lambda step, s: {"wound.ring_tension": 2.0} if step == 3 else None)
    with pytest.raises(monolayer.SceneError, match=r"tissue\.vertex\[1\]\.k: the vertex network has 1 branch"):
        monolayer.run("s7", overrides=SHORT, progress=False, on_step=lambda step, s: {"tissue.vertex[1].k": 1.0})
    with pytest.raises(monolayer.SceneError, match=r"wound\.ring_factor = -1.0: expected a finite number > 0"):
        monolayer.run("s7", overrides=SHORT, progress=False, on_step=lambda step, s: {"wound.ring_factor": -1.0})
    with pytest.raises(monolayer.SceneError, match=r"returned a list: expected None or a dict"):
        monolayer.run("s7", overrides=SHORT, progress=False, on_step=lambda step, s: [1])

    def fails(step, state):
        if step == 5:
            raise ValueError("my protocol broke")

    out = tmp_path / "run"
    with pytest.raises(ValueError, match="my protocol broke"):
        monolayer.run("s7", out=out, overrides=SHORT, progress=False, on_step=fails)
    manifest = json.loads((out / "manifest.json").read_text())
    assert (manifest["status"], manifest["interrupted_after_step"]) == ("interrupted", 5), manifest
    with pytest.raises(monolayer.SceneError, match="on_step: a per-step callback steers wound scenes"):
        monolayer.run("s5", progress=False, on_step=lambda step, s: None)
    with pytest.raises(monolayer.SceneError, match="on_step: expected None or a callable"):
        monolayer.run("s7", progress=False, on_step=3)
