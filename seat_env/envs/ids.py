"""One parser for the ways a task is named: ``SeatEnv/TruckSeat-v0``, ``seat_env:SeatEnv/TruckSeat-v0``, ``TruckSeat``.

>>> from seat_env.envs.ids import parse_env_id
>>> parse_env_id("TruckSeat")  # a bare name: the newest registered version
('SeatEnv/TruckSeat-v2', 'TruckSeat')
>>> parse_env_id("seat_env:SeatEnv/PaperSeat-v0")
('SeatEnv/PaperSeat-v0', 'PaperSeat')
"""

from __future__ import annotations

import re

from .config import TASK_DEFAULTS

__all__ = ["parse_env_id", "NAMESPACE"]

NAMESPACE = "SeatEnv"
_ID = re.compile(r"(?:(?P<module>[A-Za-z_][\w.]*):)?(?:(?P<ns>[\w.-]+)/)?(?P<task>[A-Za-z]\w*?)(?:-v(?P<version>\d+))?")


def _registered() -> list[str]:
    import gymnasium as gym

    import seat_env  # noqa: F401  (registers the ids)

    return sorted(k for k in gym.registry if k.startswith(f"{NAMESPACE}/"))


def parse_env_id(spec: str) -> tuple[str, str]:
    """``(registered id, task name)`` of a task given as an id, a ``module:id`` or a bare task name.

    A bare name (or one without ``-vN``) means the newest registered version. Anything else,
    or an id that is not registered, raises ``ValueError`` listing the registered ids.
    """
    ids = _registered()
    m = _ID.fullmatch(spec.strip()) if isinstance(spec, str) else None
    ok = (m is not None and m["task"] in TASK_DEFAULTS and m["ns"] in (None, NAMESPACE)
          and (m["module"] is None or m["module"].split(".")[0] == "seat_env"))
    if ok:
        task = m["task"]
        if m["version"] is not None:
            env_id = f"{NAMESPACE}/{task}-v{int(m['version'])}"
        else:
            versions = [k for k in ids if re.fullmatch(rf"{NAMESPACE}/{task}-v\d+", k)]
            env_id = max(versions, key=lambda k: int(k.rsplit("-v", 1)[1]), default="")
        if env_id in ids:
            return env_id, task
    raise ValueError(f"unknown env {spec!r}; registered ids: {', '.join(ids)} (or a task name such as "
                     f"'TruckSeat')")
