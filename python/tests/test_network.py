"""Bar networks from numpy arrays: statics a hand can check, the laws'
time integration, tangents, errors."""

import signal
import time

import numpy as np
import pytest

import monolayer
from monolayer import _native


def tripod():
    """Three legs from pinned feet to a loaded apex: statically determinate."""
    feet = np.array([[1.0, 0.0, 0.0], [-0.6, 0.9, 0.0], [-0.3, -1.1, 0.0]])
    apex = np.array([[0.1, 0.05, 1.5]])
    net = monolayer.Network(np.vstack([feet, apex]))
    net.add_bars([[0, 3], [1, 3], [2, 3]], k=1e3)
    net.fix([0, 1, 2])
    load = np.array([0.2, -0.1, -1.0])
    net.add_loads([3], [load])
    return net, load


def test_a_3d_truss_carries_its_load_with_the_bar_forces_of_its_statics():
    net, load = tripod()
    sol = net.solve()
    assert sol.report["stop"] == "Converged" and 1 <= sol.iterations <= 10
    x = sol.positions
    # equilibrium of the apex at its deformed position: Σ t_i e_i = P
    e = (x[3] - x[:3]) / np.linalg.norm(x[3] - x[:3], axis=1)[:, None]
    by_hand = np.linalg.solve(e.T, load)
    assert np.allclose(sol.tensions, by_hand, rtol=0, atol=1e-10 * np.linalg.norm(load))
    assert (sol.tensions < 0).all(), "a downward load compresses every leg"
    # the feet carry the load; the apex is free
    assert np.allclose(sol.reactions[:3].sum(axis=0), -load, atol=1e-12)
    assert np.all(sol.reactions[3] == 0)
    for k in range(3):
        assert np.allclose(sol.reactions[k], -e[k] * sol.tensions[k], atol=1e-10)
    # the strain of each leg is its tension's: t = k (l/L − 1)/L
    lengths = np.linalg.norm(x[3] - x[:3], axis=1)
    rest = np.linalg.norm(np.array([[0.1, 0.05, 1.5]]) - np.array([[1.0, 0, 0], [-0.6, 0.9, 0], [-0.3, -1.1, 0]]), axis=1)
    assert np.allclose(sol.strains, lengths / rest - 1, atol=1e-14)
    assert np.allclose(sol.tensions, 1e3 * sol.strains / rest, rtol=1e-12)


def test_a_prescribed_support_moves_its_node():
    net = monolayer.Network([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    net.add_bars([[0, 1], [1, 2]], k=[1.0, 3.0])
    net.fix([0, 0, 1, 2, 2], components=[0, 1, 1, 0, 1], values=[0.0, 0.0, np.nan, 2.2, 0.0])
    sol = net.solve()
    assert sol.positions[2, 0] == 2.2
    # two springs in series: equal tensions, strains in inverse ratio of k
    assert sol.tensions[0] == pytest.approx(sol.tensions[1], rel=1e-9)
    assert sol.strains[0] == pytest.approx(3.0 * sol.strains[1], rel=1e-8)
    assert sol.positions[1, 0] - 1.0 == pytest.approx(0.15, rel=1e-6)


@pytest.mark.parametrize("theta", [0.5, 1.0])
def test_a_maxwell_bar_creeps_under_a_dead_load_as_its_scheme_says(theta):
    # ε̇ = σ/η at constant σ: the first step jumps σ/k + θΔtσ/η, each next
    # one adds Δtσ/η exactly, whatever θ
    k, eta, dt, force, rest = 2.0, 5.0, 0.25, 0.3, 1.0
    net = monolayer.Network([[0.0, 0.0], [rest, 0.0]])
    net.add_bars([[0, 1]], k=k, law="maxwell", eta=eta)
    net.fix([0, 0, 1], components=[0, 1, 1])
    net.add_loads([1], [[force, 0.0]])
    net.set_time_step(dt, theta)
    sigma = force * rest  # the bar force is σ/L0
    for n in range(1, 6):
        sol = net.solve()
        net.commit()
        strain = sigma / k + theta * dt * sigma / eta + (n - 1) * dt * sigma / eta
        assert sol.positions[1, 0] == pytest.approx(rest * (1 + strain), rel=1e-9), n
        assert sol.tensions[0] == pytest.approx(force, rel=1e-9)


def test_an_active_bar_contracts_towards_its_homeostatic_strain():
    net = monolayer.Network([[0.0, 0.0], [1.0, 0.0]])
    net.add_bars([[0, 1]], k=1.0, law="active", gamma=0.5, eps_c=0.1)
    net.fix([0, 0, 1, 1], components=[0, 1, 0, 1], values=[0, 0, 1.2, 0])
    net.set_time_step(0.1)
    tensions = []
    for _ in range(30):
        tensions.append(net.solve().tensions[0])
        net.commit()
    # held at 1.2, L → l/(1 + ε_c): the tension relaxes to k ε_c/L
    final = 1.0 * 0.1 / (1.2 / 1.1)
    assert tensions[0] > tensions[-1] > final
    assert abs(tensions[-1] - final) < 0.2 * abs(tensions[0] - final)


def test_tangents_check_and_the_tangent_is_the_residuals_derivative():
    rng = np.random.default_rng(7)
    side = 6
    xy = np.array([(i + 0.5 * j, j * np.sqrt(3) / 2) for j in range(side) for i in range(side)])
    xy += rng.normal(0, 0.05, xy.shape)
    pairs = [(j * side + i, j * side + i + 1) for j in range(side) for i in range(side - 1)]
    pairs += [(j * side + i, (j + 1) * side + i) for j in range(side - 1) for i in range(side)]
    net = monolayer.Network(xy)
    net.add_bars(pairs, k=rng.uniform(0.5, 2.0, len(pairs)), rest=0.9)
    net.fix(range(side))
    net.positions = xy + rng.normal(0, 0.02, xy.shape)
    check = net.check_tangents()
    assert check["passes"] and check["bars"] == len(pairs), check
    assert check["tangent_ad_fd"] < 1e-6 and check["tangent_hand_ad"] < 1e-12
    K = net.tangent()
    free = net.free_dofs
    assert K.shape == (len(free), len(free)) and abs(K - K.T).max() < 1e-14
    # central differences of the residual: g(x + d) − g(x − d) = 2 K d + O(d³)
    d = rng.normal(0, 1e-5, len(free))
    x0 = net.positions.ravel().copy()

    def residual(step):
        x = x0.copy()
        x[free] += step
        net.positions = x.reshape(-1, 2)
        return net._core.tangent()[4]

    fd = residual(d) - residual(-d)
    assert np.allclose(fd, 2 * (K @ d), rtol=0, atol=1e-7 * np.abs(K @ d).max())


def test_the_lattice_from_numpy_is_the_lattice_built_in_rust():
    side = 20
    net = lattice(side)
    sol = net.solve()
    bars, _, iterations = _native.lattice_solve_native(side)
    assert net.n_bars == bars and sol.iterations == iterations


def lattice(side):
    """The benchmark's lattice (python/benches/network_bench.py), built with
    numpy: the bars in the order Rust pushes them (per node: right, up,
    up-left)."""
    j, i = np.divmod(np.arange(side * side), side)
    nodes = np.column_stack([i + 0.5 * j, j * np.sqrt(3) / 2])
    ids = np.arange(side * side).reshape(side, side)
    right = np.where(i + 1 < side, ids.ravel() + 1, -1)
    up = np.where(j + 1 < side, ids.ravel() + side, -1)
    up_left = np.where((j + 1 < side) & (i > 0), ids.ravel() + side - 1, -1)
    ends = np.column_stack([right, up, up_left]).ravel()
    starts = np.repeat(ids.ravel(), 3)
    keep = ends >= 0
    net = monolayer.Network(nodes)
    net.add_bars(np.column_stack([starts[keep], ends[keep]]), k=1.0, rest=0.96)
    net.fix(ids[:, 0])
    net.add_loads(ids[:, -1], np.tile([0.02, 0.0], (side, 1)))
    return net


def test_bad_networks_get_clear_errors():
    with pytest.raises(monolayer.NetworkError, match=r"expected \(n, 2\) or \(n, 3\)"):
        monolayer.Network(np.zeros((3, 4)))
    net = monolayer.Network(np.zeros((3, 2)) + np.arange(3)[:, None])
    with pytest.raises(monolayer.NetworkError, match=r"pairs\[1, 1\] names node 7, but the network has 3 nodes"):
        net.add_bars([[0, 1], [1, 7]], k=1.0)
    with pytest.raises(monolayer.NetworkError, match="unknown law 'rubber'"):
        net.add_bars([[0, 1]], k=1.0, law="rubber")
    with pytest.raises(monolayer.NetworkError, match="needs the parameter `eps_c`"):
        net.add_bars([[0, 1]], k=1.0, law="active", gamma=1.0)
    with pytest.raises(monolayer.NetworkError, match="takes no parameter `eta`"):
        net.add_bars([[0, 1]], k=1.0, eta=1.0)
    with pytest.raises(monolayer.NetworkError, match=r"k has shape \(3,\): expected a scalar or \(1,\)"):
        net.add_bars([[0, 1]], k=[1.0, 2.0, 3.0])
    with pytest.raises(monolayer.NetworkError, match="components"):
        net.fix([0], components=[2])
    with pytest.raises(monolayer.NetworkError, match="bar 0: "):
        net.add_bars([[0, 1]], k=-1.0)
        net.solve()
    assert net.n_bars == 1 and isinstance(monolayer.NetworkError("x"), ValueError)


def test_a_mechanism_raises_a_convergence_error():
    # nothing holds the bar: its rigid motions make the tangent singular
    net = monolayer.Network([[0.0, 0.0], [1.0, 0.0]])
    net.add_bars([[0, 1]], k=1.0)
    net.add_loads([1], [[0.1, 0.05]])
    with pytest.raises(monolayer.ConvergenceError) as e:
        net.solve(max_iterations=20)
    assert isinstance(e.value, RuntimeError) and e.value.history is not None
    assert np.isfinite(net.positions).all()


def creep(poke=None):
    """A Maxwell bar under a dead load over 6 steps, `poke(net)` applied
    before step 4: the end's position after each step."""
    net = monolayer.Network([[0.0, 0.0], [1.0, 0.0]])
    net.add_bars([[0, 1]], k=2.0, law="maxwell", eta=5.0)
    net.fix([0, 0, 1], components=[0, 1, 1])
    net.add_loads([1], [[0.3, 0.0]])
    net.set_time_step(0.25)
    xs = []
    for n in range(6):
        if n == 3 and poke is not None:
            poke(net)
        xs.append(net.solve().positions[1, 0])
        net.commit()
    return xs


@pytest.mark.parametrize(
    "poke",
    [
        lambda net: net.add_loads([1], [[0.0, 0.0]]),
        lambda net: net.set_time_step(0.25),
        lambda net: net.fix([0], components=[0]),
    ],
    ids=["a zero load", "the same time step", "a DOF fixed again"],
)
def test_a_change_to_the_network_keeps_the_committed_history(poke):
    plain = creep()
    assert np.all(np.diff(plain) > 0.01)  # it creeps at every step
    assert creep(poke) == pytest.approx(plain, rel=1e-12)


def test_a_bar_added_later_is_stress_free_at_the_current_positions():
    net = monolayer.Network([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    net.positions = [[0.0, 0.0], [2.0, 0.0], [0.0, 1.0]]
    net.add_bars([[0, 1]], k=1.0)
    net.fix([0, 1, 2])
    sol = net.solve()
    assert sol.tensions[0] == 0.0 and sol.strains[0] == 0.0


def test_forces_below_the_resolution_of_the_coordinates_are_an_error():
    # k = 1e15 on unit coordinates: their round-off times the stiffness
    # (0.2) exceeds the load; k = 1e6 is resolved to 1e-8
    for k in (1e6, 1e15):
        net = monolayer.Network([[0.0, 0.0], [1.0, 0.0]])
        net.add_bars([[0, 1]], k=k)
        net.fix([0])
        net.fix([1], components=[1])
        net.add_loads([1], [[0.1, 0.0]])
        if k < 1e10:
            assert net.solve().tensions[0] == pytest.approx(0.1, rel=1e-8)
        else:
            with pytest.raises(monolayer.ConvergenceError, match="rescale the problem"):
                net.solve()


def test_ctrl_c_stops_a_network_solve_between_iterations():
    # a sheared lattice without diagonals: a mechanism Newton cannot solve
    side = 150
    i, j = np.meshgrid(np.arange(side), np.arange(side))
    index = j * side + i
    x = np.c_[(i + 0.5 * j).ravel(), (j * np.sqrt(3) / 2).ravel()]
    pairs = np.r_[
        np.c_[index[:, :-1].ravel(), index[:, 1:].ravel()],
        np.c_[index[:-1].ravel(), index[1:].ravel()],
    ]
    net = monolayer.Network(x)
    net.add_bars(pairs, k=1.0, rest=0.96)
    net.fix(index[:, 0])

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGALRM, interrupt)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.3)
        started = time.perf_counter()
        with pytest.raises(KeyboardInterrupt):
            net.solve(max_iterations=2000)
        assert time.perf_counter() - started < 3.0
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    assert np.isfinite(net.positions).all()


def test_supports_and_empty_arrays_are_read_as_meant():
    net = monolayer.Network([[0.0, 0.0], [1.0, 0.0]])
    assert len(net.add_bars([], k=1.0)) == 0 and net.n_bars == 0
    net.fix([])
    with pytest.raises(monolayer.NetworkError, match="integer components"):
        net.fix([1], components=[0.7])
    with pytest.raises(monolayer.NetworkError, match="two values in one call"):
        net.fix([1, 1], components=[0, 0], values=[1.2, 1.5])
    with pytest.raises(monolayer.NetworkError, match="max_iterations"):
        net.solve(max_iterations=-1)
    # fixed again in a later call: the new value holds
    net.add_bars([[0, 1]], k=1.0)
    net.fix([0])
    net.fix([1, 1], components=[0, 1], values=[1.2, 0.0])
    net.fix([1], components=[0], values=[1.5])
    assert net.solve().positions[1, 0] == 1.5


def test_a_stress_free_network_passes_the_tangent_check():
    net = monolayer.Network([[0.0, 0.0], [1.0, 0.0], [0.3, 0.8]])
    net.add_bars([[0, 1], [1, 2], [0, 2]], k=[1.0, 2.0, 3.0])
    report = net.check_tangents()
    assert report["passes"] and report["residual_ad_fd"] < 1e-6, report
