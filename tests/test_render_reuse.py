"""Each env draws its frames on one figure built at its first frame (``seat_env.envs.render``).

The figure's artists are moved and relabelled per frame, never rebuilt, so these tests check
that a frame still shows only its own state: one drawn after many others, off-scale ones
included, equals pixel for pixel the frame a fresh figure draws for the same state.
"""

from __future__ import annotations

import copy
import pickle

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest

import seat_env  # noqa: F401  (registers the ids)
from seat_env.envs.render import render_frame

pytest.importorskip("matplotlib")

ACTION = np.full(1, 0.8, np.float32)


def fresh(env) -> np.ndarray:
    u = env.unwrapped
    return render_frame(u.sim, 0, u._trace)


def run(env, steps: int, every: int) -> list[np.ndarray]:
    """Step ``steps`` times with alternating full actions, rendering after every ``every``-th step."""
    frames = []
    for k in range(steps):
        env.step(ACTION if (k // 37) % 2 else -ACTION)
        if (k + 1) % every == 0:
            frames.append(env.render())
    return frames


@pytest.mark.parametrize("env_id", ["SeatEnv/PaperSeat-v2", "SeatEnv/TruckSeatRandom-v2"])
def test_frame_after_many_equals_fresh_frame(env_id):
    env = gym.make(env_id, render_mode="rgb_array", terminate_on_end_stop=False)
    env.reset(seed=3)
    frames = run(env, 300, 25)
    u = env.unwrapped
    np.testing.assert_array_equal(frames[-1], fresh(env))
    # an off-scale state (note shown, every part at its bound), then back to the true state
    first = u.sim._blocks["state"][0]  # every block from the state on: state, knots, outputs, ...
    saved = u.sim.W[first:, 0].copy()
    u.sim.W[first:, 0] = 1e300
    wild = env.render()
    np.testing.assert_array_equal(wild, fresh(env))
    u.sim.W[first:, 0] = saved
    np.testing.assert_array_equal(env.render(), frames[-1])
    # a new episode (new true parameters on the random task) on the same figure
    env.reset(seed=4)
    first = env.render()
    np.testing.assert_array_equal(first, fresh(env))
    run(env, 60, 20)
    np.testing.assert_array_equal(env.render(), fresh(env))


def test_different_states_give_different_frames():
    env = gym.make("SeatEnv/TruckSeat-v2", render_mode="rgb_array")
    env.reset(seed=0)
    a = run(env, 120, 120)[-1]
    b = run(env, 120, 120)[-1]
    h, w, _ = a.shape
    # the schematic below the readout box and the trace panel both moved, not only the numbers
    assert not np.array_equal(a[h // 3:, : w // 2], b[h // 3:, : w // 2])
    assert not np.array_equal(a[:, w // 2:], b[:, w // 2:])


def test_figure_is_built_once_per_env():
    env = gym.make("SeatEnv/TruckSeat-v2", render_mode="rgb_array")
    env.reset(seed=0)
    env.render()
    renderer = env.unwrapped._renderer
    fig = renderer._canvas.figure
    n_artists = sum(len(ax.get_children()) for ax in fig.axes)
    run(env, 40, 10)
    env.reset(seed=1)
    env.render()
    assert env.unwrapped._renderer is renderer and renderer._canvas.figure is fig
    assert sum(len(ax.get_children()) for ax in fig.axes) == n_artists
    other = gym.make("SeatEnv/TruckSeat-v2", render_mode="rgb_array")
    other.reset(seed=0)
    other.render()
    assert other.unwrapped._renderer is not renderer  # one figure per env
    env.close()
    assert env.unwrapped._renderer is None


@pytest.mark.parametrize("copier", [copy.copy, copy.deepcopy, lambda e: pickle.loads(pickle.dumps(e)),
                                    lambda e: cloudpickle.loads(cloudpickle.dumps(e))],
                         ids=["copy", "deepcopy", "pickle", "cloudpickle"])
def test_copies_of_a_rendering_env_draw_their_own_frames(copier):
    env = gym.make("SeatEnv/TruckSeat-v2", render_mode="rgb_array").unwrapped
    env.reset(seed=0)
    run(env, 50, 50)
    clone = copier(env)
    assert clone._renderer is None  # the figure is not copied; the clone builds its own
    np.testing.assert_array_equal(clone.render(), env.render())
    assert clone._renderer is not env._renderer
    clone.step(ACTION)
    env_frame = env.render()
    np.testing.assert_array_equal(clone.render(), fresh(clone))
    np.testing.assert_array_equal(env.render(), env_frame)  # the original's figure is untouched
