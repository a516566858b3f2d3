"""The single Gymnasium environment: a thin shell over :class:`SeatSimulation` with N = 1."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .config import make_config
from .core import OBS_BOUND, SeatSimulation

__all__ = ["SeatEnv", "INFO_KEYS"]

#: Keys of every step's ``info`` (SI floats; see docs/environments.md).
INFO_KEYS = ("t", "x_h", "x_hd", "tracking_error", "seat_accel", "x_s", "floor_accel", "actuator_force",
             "load_pressure", "spool_position", "stroke", "excitation_freq_hz", "action_applied",
             "cost_tracking", "cost_comfort", "cost_chattering", "cost_effort")
_BOOL_KEYS = ("action_clipped", "end_stop", "nonphysical")


class SeatEnv(gym.Env):
    """An actively suspended heavy-truck driver's seat (see ``seat_env.envs.config.TaskConfig``).

    Parameters
    ----------
    task : one of ``PaperSeat``, ``TruckSeat``, ``TruckSeatRandom``, ``TruckSeatRoad``,
        ``TruckSeatBump`` (set by the registered id).
    render_mode : ``None`` or ``"rgb_array"``.
    **kwargs : any :class:`~seat_env.envs.config.TaskConfig` field (unknown names raise
        ``TypeError``).

    Action: ``Box(-1, 1, (1,), float32)`` — force ``a·max_force`` on ``PaperSeat``, spool command
    ``a·spool_travel`` on the truck tasks. Finite actions outside [-1, 1] are clipped
    (``info["action_clipped"]``); non-finite actions raise ``ValueError`` and leave the state
    unchanged.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, task: str = "TruckSeat", render_mode: str | None = None, **kwargs: Any):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.task = task
        self.config = make_config(task, **kwargs)
        self.sim = SeatSimulation(self.config, 1)
        self.render_mode = render_mode
        self.observation_table = self.sim.table
        self.observation_names = [r["name"] for r in self.sim.table]
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (self.sim.n_obs,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self._seeded = False
        self._trace: list[tuple[float, float, float]] = []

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
        info = {"nominal_params": self.sim.nominal_params(), "true_params": self.sim.true_params[0].as_dict()}
        return obs, info

    def step(self, action):
        reward, terminated, truncated, arrays = self.sim.step(action)
        info: dict[str, Any] = {k: float(arrays[k][0]) for k in INFO_KEYS}
        for k in _BOOL_KEYS:
            info[k] = bool(arrays[k][0])
        term = bool(terminated[0])
        trunc = bool(truncated[0])
        if term or trunc:
            info["episode_metrics"] = self.sim.metrics.result(0)
        if self.render_mode is not None:
            self._trace.append((info["t"], info["tracking_error"], info["actuator_force"]))
        return self.sim.last_obs[0].copy(), float(reward[0]), term, trunc, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from .render import render_frame

        return render_frame(self.sim, 0, self._trace)
