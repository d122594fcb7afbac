"""monolayer — the hybrid cell-centred/vertex model of cell monolayers and
aggregates, and the energy-based element framework under it, from Python.

Scenes::

    import monolayer
    monolayer.scenes()                       # {name: description}
    r = monolayer.run("s5", overrides={"tissue.dt": 0.05}, seed=3)
    r.series                                 # a pandas DataFrame
    r.summary["final_reaction"]

Bar networks::

    net = monolayer.Network(nodes)           # (n, 2) or (n, 3)
    net.add_bars(pairs, k=1.0)
    net.fix(pinned)
    net.add_loads(loaded, forces)
    sol = net.solve()                        # positions, reactions, tensions

Run folders and sweeps::

    run = monolayer.open("out/s7")           # any run folder: series, frames
    run.frame(84).cells                      # a DataFrame per cell, by cell_id
    monolayer.plot.tissue(run.frame(84), cells="area_change", edges="tension")
    monolayer.sweep("s5", {"tissue.nodal[0].k": [0.5, 1.0]},
                    executor=client.get_executor())   # sweep.csv's table

Runs are the command line's ``monolayer run``: the same scene files, keys
(``monolayer.keys()``), outputs and error messages; results equal the
command line's bit for bit.
"""

import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from . import _native
from ._errors import ConvergenceError, MonolayerError, NetworkError, RunError, SceneError
from ._network import Network, Solution
from ._open import open
from ._results import Frame, RunResult, read_series
from ._sweep import sweep
from ._fit import FitResult, fit, sensitivities
from . import plot

__version__ = _native.__version__

__all__ = [
    "ConvergenceError",
    "FitResult",
    "DEFAULT_SCENE",
    "Frame",
    "MonolayerError",
    "Network",
    "NetworkError",
    "RunError",
    "RunResult",
    "STEERED_KEYS",
    "SceneError",
    "Solution",
    "columns",
    "fit",
    "keys",
    "open",
    "plot",
    "read_series",
    "run",
    "scene_file",
    "scenes",
    "sensitivities",
    "sweep",
    "template",
    "validate",
]

#: The scene ``run()`` runs when none is named.
DEFAULT_SCENE = _native.DEFAULT_SCENE


def scenes():
    """The built-in scenes, ``{name: description}`` in the order of
    ``monolayer scenes``."""
    return dict(_native.scenes())


def template(name):
    """The scene file (TOML text) of the built-in scene ``name``: every key
    with its value, to edit and run (``monolayer template NAME``)."""
    return _native.template(name)


def keys():
    """Every key a scene file may hold, with its type, range, default, unit
    and meaning, as a Markdown table (``monolayer keys``)."""
    return _native.keys_markdown()


def columns():
    """Every column a run's ``series`` may hold, with its unit and meaning,
    as a Markdown table (``monolayer columns``)."""
    return _native.columns_markdown()


def _plain(value):
    """``value`` with numpy scalars and arrays (as a sweep over
    ``np.arange`` gives them) turned into Python's own ints, floats, bools
    and lists, inside lists and dicts too."""
    try:
        import numpy as np
    except ImportError:  # pragma: no cover - numpy is a dependency
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _integer(name, value, low, high=None, span=None):
    """``value`` as an int ≥ ``low`` (and < ``high``; numpy integers too, not
    a bool or a float), else :class:`SceneError` naming ``name`` and the
    range (``span``, or ``≥ low``)."""
    value = _plain(value)
    if isinstance(value, bool) or not isinstance(value, int) or value < low or (high is not None and value >= high):
        raise SceneError(f"{name} {value!r}: expected an integer {span or f'≥ {low}'}")
    return value


def _seed(seed):
    """The seed as the scene takes it (``geometry.seed``, an integer in
    ``[0, 2^63)``), or ``None``."""
    return None if seed is None else _integer("seed", seed, 0, 2**63, "in [0, 2^63)")


def _override_strings(overrides):
    """``{"table.key": value}`` (nested dicts flattened) as ``--set``
    strings, each value a TOML literal."""
    if overrides is None:
        return []
    if not isinstance(overrides, dict):
        raise SceneError("overrides: expected a dict {'table.key': value}")
    flat = []

    def walk(prefix, d):
        for k, v in d.items():
            key = f"{prefix}.{k}" if prefix else str(k)
            if isinstance(v, dict):
                walk(key, v)
            else:
                flat.append(f"{key}={_native.toml_literal(key, _plain(v))}")

    walk("", overrides)
    return flat


def _scene_args(scene):
    """``(scene name or path, scene-file text or None)`` of ``scene``."""
    if scene is None:
        return DEFAULT_SCENE, None
    if isinstance(scene, dict):
        return "from a dict", _native.toml_text(_plain(scene))
    if isinstance(scene, os.PathLike):
        return os.fspath(scene), None
    if isinstance(scene, str):
        return scene, None
    raise SceneError(f"scene: expected a built-in name, a scene file's path or a dict, not {type(scene).__name__}")


class _Progress:
    """The default progress display: one line on stderr, rewritten."""

    def __init__(self, label):
        self.label = label
        self.started = time.monotonic()
        self.last = None

    def __call__(self, step, total, iterations, residual):
        now = time.monotonic()
        if self.last is not None and now - self.last < 0.2 and step < total:
            return
        self.last = now
        end = "\n" if step == total else ""
        sys.stderr.write(
            f"\r{self.label}: step {step}/{total}, {iterations} Newton iterations, "
            f"‖g‖ = {residual:.1e} ({now - self.started:.1f} s){end}"
        )
        sys.stderr.flush()


def run(
    scene=None,
    out=None,
    overrides=None,
    seed=None,
    progress=True,
    frames=None,
    force=False,
    time_limit=None,
    max_memory=None,
    formats="png",
    as_frame=None,
    frames_every=None,
    on_step=None,
):
    """Runs a scene, as ``monolayer run`` does, and returns a
    :class:`RunResult` (``series``, ``summary``, ``frames``, ``out``).

    scene
        A built-in name (``monolayer.scenes()``; default ``"s7"``), the path
        of a scene file (``.toml``), or a dict of the scene file's tables
        (``{"tissue": {...}, "geometry": {...}, ...}``, as
        ``monolayer.template(name)`` lays them out).
    out
        The output folder (``series.csv``, ``summary.json``,
        ``manifest.json``, ParaView frames, pictures). ``None``: a temporary
        folder, removed after the results are read.
    overrides
        Scene-file keys replaced before the scene is read, the command
        line's ``--set table.key=value``:
        ``{"tissue.dt": 0.05, "remodel.map": "split",
        "tissue.nodal[0].k": 0.5}`` (a nested dict
        ``{"tissue": {"dt": 0.05}}`` is the same). Values are Python bools,
        numbers, strings or lists; each is checked exactly as a value
        written in the file, and an error names the override.
        ``monolayer.keys()`` lists every key.
    seed
        The perturbation's seed (``--seed``; ``geometry.seed``): an integer
        in ``[0, 2^63)``, numpy integers included.
    progress
        ``True``: a progress line on stderr; ``False``: none; a callable
        ``f(step, total, iterations, residual)`` is called after every
        converged step (an exception it raises stops the run after that
        step, and is raised).
    frames
        ``None``: no geometry kept; ``"all"`` or a list of step numbers:
        those steps' :class:`Frame` (positions, bars with tension and
        strain, cells with area change) as numpy arrays in
        ``result.frames``.
    force, time_limit, max_memory, formats
        As ``--force`` (run in a folder holding other files), ``--time-limit
        S`` (stop after the step that passes S seconds: a ``RunError``),
        ``--max-memory`` (bytes; default: what the machine has) and
        ``--format`` (``"png"``, ``"svg"``, ``"png,svg"``, or ``"none"`` for no pictures).
    frames_every
        As ``--frames-every N``: a ParaView frame after every N-th step only
        (and the last step, and the pictured ones); ``None``: every step.
    as_frame
        The series as a pandas DataFrame (``True``), a dict of numpy arrays
        (``False``), or a DataFrame when pandas is installed (``None``).
    on_step
        ``None``, or a callable ``f(step, state)`` called after every
        converged step of a wound scene (s7 and its variants, or a scene
        file with ``[wound]``), before the step's remodelling. ``state`` is
        a dict: ``step``; ``time`` (the series' time); ``row``, the step's
        row of the series so far (a dict by ``series.csv`` column, the
        remodelling events not yet counted; an empty cell is ``None``);
        ``nodes``, the ``(n, 2)`` node positions; ``cell_id`` and
        ``cell_area``, each cell's id (its node) and area. ``f`` returns
        ``None`` (no change) or a dict of changes from the next step on:
        ``"wound.ring_factor"`` (the factor on the wound ring's ``ε_c``;
        it replaces the scene's schedule from then on; before the ablation
        it applies from the ablation), ``"tissue.nodal[i].k"`` and
        ``"tissue.vertex[i].k"`` (branch ``i``'s stiffness: every bar of the
        branch scaled by the ratio, the wound's weakened ones keeping their
        factor). Values are finite numbers > 0. An exception ``f`` raises,
        or a change it cannot make (a :class:`SceneError` naming the key),
        stops the run after that step — the folder consistent, its
        manifest ``interrupted`` — and is raised. The callback runs with
        the GIL on the simulation's thread: the run waits for it.

    The simulation runs with the GIL released. Ctrl-C stops it after the
    step in progress — the folder consistent, its manifest ``interrupted``
    — and raises ``KeyboardInterrupt``. Errors are :class:`SceneError`
    (with ``key`` and ``line`` for a scene file) and :class:`RunError`
    (with ``step`` and ``out``), carrying the command line's messages.
    """
    if on_step is not None and not callable(on_step):
        raise SceneError(f"on_step: expected None or a callable f(step, state), not {type(on_step).__name__}")
    name, text = _scene_args(scene)
    sets = _override_strings(overrides)
    seed = _seed(seed)
    if isinstance(frames, str):
        if frames != "all":
            raise SceneError(f'frames {frames!r}: expected None, "all" or a list of step numbers')
    elif frames is not None:
        try:
            frames = [_integer("frames: step", s, 1) for s in _plain(list(frames))]
        except TypeError:
            raise SceneError('frames: expected None, "all" or a list of step numbers') from None
    if frames_every is not None:
        frames_every = _integer("frames_every", frames_every, 0)
    max_memory = _memory(max_memory)
    if progress is True:
        progress = _Progress(Path(name).stem if text is None else name)
    elif progress is False:
        progress = None
    elif progress is not None and not callable(progress):
        raise SceneError("progress: expected True, False or a callable f(step, total, iterations, residual)")
    temporary = out is None
    folder = Path(tempfile.mkdtemp(prefix="monolayer-")) if temporary else Path(out)
    try:
        summary_text, kept = _run_native(name, folder, temporary, text=text, sets=sets, seed=seed,
                                         frames=frames, progress=progress, force=force,
                                         time_limit=time_limit, max_memory=max_memory,
                                         formats=formats, frames_every=frames_every,
                                         on_step=on_step)
        summary = json.loads(summary_text)
        series = read_series(folder / "series.csv", as_frame=as_frame)
        # a scene with a load parameter instead of a time (s2: force) has no time column
        times = dict(zip(_column(series, "step"), _column(series, "time"))) if "time" in series else {}
        kept = [Frame(f, times.get(f["step"])) for f in kept]
    finally:
        if temporary:
            shutil.rmtree(folder, ignore_errors=True)
    return RunResult(series, summary, kept, None if temporary else folder)


def _column(series, name):
    """A column of a series (DataFrame or dict) as a list."""
    values = series[name]
    return [v.item() if hasattr(v, "item") else v for v in list(values)]


def _memory(max_memory):
    """``max_memory`` (bytes) checked: ``None`` or a finite number > 0."""
    max_memory = _plain(max_memory)
    if max_memory is None:
        return None
    if isinstance(max_memory, bool) or not isinstance(max_memory, (int, float)) or not 0 < max_memory < float("inf"):
        raise SceneError(f"max_memory {max_memory!r}: expected a number of bytes > 0")
    return max_memory


def _run_native(name, folder, temporary, **args):
    """``_native.run_scene`` into ``folder``; for a temporary folder (removed
    afterwards) an error's ``out`` is ``None`` and its message says so."""
    try:
        return _native.run_scene(name, str(folder), **args)
    except (RunError, KeyboardInterrupt) as e:
        if not temporary:
            raise
        note = "(out=None: the run's temporary folder is removed; pass out= to keep it)"
        if isinstance(e, RunError):
            raise RunError(f"{e} {note}", step=e.step, out=None) from None
        raise KeyboardInterrupt(f"{e} {note}") from None


def scene_file(scene=None, overrides=None, seed=None):
    """The scene file (TOML text) a run of ``scene`` with ``overrides``
    and ``seed`` would run (arguments as in :func:`run`)."""
    name, text = _scene_args(scene)
    return _native.scene_file(name, text=text, sets=_override_strings(overrides), seed=_seed(seed))


def validate(scene=None, overrides=None, seed=None, max_memory=None, frames_every=None):
    """A dry run (``monolayer validate``): the scene read, its tissue and
    system built, its first steps solved in a scratch folder to time a
    step (about half a second; no output kept). Returns its sizes
    (``steps``, ``nodes``, ``unknowns``, ``tangent_nnz``, ``factor_nnz``)
    and estimates: ``memory`` and ``disk`` in bytes (the outputs of a run
    with ``frames_every``), and the wall time ``seconds`` with its pieces
    ``setup_seconds``, ``step_seconds`` (one step, the median of the
    ``probed_steps`` solved), ``iteration_seconds`` (one Newton
    iteration), ``remodel_seconds`` and ``frame_seconds`` (one frame).
    Raises what :func:`run` would raise before its first step."""
    name, text = _scene_args(scene)
    return _native.validate(
        name,
        text=text,
        sets=_override_strings(overrides),
        seed=_seed(seed),
        max_memory=_memory(max_memory),
        frames_every=None if frames_every is None else _integer("frames_every", frames_every, 0),
    )

#: The parameters an ``on_step`` callback of :func:`run` may change (``i``: a branch).
STEERED_KEYS = ("wound.ring_factor", "tissue.nodal[i].k", "tissue.vertex[i].k")
