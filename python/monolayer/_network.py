"""Bar networks (trusses) in the plane or in space, built from numpy arrays
and solved by the library's Newton (sparse Cholesky, exact tangents)."""

import numpy as np

from . import _native
from ._errors import NetworkError

_LAW_PARAMETERS = {
    "elastic": (),
    "active": ("gamma", "eps_c"),
    "power": ("gamma", "eps_c", "n"),
    "maxwell": ("eta",),
    "dashpot": ("eta",),
}


def _per_item(name, value, count, dtype=np.float64):
    """``value`` (a scalar or one value per item) as a contiguous array of
    ``count`` values."""
    a = np.asarray(value, dtype=dtype)
    if a.ndim == 0:
        a = np.full(count, a, dtype=dtype)
    if a.shape != (count,):
        raise NetworkError(f"{name} has shape {a.shape}: expected a scalar or ({count},)")
    return np.ascontiguousarray(a)


def _indices(name, value, what="node indices"):
    a = np.asarray(value)
    if a.size == 0:
        a = a.astype(np.int64)
    if a.dtype.kind not in "iu":
        raise NetworkError(f"{name} must hold integer {what} (got dtype {a.dtype})")
    if a.dtype.kind == "u" and a.size and a.max() > np.iinfo(np.int64).max:
        raise NetworkError(f"{name}: {a.max()} is not an index")
    return np.ascontiguousarray(a.astype(np.int64, copy=False))


class Solution:
    """A solved state: ``positions`` (n, D), ``reactions`` (n, D; the
    residual at constrained DOFs, 0 at free ones), ``tensions`` and
    ``strains`` (one per bar, positive in tension), ``energy``, and
    ``report`` (Newton's: ``iterations``, ``residual_norm``,
    ``force_scale``, ``stop``, ``factorizations``, ``shifted_iterations``,
    ``cut_iterations``, ``history`` of ``‖g‖₂``, ``seconds``)."""

    def __init__(self, positions, reactions, tensions, strains, energy, report):
        self.positions = positions
        self.reactions = reactions
        self.tensions = tensions
        self.strains = strains
        self.energy = energy
        self.report = report

    @property
    def iterations(self):
        """Newton iterations."""
        return self.report["iterations"]

    def __repr__(self):
        r = self.report
        return (
            f"Solution({r['iterations']} iterations, ‖g‖ = {r['residual_norm'] + 0.0:.2e}, "
            f"stop={r['stop']}, energy={self.energy:.6g})"
        )


class Network:
    """A bar network in the plane (nodes ``(n, 2)``) or in space
    (``(n, 3)``): bars of any built-in law, supports, nodal loads.

    Build it with :meth:`add_bars`, :meth:`fix` and :meth:`add_loads` (each
    takes whole arrays), then :meth:`solve`. Every bar's energy is the
    library's ``NodalBar`` of its law; residual and tangent come from
    automatic differentiation (checked by :meth:`check_tangents`).

    >>> import numpy as np, monolayer
    >>> net = monolayer.Network(np.array([[0.0, 0.0], [1.0, 0.0]]))
    >>> net.add_bars([[0, 1]], k=10.0)
    array([0])
    >>> net.fix([0, 0, 1], components=[0, 1, 1])
    >>> net.add_loads([1], [[0.5, 0.0]])
    >>> round(float(net.solve().tensions[0]), 9)
    0.5
    """

    def __init__(self, nodes):
        nodes = np.ascontiguousarray(nodes, dtype=np.float64)
        if nodes.ndim != 2:
            raise NetworkError(f"nodes has shape {nodes.shape}: expected (n, 2) or (n, 3)")
        self._core = _native.NetworkCore(nodes)

    @property
    def dim(self):
        """2 in the plane, 3 in space."""
        return self._core.shape()[2]

    @property
    def n_nodes(self):
        """The number of nodes."""
        return self._core.shape()[0]

    @property
    def n_bars(self):
        """The number of bars."""
        return self._core.shape()[1]

    def add_bars(self, pairs, k, rest=None, law="elastic", **params):
        """Adds bars between the node pairs ``pairs`` (``(m, 2)`` ints).

        ``k``: the stiffness of the strain energy ``½ k (l/L − 1)²`` (a
        spring ``½ k_s (l − L)²`` is ``k = k_s L²``); ``rest``: the rest
        length ``L`` (``None`` or NaN: the bar's length at the current
        positions, stress-free).
        ``law`` is one of the library's laws, with its parameters as
        keywords (each a scalar or one value per bar):

        * ``"elastic"``;
        * ``"active"`` (``gamma``, ``eps_c``): ``L̇ = γ (l − (1 + ε_c) L)``;
        * ``"power"`` (``gamma``, ``eps_c``, ``n``): ``L̇/L = γ/(ε+1) ·
          sign(ε − ε_c)|ε − ε_c|^n``;
        * ``"maxwell"`` (``eta``): ``σ̇ = k (ε̇ − σ/η)``;
        * ``"dashpot"`` (``eta``): a viscous branch.

        Rate laws advance by one θ-step of :meth:`set_time_step` per solve
        and :meth:`commit`; a later change to the network (bars, supports,
        loads, time step) keeps the history the existing bars have
        committed. A rate law's tension is ``dW/dl`` of the step's
        incremental energy (the rest length's dependence on ``l`` included),
        not ``k ε / L``. Returns the new bars' indices.
        """
        pairs = _indices("pairs", pairs)
        if pairs.size == 0:
            pairs = pairs.reshape(0, 2)
        if pairs.ndim != 2 or pairs.shape[1] != 2:
            raise NetworkError(f"pairs has shape {pairs.shape}: expected (m, 2)")
        m = len(pairs)
        if law not in _LAW_PARAMETERS:
            known = ", ".join(_LAW_PARAMETERS)
            raise NetworkError(f"unknown law {law!r} (known: {known})")
        rest = np.nan if rest is None else rest
        arrays = [(name, _per_item(name, v, m)) for name, v in params.items()]
        first = self.n_bars
        self._core.add_bars(
            np.ascontiguousarray(pairs), _per_item("k", k, m), _per_item("rest", rest, m), law, arrays
        )
        return np.arange(first, first + m)

    def fix(self, nodes, components=None, values=None):
        """Holds DOFs: component ``components[i]`` of node ``nodes[i]``
        (``components=None``: every component of each node) at
        ``values[i]`` (``None`` or NaN: where it is now). A prescribed value
        moves the node there at the next solve. Fixing a DOF that is already
        fixed sets its new value (a displacement ramped step by step); one
        call naming a DOF twice with two values is an error."""
        nodes = _indices("nodes", nodes).ravel()
        if components is None:
            d = self.dim
            nodes, components = np.repeat(nodes, d), np.tile(np.arange(d), len(nodes))
        else:
            components = _indices("components", components, "components (0, 1 or 2)").ravel()
            if components.size == 1:
                components = np.full(len(nodes), components[0], dtype=np.int64)
        components = _per_item("components", components, len(nodes), dtype=np.int64)
        values = _per_item("values", np.nan if values is None else values, len(nodes))
        seen = {}
        for node, c, v in zip(nodes.tolist(), components.tolist(), values.tolist()):
            w = seen.setdefault((node, c), v)
            if not (w == v or (np.isnan(w) and np.isnan(v))):
                raise NetworkError(f"node {node}, component {c} is given two values in one call: {w} and {v}")
        self._core.fix(np.ascontiguousarray(nodes), components, values)

    def add_loads(self, nodes, forces):
        """Applies the forces ``forces`` (``(m, D)``) at the nodes
        ``nodes`` (dead loads)."""
        nodes = _indices("nodes", nodes).ravel()
        forces = np.ascontiguousarray(np.atleast_2d(np.asarray(forces, dtype=np.float64)))
        self._core.add_loads(np.ascontiguousarray(nodes), forces)

    def set_time_step(self, dt, theta=1.0):
        """The time step of the rate laws and θ of their scheme (½: second
        order; 1: backward Euler, the default)."""
        self._core.set_time_step(float(dt), float(theta))

    def solve(self, residual=1e-10, max_iterations=50, line_search=True):
        """Solves for equilibrium from the current positions with the
        library's Newton (converged when ``‖g‖₂ ≤ residual`` times the gross
        force ``‖Σ_e |g_e|‖₂``), the GIL released. Returns a
        :class:`Solution` whose ``report["stop"]`` says why it stopped:
        ``"Converged"``; ``"RoundOffFloor"`` when the residual cannot fall
        further in double precision but is within 10⁻⁴ of the gross force
        (stiff networks); ``"FarBelowTolerance"`` or ``"SoftDirection"``.
        Raises :class:`ConvergenceError` (the positions left at the last
        accepted iterate) if Newton fails — including a round-off floor
        above 10⁻⁴ of the forces (stiffness times the coordinates' round-off
        as large as the loads: rescale the problem). Ctrl-C stops the solve
        between iterations (``KeyboardInterrupt``, the positions at the last
        accepted iterate)."""
        if isinstance(max_iterations, bool) or int(max_iterations) != max_iterations or max_iterations < 1:
            raise NetworkError(f"max_iterations {max_iterations!r}: expected an integer ≥ 1")
        report = self._core.solve(float(residual), int(max_iterations), bool(line_search))
        tensions, strains = self._core.bar_measures()
        return Solution(
            self._core.positions(),
            self._core.reactions(),
            tensions,
            strains,
            self._core.energy(),
            report,
        )

    def commit(self):
        """Ends the time step at the current state: the rate laws' history
        (rest lengths, stresses) moves forward. Elastic bars are unchanged."""
        self._core.commit()

    @property
    def positions(self):
        """The current node positions, ``(n, D)``."""
        return self._core.positions()

    @positions.setter
    def positions(self, x):
        x = np.ascontiguousarray(x, dtype=np.float64)
        if x.shape != (self.n_nodes, self.dim):
            raise NetworkError(f"positions: shape {x.shape}, expected {(self.n_nodes, self.dim)}")
        self._core.set_positions(x.ravel())

    def energy(self):
        """The total energy at the current positions."""
        return self._core.energy()

    def check_tangents(self):
        """The tangent checker on every bar at the current positions:
        hand-derived vs AD vs central finite differences. Returns the worst
        relative errors and ``passes`` (exact paths within 1e-10, finite
        differences within 1e-6; a residual is judged against at least the
        one the tangent gives to a displacement of 10⁻³ of the coordinates,
        so a stress-free bar passes). A network without bars has nothing to
        check and does not pass."""
        return self._core.check_tangents()

    def tangent(self):
        """The assembled tangent over the free DOFs at the current
        positions, as a ``scipy.sparse.csc_matrix`` (both triangles). Row
        ``r`` is global DOF ``free_dofs[r]`` (``D · node + component``)."""
        try:
            import scipy.sparse
        except ImportError as e:
            raise ImportError("Network.tangent() returns a scipy.sparse matrix: pip install scipy") from e
        data, indices, indptr, n, _ = self._core.tangent()
        return scipy.sparse.csc_matrix((data, indices, indptr), shape=(n, n))

    @property
    def free_dofs(self):
        """The global DOF (``D · node + component``) of each unknown, in
        the order of :meth:`tangent`'s rows."""
        return self._core.free_dofs()

    def __repr__(self):
        n, m, d = self._core.shape()
        return f"Network({n} nodes, {m} bars, {d}D)"
