"""Protocols scripted from Python: :func:`run` with a per-step callback.

``monolayer.run(scene, on_step=f)`` calls ``f(step, state)`` after every
converged step of a wound scene; ``f`` may return changes of the scene's
parameters, applied from the next step on. This module is the package's
``run`` (``__init__`` imports it over the plain one): without ``on_step``
it is the plain run, unchanged.
"""

import json
import shutil
import tempfile
from pathlib import Path

from . import (
    _column,
    _integer,
    _memory,
    _override_strings,
    _plain,
    _Progress,
    _run_native,
    _scene_args,
    _seed,
)
from . import run as _plain_run
from ._errors import SceneError
from ._results import Frame, RunResult, read_series

__all__ = ["run", "STEERED_KEYS"]

#: The parameters an ``on_step`` callback may change (``i``: a branch).
STEERED_KEYS = ("wound.ring_factor", "tissue.nodal[i].k", "tissue.vertex[i].k")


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

    Every argument but ``on_step`` is that of the plain run (its
    documentation follows).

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
    """
    if on_step is None:
        return _plain_run(scene, out, overrides, seed, progress, frames, force, time_limit,
                          max_memory, formats, as_frame, frames_every)
    if not callable(on_step):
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
        times = dict(zip(_column(series, "step"), _column(series, "time"))) if "time" in series else {}
        kept = [Frame(f, times.get(f["step"])) for f in kept]
    finally:
        if temporary:
            shutil.rmtree(folder, ignore_errors=True)
    return RunResult(series, summary, kept, None if temporary else folder)


run.__doc__ += "\n    The plain run's arguments:\n" + (_plain_run.__doc__ or "").split("\n", 3)[-1]
