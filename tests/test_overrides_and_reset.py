"""An explicit ``seat_mass`` under domain randomisation, and the reset info's seat acceleration."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import seat_env  # noqa: F401  (registers the ids)


def test_seat_mass_is_honoured_under_randomize_and_the_rest_still_drawn():
    plain = gym.make("SeatEnv/TruckSeatRandom-v2")
    fixed = gym.make("SeatEnv/TruckSeatRandom-v2", seat_mass=95.0)
    for seed in (0, 1, 2):
        want = plain.reset(seed=seed)[1]["true_params"]
        got = fixed.reset(seed=seed)[1]["true_params"]
        assert got["seat"]["mass"] == 95.0
        assert want["seat"]["mass"] != 95.0
        # every other parameter is the draw of the same seed without the override
        assert got["truck"] == want["truck"] and got["hydraulic"] == want["hydraulic"]
        assert {k: v for k, v in got["seat"].items() if k != "mass"} == \
               {k: v for k, v in want["seat"].items() if k != "mass"}
        assert got["seat"]["k1"] != seat_env.params.SeatParams().k1  # still randomised
    sim = fixed.unwrapped.sim
    assert sim.params[seat_env.params.TRUCK_PARAM_NAMES.index("m_h"), 0] == 95.0  # what the kernel steps


def _eq34_accel(seat, x_h, xdot_h, x_s, xdot_s, nonlinear):
    """Chapter eq. (34): m_h ẍ_h = −F_h(d, ḋ) (+ U = 0), written out independently of the package."""
    d, dd = x_h - x_s, xdot_h - xdot_s
    if nonlinear:
        f = seat.k1 * d + seat.k2 * d ** 3 + seat.c1 * dd + seat.c2 * dd * abs(dd)
    else:  # sec. 4.3's linear state space: the spring k_h1 alone
        f = seat.k1 * d
    return -f / seat.mass


@pytest.mark.parametrize("law", ["linear", "nonlinear"])
def test_paper_seat_reset_info_reports_the_models_acceleration(law):
    env = gym.make("SeatEnv/PaperSeat-v2", seat_force_law=law)
    obs, info = env.reset(seed=0)
    sim = env.unwrapped.sim
    x_s, xdot_s = (float(v[0, 0]) for v in sim.excitation.sample(sim.excitation_shift))  # its start, t = 0
    x_h, xdot_h = env.unwrapped.config.initial_state
    seat = sim.true_params[0].seat
    want = _eq34_accel(seat, x_h, xdot_h, x_s, xdot_s, law == "nonlinear")
    assert float(sim.out[0, 0]) == pytest.approx(want, rel=1e-12)
    if law == "nonlinear":  # the case the linear formula got wrong (-1.43 instead of -6.44 m/s^2)
        assert abs(want - _eq34_accel(seat, x_h, xdot_h, x_s, xdot_s, False)) > 1.0


@pytest.mark.parametrize("law", ["linear", "nonlinear"])
def test_vector_reset_seat_accel_matches_the_model(law):
    env = gym.make_vec("SeatEnv/PaperSeat-v2", num_envs=2, seat_force_law=law, episode_duration=0.002)
    env.reset(seed=0)
    a = np.zeros((2, 1), np.float32)
    env.step(a)
    env.step(a)  # the episodes end here
    info = env.step(a)[4]  # NEXT_STEP autoreset: the reset info
    seat = env.sim.true_params[0].seat
    x_s, xdot_s = env.sim.excitation.sample(env.sim.excitation_shift)  # each env's start (t = 0), its own draw
    x_h, xdot_h = env.config.initial_state
    want = [_eq34_accel(seat, x_h, xdot_h, x_s[0, i], xdot_s[0, i], law == "nonlinear") for i in range(2)]
    np.testing.assert_allclose(info["seat_accel"], want, rtol=1e-12)


def test_a_dotted_key_is_looked_up_through_nested_mappings():
    from train.overrides import lookup

    cfg = {"algo_kwargs": {"learning_starts": 5000, "gamma": None}, "decimation": 5}
    assert lookup(cfg, "algo_kwargs.learning_starts") == 5000 and lookup(cfg, "decimation") == 5
    assert lookup(cfg, "algo_kwargs.gamma", "unset") is None  # a key set to None is set
    assert lookup(cfg, "algo_kwargs.tau", "unset") == "unset" and lookup(cfg, "decimation.k") is None
