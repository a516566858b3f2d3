"""Physics checks: the compiled kernels against independent solutions.

* integration against ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10) with the exact,
  analytic inputs — this checks the RK4 kernel and its Hermite input interpolation;
* static equilibrium, energy conservation (undamped, actuator removed) with the potential
  energy written out here from the chapter's force law, and natural frequencies against the
  eigenvalues of mass and stiffness matrices assembled here from the geometry;
* the actuator's physical bounds (force = A·P_L, relief valve, spool stops).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import eigh

from seat_env.dynamics.seat_only import seat_only_rhs, seat_only_step
from seat_env.dynamics.stiffness import substep_analysis
from seat_env.dynamics.truck import TRUCK_OUTPUT_NAMES, truck_rhs, truck_step
from seat_env.envs.core import DEFAULT_SUBSTEPS
from seat_env.params import TRUCK_PARAM_NAMES, ModelParams, pack_seat_only, pack_truck, randomization_box
from seat_env.road import RoadSweep, SprungMassSweep

DT = 1e-3
P = {name: k for k, name in enumerate(TRUCK_PARAM_NAMES)}
OUT = {name: k for k, name in enumerate(TRUCK_OUTPUT_NAMES)}


def truck_col(**changes) -> np.ndarray:
    col = pack_truck(ModelParams())
    for name, value in changes.items():
        col[P[name]] = value
    return col


def undamped_passive(col: np.ndarray) -> np.ndarray:
    """Damping and actuator removed (A = 0 bypasses the kernel's positive-area validation)."""
    col = col.copy()
    for name in ("c_h1", "c_h2", "c_s1", "c_s2", "c_t1", "c_t2", "A"):
        col[P[name]] = 0.0
    return col


def spool_command(k: int, xv_max: float) -> float:
    return 0.6 * xv_max * math.sin(2 * math.pi * 3.0 * k * DT) + 0.3 * xv_max * math.sin(2 * math.pi * 17.0 * k * DT)


def integrate_truck_kernel(col, road, n_steps, n_sub, x0=None):
    state = np.zeros((12, 1)) if x0 is None else x0.reshape(12, 1).copy()
    p = col.reshape(-1, 1)
    hist = [state[:, 0].copy()]
    out = np.empty((len(TRUCK_OUTPUT_NAMES), 1))
    for k in range(n_steps):
        z0, zd0 = road.sample(np.array([k * DT]))
        z1, zd1 = road.sample(np.array([(k + 1) * DT]))
        u = np.array([spool_command(k, col[P["x_v_max"]])])
        truck_step(state, p, np.vstack([z0, zd0]), np.vstack([z1, zd1]), u, DT, n_sub, out=out)
        hist.append(state[:, 0].copy())
    return np.array(hist)


def integrate_truck_reference(col, road, n_steps, x0=None):
    """solve_ivp per control period (zero-order-hold command), exact analytic road."""
    p = col.reshape(-1, 1)
    y = np.zeros(12) if x0 is None else x0.copy()
    hist = [y.copy()]
    atol = np.array([1e-12] * 5 + [1e-11] * 5 + [1e-4, 1e-14])
    for k in range(n_steps):
        u = np.array([spool_command(k, col[P["x_v_max"]])])

        def f(t, yy):
            z, zd = road.sample(np.array([t]))
            return truck_rhs(yy.reshape(12, 1), p, z, zd, u)[:, 0]

        sol = solve_ivp(f, (k * DT, (k + 1) * DT), y, method="DOP853", rtol=1e-10, atol=atol)
        assert sol.success
        y = sol.y[:, -1]
        hist.append(y.copy())
    return np.array(hist)


@pytest.mark.parametrize("corner", ["nominal", "stiff_corner"])
def test_truck_matches_solve_ivp(corner):
    """1 s of road sweep (A = 1 cm) and a two-tone spool command against solve_ivp."""
    if corner == "nominal":
        col = truck_col()
    else:  # the stiffest corner of the randomisation box (light driver, stiff tires, stiff oil)
        box = randomization_box()
        col = truck_col(m_h=box["m_h"][0], c_t1=box["c_t1"][1], alpha=box["alpha"][1], c_h1=box["c_h1"][0])
    road = RoadSweep(amplitude=0.01)
    n = 1000
    ref = integrate_truck_reference(col, road, n)
    sim = integrate_truck_kernel(col, road, n, DEFAULT_SUBSTEPS["truck"])
    # the relief valve and spool stops never act here, so the ODE is smooth
    assert np.abs(ref[:, 10]).max() < 0.95 * col[P["P_relief"]]
    # non-trivial response
    assert np.abs(ref[:, 4]).max() > 1e-3 and np.abs(ref[:, 10]).max() > 1e5
    scale = np.abs(ref).max(axis=0)
    err = np.abs(sim - ref).max(axis=0)
    # RK4 at h = 0.25 ms: every state within 2e-5 of its own peak over the whole second
    assert np.all(err <= 2e-5 * scale), dict(zip(range(12), (err / scale).round(9)))


@pytest.mark.parametrize("nonlinear", [False, True])
def test_seat_only_matches_solve_ivp(nonlinear):
    """The chapter's seat plant over the integrated sweep (A = 0.3 m) with a force input."""
    col = pack_seat_only(ModelParams().seat).reshape(-1, 1)
    floor = SprungMassSweep(amplitude=0.3)

    def force(k):
        return np.array([200.0 * math.sin(2 * math.pi * 1.3 * k * DT) + 50.0 * math.cos(2 * math.pi * 23.0 * k * DT)])

    n = 2000
    y = np.array([0.1, 1.0])
    state = y.reshape(2, 1).copy()
    ref, sim = [y.copy()], [y.copy()]
    out = np.empty((1, 1))
    for k in range(n):
        U = force(k)

        def f(t, yy):
            z, zd = floor.sample(np.array([t]))
            return seat_only_rhs(yy.reshape(2, 1), col, z[0], zd[0], U, nonlinear)[:, 0]

        sol = solve_ivp(f, (k * DT, (k + 1) * DT), y, method="DOP853", rtol=1e-10, atol=1e-13)
        y = sol.y[:, -1]
        ref.append(y.copy())
        z0, zd0 = floor.sample(np.array([k * DT]))
        z1, zd1 = floor.sample(np.array([(k + 1) * DT]))
        seat_only_step(state, col, np.vstack([z0, zd0]), np.vstack([z1, zd1]), U, DT,
                       DEFAULT_SUBSTEPS["seat_only"], nonlinear=nonlinear, out=out)
        sim.append(state[:, 0].copy())
    ref, sim = np.array(ref), np.array(sim)
    err = np.abs(sim - ref).max(axis=0) / np.abs(ref).max(axis=0)
    # the linear law sees only the interpolated floor position (Hermite error O(h^4)); the
    # nonlinear law's damping also sees the interpolated floor velocity (O(h^3)), 19 m/s peak here
    assert np.all(err < (5e-6 if nonlinear else 1e-7)), err


def test_static_equilibrium_stays_at_rest():
    p = truck_col().reshape(-1, 1)
    state = np.zeros((12, 1))
    zero = np.zeros((4, 1))
    for _ in range(2000):
        truck_step(state, p, zero, zero, np.zeros(1), DT, 4)
    assert np.all(state == 0.0)


def _potential(k1, k2, d):
    return 0.5 * k1 * d**2 + 0.25 * k2 * d**4


def truck_energy(col, y):
    """Kinetic + spring potential energy, written out from the chapter's deflections."""
    g = {n: col[P[n]] for n in TRUCK_PARAM_NAMES}
    xu, thu, xs, ths, xh, vu, wu, vs, ws, vh = y[:10]
    S, T, TA, a1 = g["S"], g["T"], g["T"] + g["A_dual"], g["a1"]
    ds = [(xs - xu) + S * (math.sin(ths) - math.sin(thu)), (xs - xu) - S * (math.sin(ths) - math.sin(thu))]
    dt = [xu + TA * math.sin(thu), xu + T * math.sin(thu), xu - T * math.sin(thu), xu - TA * math.sin(thu)]
    dh = xh - xs - a1 * math.sin(ths)
    kinetic = 0.5 * (g["m_u"] * vu**2 + g["J_u"] * wu**2 + g["m_s"] * vs**2 + g["J_s"] * ws**2 + g["m_h"] * vh**2)
    pot = sum(_potential(g["k_s1"], g["k_s2"], d) for d in ds) + sum(_potential(g["k_t1"], g["k_t2"], d) for d in dt)
    pot += _potential(g["k_h1"], g["k_h2"], dh)
    return kinetic + pot


def test_energy_conserved_without_damping_and_actuator():
    col = undamped_passive(truck_col())
    p = col.reshape(-1, 1)
    state = np.zeros((12, 1))
    # large enough that the cubic springs and the sin/cos geometry matter
    state[:5, 0] = [0.02, 0.03, -0.05, 0.04, 0.08]
    zero = np.zeros((4, 1))
    e0 = truck_energy(col, state[:, 0])
    drift = 0.0
    for _ in range(2000):
        truck_step(state, p, zero, zero, np.zeros(1), DT, 4)
        drift = max(drift, abs(truck_energy(col, state[:, 0]) - e0))
    assert drift / e0 < 1e-7, drift / e0
    # and the damped model does dissipate
    p2 = truck_col().reshape(-1, 1)
    state2 = np.zeros((12, 1))
    state2[:5, 0] = [0.02, 0.03, -0.05, 0.04, 0.08]
    for _ in range(200):
        truck_step(state2, p2, zero, zero, np.zeros(1), DT, 4)
    assert truck_energy(truck_col(), state2[:, 0]) < 0.5 * e0


def mass_stiffness(col):
    g = {n: col[P[n]] for n in TRUCK_PARAM_NAMES}
    S, T, TA, a1 = g["S"], g["T"], g["T"] + g["A_dual"], g["a1"]
    M = np.diag([g["m_u"], g["J_u"], g["m_s"], g["J_s"], g["m_h"]])
    rows = [(g["k_s1"], [-1, -S, 1, S, 0]), (g["k_s1"], [-1, S, 1, -S, 0]),
            (g["k_t1"], [1, TA, 0, 0, 0]), (g["k_t1"], [1, T, 0, 0, 0]),
            (g["k_t1"], [1, -T, 0, 0, 0]), (g["k_t1"], [1, -TA, 0, 0, 0]),
            (g["k_h1"], [0, 0, -1, -a1, 1])]
    K = sum(k * np.outer(v, v) for k, v in rows)
    return M, K


def test_natural_frequencies_match_mass_stiffness_eigenvalues():
    col = undamped_passive(truck_col())
    M, K = mass_stiffness(col)
    w2, modes = eigh(K, M)
    f_expected = np.sqrt(w2) / (2 * np.pi)
    n = len(w2)
    # one env per mode: start on the mode shape at small amplitude, measure the period
    state = np.zeros((12, n))
    state[:5, :] = 1e-5 * modes / np.abs(modes).max(axis=0)
    p = np.repeat(col[:, None], n, axis=1)
    zero = np.zeros((4, n))
    steps = int(round(6.0 / f_expected.min() / DT))
    modal = np.empty((steps + 1, n))
    modal[0] = np.einsum("ij,ik,kj->j", modes, M, state[:5])
    for k in range(steps):
        truck_step(state, p, zero, zero, np.zeros(n), DT, 4)
        modal[k + 1] = np.einsum("ij,ik,kj->j", modes, M, state[:5])
    t = np.arange(steps + 1) * DT
    for j in range(n):
        x = modal[:, j]
        idx = np.flatnonzero((x[:-1] > 0) & (x[1:] <= 0))  # downward zero crossings
        tc = t[idx] + DT * x[idx] / (x[idx] - x[idx + 1])
        f_sim = (len(tc) - 1) / (tc[-1] - tc[0])
        assert len(tc) >= 5
        assert f_sim == pytest.approx(f_expected[j], rel=2e-4), (j, f_sim, f_expected[j])


def test_actuator_force_is_area_times_pressure_and_pressure_bounded():
    """Bang-bang spool command against a seat moving over a 2 cm road sweep."""
    col = truck_col()
    p = col.reshape(-1, 1)
    road = RoadSweep(amplitude=0.02)
    state = np.zeros((12, 1))
    out = np.empty((len(TRUCK_OUTPUT_NAMES), 1))
    prel, xvm, area = col[P["P_relief"]], col[P["x_v_max"]], col[P["A"]]
    max_p = max_xv = 0.0
    hit_relief = False
    for k in range(3000):
        z0, zd0 = road.sample(np.array([k * DT]))
        z1, zd1 = road.sample(np.array([(k + 1) * DT]))
        u = np.array([5.0 * xvm * (1.0 if (k // 200) % 2 == 0 else -1.0)])  # beyond the stops on purpose
        truck_step(state, p, np.vstack([z0, zd0]), np.vstack([z1, zd1]), u, DT, 4, out=out)
        assert out[OUT["actuator_force"], 0] == pytest.approx(area * state[10, 0], rel=1e-12, abs=1e-9)
        max_p = max(max_p, abs(state[10, 0]))
        max_xv = max(max_xv, abs(state[11, 0]))
        hit_relief |= abs(state[10, 0]) >= prel * (1 - 1e-9)
        assert np.all(np.isfinite(state))
    assert hit_relief, "the bang-bang command should drive the pressure to the relief setting"
    assert max_p <= prel * (1 + 1e-12)
    assert max_xv <= xvm * (1 + 1e-12)
    assert max_xv > 0.99 * xvm


def test_batched_equals_single():
    rng = np.random.default_rng(3)
    n = 70  # spans the serial kernel's blocks (64) and a partial block
    cols = np.stack([truck_col(m_h=m) for m in rng.uniform(50, 100, n)], axis=1)
    state = np.zeros((12, n))
    state[4] = rng.normal(0, 0.01, n)
    road = RoadSweep(amplitude=0.01, n_envs=n)
    singles = [state[:, i:i + 1].copy() for i in range(n)]
    for k in range(300):
        t0 = np.full(n, k * DT)
        z0, zd0 = road.sample(t0)
        z1, zd1 = road.sample(t0 + DT)
        u = rng.uniform(-1, 1, n) * 3e-3
        r0, r1 = np.vstack([z0, zd0]), np.vstack([z1, zd1])
        truck_step(state, cols, r0, r1, u, DT, 4)
        for i in range(n):
            truck_step(singles[i], cols[:, i:i + 1].copy(), r0[:, i:i + 1].copy(), r1[:, i:i + 1].copy(), u[i:i + 1], DT, 4)
    assert np.array_equal(state, np.hstack(singles))
    # the threaded kernel (N >= 256) gives the same numbers as the serial one
    big = 300
    cols_b = np.repeat(cols[:, :1], big, axis=1)
    sb = np.zeros((12, big))
    sb[4] = 0.01
    s1 = sb[:, :1].copy()
    rb = np.full((4, big), 1e-3)
    for _ in range(50):
        truck_step(sb, cols_b, rb, rb, np.full(big, 1e-3), DT, 4)
        truck_step(s1, cols_b[:, :1].copy(), rb[:, :1].copy(), rb[:, :1].copy(), np.full(1, 1e-3), DT, 4)
    assert np.array_equal(sb, np.repeat(s1, big, axis=1))


def test_default_substeps_follow_the_stiffness_analysis():
    report = substep_analysis()
    assert report.n_sub == DEFAULT_SUBSTEPS["truck"]
    # the fast modes the analysis is about are really there (> 1000 1/s)
    assert report.max_abs_eigenvalue > 1000.0
    # one substep fewer fails the accuracy criterion (so the default is the smallest)
    h = DT / (report.n_sub - 1)
    from seat_env.dynamics.stiffness import rk4_amplification

    z = -report.max_abs_eigenvalue * h
    assert abs(rk4_amplification(z) - math.exp(z)) > 0.01


def test_branch_free_sincos_matches_libm():
    """The kernels' vectorisable sin/cos agree with libm within 2 ulp over the documented range."""
    from seat_env._numerics import sincos

    rng = np.random.default_rng(0)
    x = np.concatenate([np.linspace(-0.3, 0.3, 20001), np.linspace(-50.0, 50.0, 20001),
                        rng.uniform(-1e6, 1e6, 20000),
                        [1e-12, -1e-300, 0.0, 0.25, 1.0, -3.0, math.pi / 4, math.pi / 2, math.pi, 1e5 * math.pi]])
    for v in x:
        s, c = sincos(float(v))
        assert abs(s - math.sin(v)) <= 4.5e-16, v
        assert abs(c - math.cos(v)) <= 4.5e-16, v
    # small angles (the roll of a running truck) to relative accuracy
    for v in np.linspace(-0.3, 0.3, 2001):
        s, c = sincos(float(v))
        assert s == pytest.approx(math.sin(v), rel=4e-16, abs=1e-300)
        assert c == pytest.approx(math.cos(v), rel=4e-16)
