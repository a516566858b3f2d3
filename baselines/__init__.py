"""Reference policies of the seat benchmark and the QFT toolkit (``baselines.qft``).

>>> import gymnasium as gym, seat_env, baselines
>>> env = gym.make("SeatEnv/PaperSeat-v2")
>>> policy = baselines.make("smc_qft", env)
>>> obs, info = env.reset(seed=0)
>>> policy.reset(info["nominal_params"])
>>> action, _ = policy.predict(obs)

Every policy follows :class:`baselines.base.Policy` (SB3's ``predict`` plus
``reset(nominal_params)``) and reads only the observation and ``nominal_params``.
"""

from __future__ import annotations

from typing import Any

from .base import BaselinePolicy, Policy
from .simple import Locked, Passive, SkyhookPD
from .smc import SMC, SMCQFT, SMCSat

__all__ = ["make", "available", "Policy", "BaselinePolicy", "SMC", "SMCQFT", "SMCSat", "Passive", "Locked",
           "SkyhookPD"]

_REGISTRY: dict[str, type[BaselinePolicy]] = {
    "passive": Passive,
    "locked": Locked,
    "skyhook": SkyhookPD,
    "smc": SMC,
    "smc_sat": SMCSat,
    "smc_qft": SMCQFT,
}


def available() -> list[str]:
    """Names accepted by :func:`make`."""
    return list(_REGISTRY)


def make(name: str, env: Any = None, **options: Any) -> BaselinePolicy:
    """Build a reference policy by name; ``options`` go to its constructor.

    ``env`` (optional) is used only to check that the action space is the benchmark's
    ``Box(-1, 1, (1,))``; the policy keeps no reference to it. Call ``policy.reset(
    info["nominal_params"])`` after each ``env.reset``.
    """
    if name not in _REGISTRY:
        raise ValueError(f"unknown baseline {name!r}; available: {available()}")
    if env is not None:
        space = getattr(env, "single_action_space", None) or getattr(env, "action_space", None)
        if space is None or tuple(space.shape) != (1,):
            raise ValueError(f"baselines drive a Box(-1, 1, (1,)) action, got {space!r}")
    try:
        return _REGISTRY[name](**options)
    except TypeError as exc:
        raise TypeError(f"baseline {name!r}: {exc}") from None
