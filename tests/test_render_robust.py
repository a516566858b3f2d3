"""Rendering never raises on a finite state (``seat_env.envs.render``)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import seat_env  # noqa: F401  (registers the ids)
from seat_env.envs.render import FRAME_SIZE

pytest.importorskip("matplotlib")


def _frame_ok(frame):
    assert frame.shape == (FRAME_SIZE[1], FRAME_SIZE[0], 3) and frame.dtype == np.uint8


def test_terminal_step_of_a_large_fast_bump_renders():
    """A 1 m bump at 30 m/s throws the truck far out (a non-physical end): the frame still draws."""
    env = gym.make("SeatEnv/TruckSeatBump-v2", render_mode="rgb_array", terminate_on_end_stop=False,
                   excitation_kwargs={"height": 1.0, "speed": 30.0}, random_phase=False)  # the bump at 1 s
    env.reset(seed=0)
    a = np.zeros(1, np.float32)
    for _ in range(env.unwrapped.config.n_steps):
        *_, term, trunc, info = env.step(a)
        if term or trunc:
            break
    assert term and info["nonphysical"]
    assert np.all(np.isfinite(env.unwrapped.sim.state)) and np.abs(env.unwrapped.sim.state).max() > 1e6
    _frame_ok(env.render())


@pytest.mark.parametrize("env_id", ["SeatEnv/PaperSeat-v2", "SeatEnv/TruckSeat-v2"])
@pytest.mark.parametrize("value", [1e300, -1e300, 1e-300, 3.0])
def test_any_finite_state_renders(env_id, value):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(1, np.float32))
    sim = env.unwrapped.sim
    sim.W[sim._blocks["state"][0]:, 0] = value  # every block at once: state, knots, outputs, ...
    env.unwrapped._trace.append((float(sim.t[0]), value, value))
    _frame_ok(env.render())
