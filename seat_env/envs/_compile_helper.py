"""A task's first-use compile on two cores: a helper process compiles the step's shell while the
user's process compiles the reset and the physics.

numba compiles one function at a time under a process-wide lock, so a cold first step uses one
core. The step's shell (:func:`seat_env.envs._shell._end_block`: the reward filters, reward,
info, metrics and observation; about 4 of a single env's 12-15 cold seconds, docs/integrations.md
"First use") is the part the user's process needs last. When the step kernel is about to be
compiled and a second core is free, :func:`start` launches ``python -m
seat_env.envs._compile_helper MODEL``, which compiles ``_end_block`` into numba's on-disk cache
through :data:`seat_env.envs._shell.END_BLOCK_CALLS` (the same call, so the same specialisation);
the user's process, on reaching ``_end_block``, waits for it to appear there and loads it
(:func:`seat_env._jit.expect_from_helper`). If the helper fails or is late, the user's process
compiles it itself, as without a helper.

``SEAT_ENV_COMPILE_HELPER=0`` turns the helper off (the helper runs with it set, so it starts
no helper of its own).
"""

from __future__ import annotations

import os
import subprocess
import sys

from numba.core import config

from .._jit import expect_from_helper, is_cold
from ._shell import END_BLOCK_CALLS, _end_block

__all__ = ["ENV_SWITCH", "start"]

#: Environment variable: ``0`` disables the helper.
ENV_SWITCH = "SEAT_ENV_COMPILE_HELPER"

#: The task whose arrays the helper builds, per model (the shell's argument types depend on the
#: model only).
_TASK_OF_MODEL = {"truck": "TruckSeat", "seat_only": "PaperSeat"}


def _usable_cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def start(model: str, step_kernel) -> subprocess.Popen | None:
    """Launch the helper for ``model`` (``"truck"``/``"seat_only"``) if ``step_kernel`` (the step
    this process will run) and the shell are both still to be compiled, the helper is not
    switched off and this process may use two CPUs. Returns the helper's process, or None."""
    if os.environ.get(ENV_SWITCH, "1") == "0" or _usable_cpus() < 2:
        return None
    if not (is_cold(step_kernel) and is_cold(END_BLOCK_CALLS[model])):
        return None
    env = dict(os.environ)
    env[ENV_SWITCH] = "0"
    if config.CACHE_DIR:  # set in this process, perhaps not through the environment
        env["NUMBA_CACHE_DIR"] = config.CACHE_DIR
    try:
        process = subprocess.Popen([sys.executable, "-m", __name__, model], env=env, stdin=subprocess.DEVNULL,
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except OSError:  # no interpreter to start: compile everything here, as without a helper
        return None
    expect_from_helper(_end_block, process)
    return process


def _compile(model: str) -> None:
    """The helper's work: ``_end_block``'s call of ``model`` on a one-env simulation of its task,
    with an empty env range (nothing is computed; the call compiles and caches it)."""
    from .config import make_config  # not at the top: core imports this module
    from .core import SeatSimulation

    sim = SeatSimulation(make_config(_TASK_OF_MODEL[model]), 1)
    W, _, C, action, obs, info, noise, E, Z = sim._args_one
    END_BLOCK_CALLS[model](W, C, action, obs, info, noise, E, Z, 0, 0)


if __name__ == "__main__":
    _compile(sys.argv[1])
