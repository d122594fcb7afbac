"""``monolayer.sensitivities`` and ``monolayer.fit``: the command line's
sensitivity table as a DataFrame (the same numbers as ``monolayer
sensitivity``'s CSV), and fits that recover known parameters, flag what
the data do not determine, write a runnable fitted scene and name bad
input."""

import subprocess

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pandas as pd
import pytest

import monolayer

SHORT = {"loading.steps": 6, "loading.stretch": 0.03}
KEYS = ["tissue.nodal[0].k", "tissue.area_penalty"]


def test_sensitivities_are_the_command_lines_table(cli, tmp_path):
    d = monolayer.sensitivities("s5", KEYS, overrides=SHORT)
    assert list(d["step"]) == [1, 2, 3, 4, 5, 6]
    assert list(d["time"]) == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert (d["status"] == "ok").all()
    csv = tmp_path / "s.csv"
    args = [str(cli), "sensitivity", "s5", "--params", ",".join(KEYS), "--out", str(csv)]
    for k, v in SHORT.items():
        args += ["--set", f"{k}={v}"]
    subprocess.run(args, check=True, capture_output=True)
    table = pd.read_csv(csv)
    for column in ["reaction", "d(reaction)/d(tissue.nodal[0].k)", "d(energy_area)/d(tissue.area_penalty)"]:
        assert np.array_equal(d[column].to_numpy(), table[column].to_numpy()), column


def test_a_sensitivity_is_the_difference_of_two_runs():
    # the reaction is close to linear in k_D: a central difference with
    # h = 1e-4 is within 1e-7 of the derivative's scale
    d = monolayer.sensitivities("s5", "tissue.nodal[0].k", overrides=SHORT)
    runs = [monolayer.run("s5", overrides={**SHORT, "tissue.nodal[0].k": 1.0 + s * 1e-4}) for s in (1, -1)]
    fd = (runs[0].series["reaction"].to_numpy() - runs[1].series["reaction"].to_numpy()) / 2e-4
    exact = d["d(reaction)/d(tissue.nodal[0].k)"].to_numpy()
    assert np.max(np.abs(fd - exact)) < 1e-6 * np.max(np.abs(exact))


def source_curve():
    """The source's power law σ(t) = A t^(−α) + B of S8's single element
    (k = 0.011, γ = 1000, ε_c = 0.005, n = 6.4) at 40 times over 20 s."""
    k, gamma, eps_c, n = 0.011, 1000.0, 0.005, 6.4
    alpha = 1.0 / (n - 1.0)
    t = 1.5 + 0.5 * np.arange(40)
    return pd.DataFrame({"time": t, "value": k * (gamma / alpha) ** (-alpha) * t ** (-alpha) + eps_c * k})


BAR = {"bar.gamma": (50, 20000, 1300), "bar.eps_c": (1e-4, 0.05, 0.004), "bar.n": (2, 20, 7.36)}


def test_the_source_fit_of_the_single_element(tmp_path):
    f = monolayer.fit("s8-bar", source_curve(), "stress", BAR, out=tmp_path / "fit")
    for key, want in [("bar.gamma", 1000.0), ("bar.eps_c", 0.005), ("bar.n", 6.4)]:
        assert abs(f.params[key] / want - 1) < 0.01, (key, f.params[key])
    assert f.iterations <= 25
    assert not f.rank_deficient
    c = f.correlation
    assert np.allclose(c.to_numpy(), c.to_numpy().T) and np.allclose(np.diag(c), 1.0)
    assert list(f.stderr.index) == list(BAR)
    assert f.scene_file is None
    ax = f.plot()
    assert ax.get_ylabel() == "stress" and len(ax.lines) >= 1
    assert {p.split("/")[-1] for p in f.written} == {"fit.csv", "fit_params.csv", "fit.png"}
    # with k free: the k–γ degeneracy is reported
    free = monolayer.fit("s8-bar", source_curve(), "stress", {"bar.k": (1e-3, 0.1, 0.0088), **BAR})
    assert not free.identifiable
    assert free.rank_deficient or abs(free.correlation.loc["bar.k", "bar.gamma"]) > 0.9999
    assert any("rank-deficient" in w for w in free.warnings)


def test_a_fitted_scene_runs_and_gives_the_data(tmp_path):
    made = monolayer.run("s5", overrides={**SHORT, "tissue.nodal[0].k": 1.2})
    data = made.series[["time", "reaction"]]
    f = monolayer.fit("s5", data, "reaction", {"tissue.nodal[0].k": (0.1, 10)}, overrides=SHORT)
    assert abs(f.params["tissue.nodal[0].k"] - 1.2) < 1e-6
    assert f.identifiable
    path = tmp_path / "fitted.toml"
    path.write_text(f.scene_file)
    again = monolayer.run(path)
    assert np.allclose(again.series["reaction"], data["reaction"], rtol=1e-6, atol=0)


@pytest.mark.parametrize(
    "scene, data, column, params, message",
    [
        ("s5", ([1, 2, 3], [0.1, 0.2, 0.3]), "wound_ratio", {"tissue.nodal[0].k": (0.1, 10)}, "`wound_ratio`"),
        ("s5", ([1, 2, 3], [0.1, 0.2, 0.3]), "reaction", {"tissue.nodal[0].k": (10, 0.1)}, "lo < hi"),
        ("s5", ([1, 2, 3], [0.1, float("nan"), 0.3]), "reaction", {"tissue.nodal[0].k": (0.1, 10)}, "not finite"),
        ("s5", ([1, 2, 300], [0.1, 0.2, 0.3]), "reaction", {"tissue.nodal[0].k": (0.1, 10)}, "outside the run's span"),
        ("s5", ([1, 2, 3], [0.1, 0.2, 0.3]), "reaction", {"tissue.foo": (0.1, 10)}, "tissue.foo"),
        ("s7-fixed", ([1, 2, 3], [0.1, 0.2, 0.3]), "reaction", {"tissue.nodal[0].k": (0.01, 10)}, "stretch scenes"),
        ("s8-bar", ([1, 2, 3], [0.1, 0.2, 0.3]), "reaction", {"bar.n": (2, 20)}, "`stress`"),
    ],
)
def test_bad_input_is_a_scene_error_naming_it(scene, data, column, params, message):
    overrides = None if scene != "s5" else SHORT
    with pytest.raises(monolayer.SceneError, match=None) as e:
        monolayer.fit(scene, data, column, params, overrides=overrides)
    assert message in str(e.value), str(e.value)


def test_sensitivities_refuse_a_wound_scene():
    with pytest.raises(monolayer.SceneError) as e:
        monolayer.sensitivities("s7-fixed", ["tissue.vertex[0].eps_c"])
    assert "wound scene" in str(e.value)
