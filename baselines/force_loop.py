"""Turning a desired actuator force into the task's action: the nominal inner force loop.

The loop is :class:`seat_env.wrappers.ForceToAction` (its docstring and the module's give the
law); it lives in ``seat_env`` so that learners get the same force interface
(:class:`seat_env.wrappers.ForceCommand`). Re-exported here for the reference controllers.
"""

from __future__ import annotations

from seat_env.wrappers import PRESSURE_BANDWIDTH, SPOOL_BANDWIDTH, ForceToAction

__all__ = ["ForceToAction", "PRESSURE_BANDWIDTH", "SPOOL_BANDWIDTH"]
