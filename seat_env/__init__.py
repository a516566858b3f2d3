"""seat_env: a Gymnasium benchmark for robust and learned control of a heavy-truck driver's seat.

``import seat_env`` registers the tasks ``SeatEnv/PaperSeat-v0``, ``SeatEnv/TruckSeat-v0``,
``SeatEnv/TruckSeatRandom-v0``, ``SeatEnv/TruckSeatRoad-v0`` and ``SeatEnv/TruckSeatBump-v0``, and
the reward versions ``SeatEnv/PaperSeat-v1``, ``SeatEnv/TruckSeat-v1``, ``SeatEnv/TruckSeatRandom-v1``
and ``SeatEnv/TruckSeatBump-v1`` (``seat_env.envs.TASK_VERSIONS``, docs/protocol.md).
"""

__version__ = "0.1.0"

from .envs import TASK_IDS, register_envs  # noqa: E402
from .params import HydraulicParams, ModelParams, SeatParams, TruckParams  # noqa: E402

register_envs()


def __getattr__(name: str):
    # the env classes load numba and scipy: on first use, not on import (registration needs neither)
    if name in ("SeatEnv", "SeatVectorEnv"):
        from . import envs

        return getattr(envs, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = ["__version__", "TASK_IDS", "SeatEnv", "SeatVectorEnv", "ModelParams", "SeatParams",
           "TruckParams", "HydraulicParams"]
