"""Parameter sensitivities and fits of scenes from Python.

This module exists so that a notebook can ask how a run's series depends
on a scene's parameters, and fit those parameters to a measured curve,
with the command line's own code: :func:`sensitivities` is ``monolayer
sensitivity`` (the same exact forward derivatives, as a DataFrame) and
:func:`fit` is ``monolayer fit`` (Levenberg–Marquardt with that Jacobian,
standard errors, correlations, the fitted scene file); the method and its
limits are docs/SENSITIVITY.md's. ::

    import monolayer
    d = monolayer.sensitivities("s5", ["tissue.nodal[0].k", "tissue.area_penalty"],
                                overrides={"loading.steps": 10})
    d["d(reaction)/d(tissue.nodal[0].k)"]

    f = monolayer.fit("s8-bar", "relaxation.csv", "stress",
                      {"bar.gamma": (50, 20000), "bar.eps_c": (1e-4, 0.05), "bar.n": (2, 20)})
    f.params, f.stderr, f.correlation, f.identifiable
    f.plot()
"""

import os

from . import _native
from ._errors import SceneError


def _keys(params):
    """``params`` (a key, a list of keys, or comma-separated keys) as the
    comma-separated string the engine reads."""
    if isinstance(params, str):
        return params
    if isinstance(params, (list, tuple)) and all(isinstance(k, str) for k in params):
        return ",".join(params)
    raise SceneError("params: expected a key or a list of keys such as ['tissue.nodal[0].k']")


def _scene(scene, overrides, seed):
    from . import _override_strings, _scene_args, _seed

    name, text = _scene_args(scene)
    return name, text, _override_strings(overrides), _seed(seed)


def sensitivities(scene, params, overrides=None, seed=None):
    """The forward sensitivities of ``scene``'s run (``monolayer
    sensitivity``): a pandas DataFrame with a row per converged step —
    ``step``, ``time``, the columns the scene differentiates (``reaction``,
    the energies), then ``d(column)/d(key)`` for every key of ``params``
    and every column, then ``status`` (``ok``, or why a row's derivatives
    are missing). ``df.attrs["stopped"]`` says why they stopped, if they
    did (a remodelled run's first topology change).

    scene, overrides, seed
        As for :func:`monolayer.run`: a built-in name, a scene file's path
        or a dict; ``{"table.key": value}``; the perturbation's seed.
    params
        Scene keys (a list, or comma-separated):
        ``tissue.nodal[B].k|gamma|eps_c|n``, ``tissue.vertex[B].…``,
        ``tissue.area_penalty``.

    Stretch scenes in the plane (s5, s8 and files of such); any other
    kind raises :class:`SceneError`.
    """
    import pandas as pd

    name, text, sets, seed = _scene(scene, overrides, seed)
    keys, columns, steps, times, values, derivatives, stopped = _native.sensitivities(
        name, _keys(params), text=text, sets=sets, seed=seed
    )
    table = {"step": steps, "time": times}
    for c, column in enumerate(columns):
        table[column] = [row[c] for row in values]
    for k, key in enumerate(keys):
        for c, column in enumerate(columns):
            at = k * len(columns) + c
            table[f"d({column})/d({key})"] = [row[at] for row in derivatives]
    table["status"] = ["ok" if row and row[0] is not None else f"not computed: {stopped}" for row in derivatives]
    frame = pd.DataFrame(table)
    frame.attrs["stopped"] = stopped
    return frame


def _bounds(params):
    """``{key: (lo, hi)}`` or ``{key: (lo, hi, start)}`` (or the command
    line's ``key=lo:hi,…`` string) as that string."""
    if isinstance(params, str):
        return params
    if not isinstance(params, dict) or not params:
        raise SceneError("params: expected {'key': (lo, hi)} or {'key': (lo, hi, start)}, at least one key")
    items = []
    for key, bounds in params.items():
        try:
            numbers = [float(b) for b in bounds]
        except (TypeError, ValueError):
            raise SceneError(f"params: `{key}`: expected (lo, hi) or (lo, hi, start) numbers, not {bounds!r}") from None
        if len(numbers) not in (2, 3):
            raise SceneError(f"params: `{key}`: expected (lo, hi) or (lo, hi, start), not {len(numbers)} numbers")
        items.append(f"{key}=" + ":".join(repr(n) for n in numbers))
    return ",".join(items)


def _data(data, column):
    """``(times, values, sigmas or None)`` of ``data``: a CSV file's path
    (``time,value[,sigma]``), a DataFrame or dict with ``time`` and
    ``value`` (or the column's name) and optionally ``sigma``, or a tuple
    ``(times, values[, sigmas])``."""
    if isinstance(data, (str, os.PathLike)):
        return _native.read_fit_data(os.fspath(data))
    if isinstance(data, tuple):
        if len(data) not in (2, 3):
            raise SceneError("data: expected (times, values) or (times, values, sigmas)")
        parts = [[float(v) for v in part] for part in data]
        return parts[0], parts[1], parts[2] if len(parts) == 3 else None
    try:
        names = list(data.keys())
    except AttributeError:
        raise SceneError(
            "data: expected a CSV file's path, a DataFrame or dict with 'time' and 'value' (or the "
            f"column's name), or a tuple (times, values[, sigmas]); not {type(data).__name__}"
        ) from None
    value = "value" if "value" in names else column
    if "time" not in names or value not in names:
        raise SceneError(f"data: expected columns 'time' and 'value' (or '{column}'); it has {names}")

    def floats(name):
        return [float(v) for v in data[name]]

    return floats("time"), floats(value), floats("sigma") if "sigma" in names else None


class FitResult:
    """A fit (``monolayer fit``): the fitted values and how well the data
    determine them.

    ``params``, ``start``, ``stderr``
        pandas Series by key: the fitted values, where the fit started,
        their standard errors (``None`` when ``JᵀJ`` is singular).
    ``correlation``
        The parameters' correlation matrix, a DataFrame (``None`` when
        singular).
    ``identifiable``, ``rank_deficient``, ``max_correlation``, ``singular_values``, ``warnings``
        Whether every parameter is determined (the relative Jacobian of
        full rank, no |correlation| above 0.99), and the sentences saying
        which are not.
    ``iterations``, ``evaluations``, ``termination``, ``rss``, ``s2``
        Levenberg–Marquardt's iterations, the runs, why it stopped,
        ``Σ r²`` and ``s² = Σ r²/(m − p)``.
    ``data``, ``curve``
        DataFrames: the data with the model at their times (``time``,
        ``data``, ``sigma``, ``model``, ``residual``); the fitted model's
        whole series (``time``, ``value``).
    ``scene_file``
        The fitted scene file's text (``None`` for ``s8-bar``), to write and
        ``monolayer run``.
    ``written``
        The files written with ``out=``.
    """

    def __init__(self, raw):
        import pandas as pd

        keys = raw["keys"]
        self.column = raw["column"]
        self.label = raw["label"]
        self.params = pd.Series(raw["values"], index=keys, name="value")
        self.start = pd.Series(raw["start"], index=keys, name="start")
        self.stderr = None if raw["stderr"] is None else pd.Series(raw["stderr"], index=keys, name="stderr")
        correlation = raw["correlation"]
        self.correlation = None if correlation is None else pd.DataFrame(correlation, index=keys, columns=keys)
        self.identifiable = raw["identifiable"]
        self.rank_deficient = raw["rank_deficient"]
        self.max_correlation = raw["max_correlation"]
        self.singular_values = list(raw["singular_values"])
        self.warnings = list(raw["warnings"])
        self.iterations = raw["iterations"]
        self.evaluations = raw["evaluations"]
        self.termination = raw["termination"]
        self.rss = raw["rss"]
        self.s2 = raw["s2"]
        sigma = raw["data_sigmas"]
        self.data = pd.DataFrame(
            {
                "time": raw["data_times"],
                "data": raw["data_values"],
                "sigma": sigma,
                "model": raw["model"],
            }
        )
        self.data["residual"] = (self.data["model"] - self.data["data"]) / self.data["sigma"]
        self.curve = pd.DataFrame({"time": raw["curve_times"], "value": raw["curve_values"]})
        self.scene_file = raw["scene_file"]
        self.written = list(raw.get("written", []))

    def __repr__(self):
        se = self.stderr if self.stderr is not None else [float("nan")] * len(self.params)
        rows = ", ".join(f"{k} = {v:.6g} ± {s:.2g}" for k, v, s in zip(self.params.index, self.params, se))
        return f"<FitResult {self.label} `{self.column}`: {rows}; identifiable: {self.identifiable}>"

    def plot(self, ax=None):
        """The data (points, with their σ as error bars when given) against
        the fitted series (a line) on matplotlib axes ``ax`` (new ones when
        ``None``); returns the axes."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        weighted = not (self.data["sigma"] == 1.0).all()
        ax.errorbar(
            self.data["time"],
            self.data["data"],
            yerr=self.data["sigma"] if weighted else None,
            fmt="o",
            markersize=3,
            label="data",
        )
        ax.plot(self.curve["time"], self.curve["value"], "-", label="fit")
        ax.set_xlabel("time")
        ax.set_ylabel(self.column)
        ax.set_title(f"{self.label}: {self.column}, data and fit")
        ax.legend()
        return ax


def fit(scene, data, column, params, overrides=None, seed=None, out=None):
    """Fits ``params`` of ``scene`` to ``data`` of ``column`` (``monolayer
    fit``): Levenberg–Marquardt on ``r_i = (model(t_i) − value_i)/σ_i``
    (the model's series interpolated linearly at ``t_i``), the Jacobian
    exact from the forward sensitivities, bounds by a logit transform (on a
    log scale for positive bounds). Returns a :class:`FitResult`.

    scene, overrides, seed
        As for :func:`monolayer.run` (stretch scenes in the plane on a fixed
        topology), or ``"s8-bar"``: S8's single element (``bar.k``,
        ``bar.gamma``, ``bar.eps_c``, ``bar.n``; column ``stress``).
    data
        A CSV file's path (``time,value[,sigma]``), a DataFrame or dict with
        ``time``, ``value`` (or the column's name) and optionally
        ``sigma``, or ``(times, values[, sigmas])``. Without σ the fit is
        unweighted.
    column
        ``reaction`` or an energy column (``energy_nodal``, …); ``stress``
        for ``s8-bar``.
    params
        ``{key: (lo, hi)}`` (started at the scene's value) or
        ``{key: (lo, hi, start)}``.
    out
        A folder for the command line's files: ``fit.csv``,
        ``fit_params.csv``, ``fit.png``, ``fitted.toml``.

    Bad input (data, bounds, an unknown key or column, a scene that has no
    sensitivities) raises :class:`SceneError` naming its cause.
    """
    name, text, sets, seed = _scene(scene, overrides, seed)
    times, values, sigmas = _data(data, column)
    raw = _native.fit(
        name,
        times,
        values,
        sigmas,
        str(column),
        _bounds(params),
        text=text,
        sets=sets,
        seed=seed,
        out=None if out is None else os.fspath(out),
    )
    return FitResult(raw)
