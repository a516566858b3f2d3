"""The policy protocol shared by the reference controllers and learned agents.

A policy follows stable-baselines3's ``predict`` signature and receives, at every episode
start, the environment's ``nominal_params`` (the ``reset`` info entry): nominal estimates,
parameter bounds, the control period and the observation's calibration (names and scales).
It reads **only** the observation and ``nominal_params`` — never ``true_params`` or the
simulator — which is what a real seat controller could know.
"""

from __future__ import annotations

from typing import Any, Mapping, Protocol, runtime_checkable

import numpy as np

from seat_env.envs import unbatch_info
from seat_env.wrappers import Signals  # the observation decoder, shared with seat_env's force loop

__all__ = ["Policy", "BaselinePolicy", "Signals"]


@runtime_checkable
class Policy(Protocol):
    """What ``seat-env evaluate`` drives: SB3's ``predict`` plus ``reset(nominal_params)``."""

    def reset(self, nominal_params: Mapping[str, Any], n_envs: int = 1) -> None: ...

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]: ...


class BaselinePolicy:
    """Base of the reference controllers: decodes observations, keeps per-env controller state.

    Subclasses implement ``_setup(nominal)`` (once per ``reset``), ``_start(sig, mask)`` (at
    episode starts) and ``_action(sig) -> normalised action (N,)``.
    """

    name = "baseline"

    def __init__(self) -> None:
        self.nominal: dict[str, Any] | None = None
        self.n_envs = 0
        self._started = False

    # ---------------------------------------------------------------- protocol
    def reset(self, nominal_params: Mapping[str, Any], n_envs: int = 1) -> None:
        """Configure from the env's ``nominal_params``; the next ``predict`` starts new episodes.

        Takes the single env's dict or the vector env's (Gymnasium's per-env arrays with ``_key``
        masks; the nominal values are the same in every env, so env 0's are used).
        """
        if "_dt" in nominal_params:
            nominal_params = unbatch_info(dict(nominal_params), 0)
        if "true_params" in nominal_params:
            raise ValueError("reset() takes the env's nominal_params, not the reset info with true_params")
        required = ("dt", "observation_names", "observation_scales", "model")
        missing = [k for k in required if k not in nominal_params]
        if missing:
            raise ValueError(f"nominal_params lacks {missing}: pass the 'nominal_params' entry of the reset info")
        self.nominal = dict(nominal_params)
        self._index = {n: k for k, n in enumerate(nominal_params["observation_names"])}
        self._scales = np.asarray(nominal_params["observation_scales"], dtype=np.float64)
        self.dt = float(nominal_params["dt"])
        self.n_envs = int(n_envs)
        self._setup(self.nominal)
        self._started = False

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        if self.nominal is None:
            raise RuntimeError(f"{type(self).__name__}.reset(nominal_params) must be called before predict()")
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        if single:
            obs = obs[None, :]
        if obs.shape[1] < len(self._index) or obs.ndim != 2:
            raise ValueError(f"observation must have shape (n_obs,) or (N, n_obs) with n_obs={len(self._index)}, "
                             f"got {np.shape(observation)}")
        if obs.shape[0] != self.n_envs:
            self.n_envs = obs.shape[0]
            self._started = False
        sig = Signals(obs, self._index, self._scales)
        if not self._started:
            self._start(sig, np.ones(self.n_envs, dtype=bool))
            self._started = True
        elif episode_start is not None and np.any(episode_start):
            self._start(sig, np.asarray(episode_start, dtype=bool).reshape(self.n_envs))
        action = np.clip(self._action(sig), -1.0, 1.0).astype(np.float32)[:, None]
        return (action[0] if single else action), state

    # ---------------------------------------------------------------- hooks
    def _setup(self, nominal: dict[str, Any]) -> None:
        pass

    def _start(self, sig: Signals, mask: np.ndarray) -> None:
        pass

    def _action(self, sig: Signals) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError
