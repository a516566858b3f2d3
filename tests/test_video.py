"""Video: frames per second of real time, and the frame-skip of ``render_mode="rgb_array_list"``."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import seat_env.envs.render as render_module
from seat_env.envs.seat_env import VIDEO_FPS


@pytest.fixture
def stamped_frames(monkeypatch):
    """Frames replaced by 1-pixel frames; the env time of each drawn frame is kept."""
    times: list[float] = []

    def draw(self, sim, i, trace):
        times.append(float(sim.t[i]))
        return np.zeros((1, 1, 3), np.uint8)

    monkeypatch.setattr(render_module.FrameRenderer, "__call__", draw)
    return times


def record_episode(env, times) -> list[float]:
    """The times of the frames RecordVideo would write for one episode (one render per reset/step)."""
    env.reset(seed=0)
    n = len(env.render())
    while True:
        *_, term, trunc, _ = env.step(np.zeros(1, np.float32))
        n += len(env.render())
        if term or trunc:
            assert n == len(times)
            return times


@pytest.mark.parametrize("fps, skip", [(None, 40), (50, 20), (30, 33), (1000, 1)])
def test_frames_match_duration_at_declared_fps(stamped_frames, fps, skip):
    duration = 0.2
    kw = {} if fps is None else {"render_fps": fps}
    env = gym.make("SeatEnv/TruckSeat-v2", render_mode="rgb_array_list", episode_duration=duration, **kw)
    assert env.unwrapped.frame_skip == skip
    declared = env.metadata["render_fps"]
    assert declared == pytest.approx(1.0 / (skip * 1e-3), rel=1e-12)
    times = record_episode(env, stamped_frames)
    steps = round(duration / 1e-3)
    assert len(times) == 1 + steps // skip
    # frame j shows t = j / fps: played at the declared rate the video runs in real time
    assert times == pytest.approx([j / declared for j in range(len(times))], abs=1e-12)


def test_default_video_fps_and_per_step_rate():
    assert gym.make("SeatEnv/TruckSeat-v2", render_mode="rgb_array_list").metadata["render_fps"] == VIDEO_FPS
    # rgb_array: one frame a step, so a per-step recorder (SB3's VecVideoRecorder) plays in real time
    assert gym.make("SeatEnv/TruckSeat-v2", render_mode="rgb_array").metadata["render_fps"] == 1000.0
    slow = gym.make("SeatEnv/TruckSeat-v2", render_mode="rgb_array", control_period=2e-3)
    assert slow.metadata["render_fps"] == 500.0


@pytest.mark.parametrize("bad", [0, -5, 1001, float("nan"), "25"])
def test_bad_render_fps(bad):
    with pytest.raises(ValueError, match="render_fps"):
        gym.make("SeatEnv/TruckSeat-v2", render_mode="rgb_array_list", render_fps=bad)


def test_render_fps_needs_the_list_mode():
    with pytest.raises(ValueError, match="render_fps.*rgb_array_list"):
        gym.make("SeatEnv/TruckSeat-v2", render_mode="rgb_array", render_fps=25)
