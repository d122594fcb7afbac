"""Parameter sweeps whose points run on any ``concurrent.futures.Executor``.

This module exists so that a sweep reaches the engines Python users scale
out on — a ``dask.distributed`` client (``client.get_executor()``), loky,
a ``ProcessPoolExecutor``, an executor over Ray — with no scheduler of ours, and
still gives the very table ``monolayer sweep`` writes. Only the scheduling
is Python's: the points are the command line's (keys sorted by name, the
last key fastest in a grid), each runs as the command line's shard
``index/count`` runs it (its folder named by its values, its manifest, a
refused point's record), and the table is ``monolayer sweep --collect``'s
``sweep.csv``, read back with :func:`monolayer.read_series`. So the table is
the same however the points were spread, bit for bit.
"""

import concurrent.futures
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from . import _native
from ._errors import RunError, SceneError
from ._results import read_series


def _run_point(text, origin, directory, out, index, count, threads):
    """Runs point ``index`` of ``count`` of the sweep file ``text`` into
    ``out`` (what an executor's worker runs; a module-level function, so it
    pickles by name). Returns ``(index, completed, message)``."""
    completed, message = _native.sweep_run_point(text, origin, directory, out, index, count, threads)
    return index, completed, message


def _sweep_text(base, keys, mode):
    """The sweep file (TOML text) of ``base``, ``keys`` and ``mode``."""
    from . import _plain

    if isinstance(base, os.PathLike):
        base = os.fspath(base)
    if not isinstance(base, str):
        raise SceneError(f"base: expected a built-in scene's name or a scene file's path, not {type(base).__name__}")
    if not isinstance(keys, dict) or not keys:
        raise SceneError(
            "keys: expected a dict {'table.key': [values]} (or {'table.key': {'from': a, 'to': b}}) "
            "with at least one key"
        )
    if mode not in ("grid", "zip"):
        raise SceneError(f'mode {mode!r}: expected "grid" (every combination) or "zip" (the i-th values together)')
    swept = {}
    for key, values in keys.items():
        values = _plain(values)
        # a single value is a list of one, as in a sweep file
        swept[str(key)] = values if isinstance(values, (list, dict)) else [values]
    return _native.toml_text({"base": base, "mode": mode, "keys": swept})


def sweep(base=None, keys=None, executor=None, *, mode="grid", file=None, out=None, threads=None, progress=True):
    """Runs a parameter sweep, as ``monolayer sweep`` does, its points on
    ``executor``; returns the sweep's table (``sweep.csv``: a row per point
    with its values, ``status`` and summary) as a pandas DataFrame.

    base, keys, mode
        The sweep: ``base`` a built-in scene (``"s5"``) or a scene file's
        path; ``keys`` ``{"table.key": [values]}`` — any scene key
        (:func:`monolayer.keys`), a list of values, ``{"from": 1, "to": 3}``
        (integers) or ``{"from": 0.1, "to": 0.3, "count": 3}`` (evenly
        spaced floats); ``mode`` ``"grid"`` (every combination) or ``"zip"``
        (the i-th values together). As the sweep file's ``base``,
        ``[keys]`` and ``mode``.
    file
        Instead of ``base``/``keys``/``mode``: a sweep file (``.toml``), its
        ``base`` relative to it, exactly as ``monolayer sweep FILE`` reads it.
    executor
        ``None``: the points run one after another in this process. Else any
        ``concurrent.futures.Executor``: ``client.get_executor()`` of a
        ``dask.distributed`` client (tested on a two-process
        ``LocalCluster``), loky's ``get_reusable_executor()``, a
        ``ProcessPoolExecutor`` (tested), an executor over Ray. Each point is
        one task (a picklable call of :mod:`monolayer` on the worker), so
        workers need the package installed and ``out`` on a file system
        they share.
    out
        The sweep's folder (a folder per point, ``sweep.json``,
        ``sweep.csv``, ``sweep.png``), as ``monolayer sweep --out``.
        ``None``: a temporary folder, removed after the table is read —
        only for workers on this machine.
    threads
        The solver threads of each point's run: default all cores without
        an executor, 1 with one (its workers are the parallelism).
    progress
        ``True``: a line on stderr per point done; ``False``: none.

    A point that fails is a row whose ``status`` says so (its folder's
    ``manifest.json`` says why); when any did, :class:`RunError` is raised
    after every point has run, naming them, with the table as its
    ``table`` attribute. A malformed sweep is a :class:`SceneError` before
    any point runs. Ctrl-C without an executor stops after the point in
    progress.
    """
    if file is not None:
        if base is not None or keys is not None or mode != "grid":
            raise SceneError("file: give either a sweep file or base/keys/mode, not both")
        path = Path(file)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as e:
            raise SceneError(f"{path}: cannot read the sweep file ({e.strerror or e}); check the path") from None
        origin, directory = str(path), str(path.resolve().parent)
    else:
        if base is None or keys is None:
            raise SceneError("sweep: give base and keys (or file=, a sweep file)")
        text = _sweep_text(base, keys, mode)
        origin, directory = "sweep", os.getcwd()
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise SceneError(f"threads {threads!r}: expected an integer ≥ 1")
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise SceneError(
            f"executor: expected a concurrent.futures.Executor (with submit), not {type(executor).__name__}"
        )
    _, _, points = _native.sweep_points(text, origin, directory)
    if threads is None:
        threads = 1 if executor is not None else (os.cpu_count() or 1)
    temporary = out is None
    folder = Path(tempfile.mkdtemp(prefix="monolayer-sweep-")) if temporary else Path(out)
    try:
        table = _sweep_into(text, origin, directory, folder, points, executor, threads, progress)
    except RunError as e:
        if not temporary:
            raise
        note = "(out=None: the sweep's temporary folder is removed; pass out= to keep it)"
        raise RunError(f"{e} {note}", out=None, table=getattr(e, "table", None)) from None
    finally:
        if temporary:
            shutil.rmtree(folder, ignore_errors=True)
    return table


def _sweep_into(text, origin, directory, folder, points, executor, threads, progress):
    """Runs ``points`` into ``folder`` and returns the collected table (see
    :func:`sweep`)."""
    folder = folder.resolve()
    count, started = len(points), time.monotonic()
    names = {index: name for index, name, _ in points}
    calls = [(text, origin, directory, str(folder), index, count, threads) for index, _, _ in points]

    def report(index, completed, message):
        if progress:
            state = message if completed else f"failed: {message}"
            elapsed = time.monotonic() - started
            sys.stderr.write(f"point {index} ({names[index]}): {state} [{elapsed:.1f} s]\n")
            sys.stderr.flush()

    if executor is None:
        for call in calls:
            report(*_run_point(*call))
    else:
        futures = [executor.submit(_run_point, *call) for call in calls]
        try:
            for done in concurrent.futures.as_completed(futures):
                report(*done.result())
        except BaseException:
            for f in futures:
                f.cancel()
            raise
    path, failed = _native.sweep_collect(str(folder))
    table = read_series(path, as_frame=True)
    if failed is not None:
        raise RunError(failed, out=str(folder), table=table)
    return table
