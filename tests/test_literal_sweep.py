"""The literal sweep ``x_s = A sin(ω(t)·t)`` integrated exactly by the seat-only model.

The prescribed floor motion's closed form is evaluated at every RK4 stage, so ``PaperSeat``
with ``excitation_kwargs={"mode": "literal"}`` follows ``solve_ivp`` (DOP853, rtol 1e-11) fed
the exact input to 1e-5 m, although the chirp reaches ~620 Hz by 10 s (a cubic between 1 ms
knots was 5.9e-5 m off after 3 s, 6.3e-4 m after 10 s).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import seat_env  # noqa: F401  (registers the environments)
from seat_env.road import SprungMassSweep

#: the literal sweep is a reproduction mode of the -v0/-v1 ids (a -v2 episode draw refuses it)
pytestmark = pytest.mark.legacy_id


def _literal_error(duration: float) -> float:
    env = gym.make("SeatEnv/PaperSeat-v1", excitation_kwargs={"mode": "literal"}, episode_duration=duration)
    env.reset(seed=0)
    n = int(round(duration / 1e-3))
    x_h, t = np.empty(n), np.empty(n)
    for k in range(n):
        info = env.step(np.zeros(1, np.float32))[4]
        x_h[k], t[k] = info["x_h"], info["t"]
    seat = env.unwrapped.sim.base_params.seat
    x0 = env.unwrapped.config.initial_state
    sweep = SprungMassSweep(mode="literal")
    w2 = seat.k1 / seat.mass

    def rhs(tt, y):  # the linear seat law of sec. 4.3 with the exact floor motion, zero force
        return np.vstack([y[1], -w2 * (y[0] - sweep.sample(np.atleast_1d(tt))[0][0])])

    sol = solve_ivp(rhs, (0.0, duration), list(x0), method="DOP853", rtol=1e-11, atol=1e-13, t_eval=t,
                    vectorized=True)
    assert sol.success
    return float(np.abs(sol.y[0] - x_h).max())


def test_literal_sweep_matches_exact_input_reference_3s():
    assert _literal_error(3.0) <= 1e-5


@pytest.mark.slow
def test_literal_sweep_matches_exact_input_reference_10s():
    assert _literal_error(10.0) <= 1e-5


def test_truck_literal_sweep_matches_exact_input_reference():
    """The truck under the literal road sweep (0.3 mm, so the relief valve never acts), 2 s."""
    from seat_env.dynamics.truck import truck_rhs, truck_step
    from seat_env.envs.core import LITERAL_SWEEP_SUBSTEPS
    from seat_env.params import ModelParams, pack_truck
    from seat_env.road import RoadSweep

    dt, n = 1e-3, 2000
    col = pack_truck(ModelParams())[:, None].copy()
    road = RoadSweep(amplitude=3e-4, mode="literal")
    state, hist = np.zeros((12, 1)), []
    for k in range(n):
        z0, zd0 = road.sample(np.array([k * dt]))
        z1, zd1 = road.sample(np.array([(k + 1) * dt]))
        truck_step(state, col, np.vstack([z0, zd0]), np.vstack([z1, zd1]), np.zeros(1), dt,
                   LITERAL_SWEEP_SUBSTEPS["truck"], literal_sweep=(road.amplitude, road.right_phase, np.array([k * dt])))
        hist.append(state[:, 0].copy())
    sim = np.array(hist)

    def rhs(t, y):
        z, zd = road.sample(np.array([t]))
        return truck_rhs(y.reshape(12, 1), col, z, zd, np.zeros(1))[:, 0]

    atol = np.array([1e-12] * 5 + [1e-11] * 5 + [1e-4, 1e-14])
    sol = solve_ivp(rhs, (0.0, n * dt), np.zeros(12), method="DOP853", rtol=1e-10, atol=atol,
                    t_eval=np.arange(1, n + 1) * dt)
    assert sol.success
    ref = sol.y.T
    assert np.abs(ref[:, 10]).max() < 0.95 * ModelParams().hydraulic.relief_pressure
    scale = np.abs(ref).max(axis=0)[:11]  # the spool stays centred (zero command)
    err = np.abs(sim - ref).max(axis=0)[:11]
    # every state within 2e-5 of its peak, as in the smooth case (the interpolant: 13 %)
    assert np.all(err <= 2e-5 * scale), (err / scale).round(8)


@pytest.mark.parametrize("env_id", ["SeatEnv/PaperSeat-v1", "SeatEnv/TruckSeat-v1"])
def test_fused_literal_step_equals_the_public_kernels(env_id):
    from seat_env.dynamics.seat_only import seat_only_step
    from seat_env.dynamics.truck import truck_step

    env = gym.make(env_id, excitation_kwargs={"mode": "literal"}, episode_duration=0.3)
    env.reset(seed=0)
    sim = env.unwrapped.sim
    exc, dt, n_sub = sim.excitation, sim.dt, sim.n_sub
    state = sim.state.copy()
    params = sim.params.copy()
    rng = np.random.default_rng(4)
    t = 0.0
    for _ in range(300):
        a = rng.uniform(-1, 1, 1).astype(np.float32)
        env.step(a)
        z0, zd0 = exc.sample(np.array([t]))
        z1, zd1 = exc.sample(np.array([t + dt]))
        cmd = np.array([float(a[0]) * sim.action_scale])
        k0, k1 = np.vstack([z0, zd0]), np.vstack([z1, zd1])
        if sim.truck:
            truck_step(state, params, k0, k1, cmd, dt, n_sub, literal_sweep=(exc.amplitude, exc.right_phase, np.array([t])))
        else:
            seat_only_step(state, params, k0, k1, cmd, dt, n_sub, literal_sweep=(exc.amplitude, np.array([t])))
        t += dt
        assert np.array_equal(state, sim.state)


def test_literal_sweep_arguments_are_checked():
    from seat_env.dynamics.seat_only import seat_only_step
    from seat_env.params import ModelParams, pack_seat_only

    state, knots = np.zeros((2, 1)), np.zeros((2, 1))
    params = pack_seat_only(ModelParams().seat)[:, None].copy()
    with pytest.raises(ValueError, match="literal_sweep amplitude.*-0.1"):
        seat_only_step(state, params, knots, knots, np.zeros(1), 1e-3, 2, literal_sweep=(-0.1, np.zeros(1)))
    with pytest.raises(ValueError, match=r"literal_sweep t0 must have shape \(1,\)"):
        seat_only_step(state, params, knots, knots, np.zeros(1), 1e-3, 2, literal_sweep=(0.3, np.zeros(3)))


@pytest.mark.parametrize("mode", ["integrated", "literal"])
def test_an_env_compiles_the_literal_path_only_under_the_literal_sweep(mode):
    from seat_env.dynamics.seat_only import _seat_block, seat_block_interpolated
    from seat_env.dynamics.truck import step_block_one, step_block_one_interpolated
    from seat_env.envs._shell import SEAT_ONLY_STEP_INTERPOLATED, SMALL_TRUCK_STEPS, STEP_KERNELS

    truck = gym.make("SeatEnv/TruckSeat-v1", excitation_kwargs={"mode": mode})
    assert truck.unwrapped.sim._step_kernel is SMALL_TRUCK_STEPS[mode == "literal"]
    paper = gym.make("SeatEnv/PaperSeat-v1", excitation_kwargs={"mode": mode})
    assert paper.unwrapped.sim._step_kernel is (STEP_KERNELS["seat_only"][0] if mode == "literal"
                                             else SEAT_ONLY_STEP_INTERPOLATED)
    # a truck vector env (the vectorised kernel, serial and threaded) likewise
    from seat_env.dynamics.truck import _step_block, step_block_interpolated
    from seat_env.envs._shell import TRUCK_STEPS_INTERPOLATED

    for n, variant in ((9, 0), (300, 1)):
        venv = gym.make_vec("SeatEnv/TruckSeat-v1", num_envs=n, excitation_kwargs={"mode": mode})
        assert venv.unwrapped.sim._step_kernel is (STEP_KERNELS["truck"] if mode == "literal"
                                                   else TRUCK_STEPS_INTERPOLATED)[variant]
    # the copies for the other excitations read the path's switch as a compile-time False
    for full, interpolated in ((step_block_one, step_block_one_interpolated),
                               (_seat_block, seat_block_interpolated), (_step_block, step_block_interpolated)):
        assert full.py_func.__globals__["_literal_path"] is True
        assert interpolated.py_func.__globals__["_literal_path"] is False
