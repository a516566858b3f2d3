"""The single Gymnasium environment: a thin shell over :class:`SeatSimulation` with N = 1."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .._views import IndependentCopy
from .config import make_config
from ._shell import R_ERR, R_F, R_REWARD, R_T, R_TERM, R_TRUNC
from .core import OBS_BOUND, SeatSimulation
from .schema import INFO_KEYS, info_dict_builder

__all__ = ["SeatEnv", "INFO_KEYS", "VIDEO_FPS"]

#: Default frames per second of real time of ``render_mode="rgb_array_list"`` (a frame every 40
#: control periods of 1 ms).
VIDEO_FPS = 25

#: A step's ``info`` dict from the info row values (code generated from the schema).
_info_dict = info_dict_builder()


class SeatEnv(IndependentCopy, gym.Env):
    """An actively suspended heavy-truck driver's seat (see ``seat_env.envs.config.TaskConfig``).

    Parameters
    ----------
    task : one of ``PaperSeat``, ``TruckSeat``, ``TruckSeatRandom``, ``TruckSeatRoad``,
        ``TruckSeatBump`` (set by the registered id).
    render_mode : ``None``, ``"rgb_array"`` (``render()`` draws the current state; one frame per
        step, so ``metadata["render_fps"]`` is ``1 / control_period``) or ``"rgb_array_list"``
        (a frame at reset and every ``frame_skip``-th step, ``render()`` returns those drawn since
        the last call; ``metadata["render_fps"]`` is ``1 / (frame_skip · control_period)``, so
        ``gymnasium.wrappers.RecordVideo`` writes a real-time video of a few hundred frames).
    render_fps : frames per second of real time for ``"rgb_array_list"`` (default
        :data:`VIDEO_FPS`); ``frame_skip = round(1 / (render_fps · control_period))`` and the
        declared rate is the real-time rate of that skip.
    **kwargs : any :class:`~seat_env.envs.config.TaskConfig` field (unknown names raise
        ``TypeError``).

    Action: ``Box(-1, 1, (1,), float32)`` — force ``a·max_force`` on ``PaperSeat``, spool command
    ``a·spool_travel`` on the truck tasks. Finite actions outside [-1, 1] are clipped
    (``info["action_clipped"]``); non-finite actions raise ``ValueError`` and leave the state
    unchanged. Any array-like steps as its numpy value (a torch tensor as
    ``.detach().cpu().numpy()``, gradients or not) or is refused with ``TypeError`` /
    ``ValueError`` naming it (docs/environments.md, "Action").

    ``copy.copy``, ``copy.deepcopy``, ``pickle`` and ``cloudpickle`` give an independent env
    that steps bit-identically to this one from the same point (docs/environments.md,
    "Guarantees").
    """

    # render_fps of the default 1 ms control period; each instance declares its own (see render_mode)
    metadata = {"render_modes": ["rgb_array", "rgb_array_list"], "render_fps": 1000.0}

    def __init__(self, task: str = "TruckSeat", render_mode: str | None = None, render_fps: float | None = None,
                 **kwargs: Any):
        if render_mode not in (None, "rgb_array", "rgb_array_list"):
            raise ValueError(f"render_mode must be None, 'rgb_array' or 'rgb_array_list', got {render_mode!r}")
        self.task = task
        self.config = make_config(task, **kwargs)
        self.sim = SeatSimulation(self.config, 1)
        self.render_mode = render_mode
        self.frame_skip, fps = _frame_skip(render_mode, render_fps, self.sim.dt)
        self.metadata = {**self.metadata, "render_fps": fps}
        self._frames: list[np.ndarray] = []
        self._step_count = 0
        self.observation_table = self.sim.table
        self.observation_names = [r["name"] for r in self.sim.table]
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (self.sim.n_obs,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self._seeded = False
        self._trace: list[tuple[float, float, float]] = []
        self._renderer = None  # a FrameRenderer, built at the first frame

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # matplotlib objects: a copy builds its own at its first frame
        return state

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options:
            raise ValueError(f"reset options are not supported, got {sorted(options)}")
        if seed is not None or not self._seeded:
            self.sim.seed_env(0, seed)
            self._seeded = True
        self.sim.reset_envs(np.array([0]))
        obs = self.sim.observe_reset()[0][0]
        self._trace = []
        self._step_count = 0
        if self.render_mode == "rgb_array_list":
            self._frames = [self._draw()]
        info = {"nominal_params": self.nominal_params(), "true_params": self.sim.true_params[0].as_dict()}
        return obs, info

    def nominal_params(self) -> dict[str, Any]:
        """What a real controller may know (the reset info's ``nominal_params``): nominal values, bounds,
        the control period (s) and the observation's names and scales; never the true parameters."""
        return self.sim.nominal_params()

    def step(self, action):
        sim = self.sim
        v, clipped = sim.step_one(action)
        info: dict[str, Any] = _info_dict(v, clipped)
        term = v[R_TERM] != 0.0
        trunc = v[R_TRUNC] != 0.0
        if term or trunc:
            info["episode_metrics"] = sim.metrics.result(0)
        if self.render_mode is not None:
            self._trace.append((v[R_T], v[R_ERR], v[R_F]))
            self._step_count += 1
            if self.render_mode == "rgb_array_list" and self._step_count % self.frame_skip == 0:
                self._frames.append(self._draw())
        return sim.obs_one.copy(), v[R_REWARD], term, trunc, info

    def render(self):
        if self.render_mode == "rgb_array":
            return self._draw()
        if self.render_mode == "rgb_array_list":
            frames, self._frames = self._frames, []
            return frames
        return None

    def close(self) -> None:
        self._renderer = None
        super().close()

    def _draw(self) -> np.ndarray:
        if self._renderer is None:
            from .render import FrameRenderer

            self._renderer = FrameRenderer()
        return self._renderer(self.sim, 0, self._trace)


def _frame_skip(render_mode: str | None, render_fps: float | None, dt: float) -> tuple[int, float]:
    """``(frame_skip, render_fps)``: steps per frame and the frames per second of real time."""
    if render_fps is None:
        if render_mode != "rgb_array_list":
            return 1, 1.0 / dt
        render_fps = VIDEO_FPS
    elif render_mode != "rgb_array_list":
        raise ValueError(f"render_fps applies to render_mode='rgb_array_list' only, got render_mode={render_mode!r}")
    if not (isinstance(render_fps, (int, float)) and 0 < render_fps <= 1.0 / dt):
        raise ValueError(f"render_fps must be a number in (0, {1.0 / dt:g}] (one frame per control period), "
                         f"got {render_fps!r}")
    skip = max(1, round(1.0 / (render_fps * dt)))
    return skip, round(1.0 / (skip * dt), 9)

