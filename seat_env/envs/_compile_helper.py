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

**One helper per process and model.** The shell's specialisation depends on the model only
(``truck`` or ``seat_only``), not on the task or the number of envs, so a process starts at most
one helper per model, however many envs it makes (16 ``gym.make`` envs in SB3's
``DummyVecEnv`` start one, not 16 that share two cores with the compile they should speed up)
and from however many threads (the check and the launch hold one lock). Envs of two tasks of one
model share its helper; a truck task and a seat-only task start one each, since each needs its
own specialisation. A process forked from one that started a helper (SB3's ``SubprocVecEnv``
with ``fork``) inherits it: it starts none for that model and waits for the same helper, which it
sees end through a pipe (the helper is not its child). A helper is not started again once it has
ended: it has left its work in the cache, or it failed and the user's process compiles that part
itself.

``SEAT_ENV_COMPILE_HELPER=0`` turns the helper off (the helper runs with it set, so it starts
no helper of its own).
"""

from __future__ import annotations

import os
import select
import subprocess
import sys
import threading
import time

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


class _Helper:
    """A launched helper: its process, and the read end of a pipe whose only write end the helper
    holds (it never writes), so that the pipe reads end-of-file once the helper has exited. That
    tells a process forked from the one that launched it, where the helper is not a child (and
    ``Popen.poll`` would say it had ended at once), when it ends. ``poll`` and ``wait`` work as
    ``Popen``'s; outside the launching process an ended helper's status reads 0 (unknown there)."""

    def __init__(self, process: subprocess.Popen, fd: int):
        self.process = process
        self.pid = process.pid
        self.returncode: int | None = None
        self._fd = fd  # kept open for the process's life: a closed number could name another file
        self._owner = os.getpid()

    def _pipe_open(self) -> bool:
        try:
            if select.select([self._fd], [], [], 0)[0]:
                return bool(os.read(self._fd, 4096))  # b"": end of file, the helper has exited
        except OSError:
            return False
        return True

    def poll(self) -> int | None:
        if self.returncode is None:
            if os.getpid() == self._owner:
                self.returncode = self.process.poll()
            elif not self._pipe_open():
                self.returncode = 0
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if os.getpid() == self._owner:
            self.returncode = self.process.wait(timeout)
            return self.returncode
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            if deadline is not None and time.monotonic() > deadline:
                raise subprocess.TimeoutExpired(self.process.args, timeout)
            time.sleep(0.02)
        return self.returncode


class _Registry:
    """This process's helpers, one per model (inherited by a forked process)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.helpers: dict[str, _Helper] = {}


_registry = _Registry()


def _new_lock_after_fork() -> None:  # a lock held by another thread at the fork stays held in the child
    _registry.lock = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_new_lock_after_fork)


class _AnyHelper:
    """What a compile of ``_end_block`` waits on (:func:`seat_env._jit.expect_from_helper`): it
    runs while any of this process's helpers does. Each compile of a new specialisation waits
    until its own is in the cache (a truck and a seat-only helper each write theirs), so one wait
    serves the helpers of both models."""

    @staticmethod
    def poll() -> int | None:
        return None if any(h.poll() is None for h in list(_registry.helpers.values())) else 0


def _spawn(argv: list[str], env: dict) -> _Helper | None:
    """Start ``argv`` as a helper: its output discarded, the write end of a :class:`_Helper`'s
    pipe passed on to it. None if it cannot be started."""
    read, write = os.pipe()
    try:
        process = subprocess.Popen(argv, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL, pass_fds=(write,))
    except OSError:
        os.close(read)
        return None
    finally:
        os.close(write)
    return _Helper(process, read)


def _launch(model: str) -> _Helper | None:
    """Start the helper process for ``model`` (the one place a helper is started); None if no
    interpreter could be started (then everything compiles here, as without a helper)."""
    env = dict(os.environ)
    env[ENV_SWITCH] = "0"
    if config.CACHE_DIR:  # set in this process, perhaps not through the environment
        env["NUMBA_CACHE_DIR"] = config.CACHE_DIR
    return _spawn([sys.executable, "-m", __name__, model], env)


def start(model: str, step_kernel) -> _Helper | None:
    """The helper compiling the shell of ``model`` (``"truck"``/``"seat_only"``) for this
    process, or None. Launches it if this process (or the one it was forked from) has not yet,
    ``step_kernel`` (the step this process will run) and the shell are both still to be compiled,
    the helper is not switched off and this process may use two CPUs; returns the one already
    launched while it is still running. The returned object has ``Popen``'s ``poll``/``wait``."""
    if os.environ.get(ENV_SWITCH, "1") == "0" or _usable_cpus() < 2:
        return None
    with _registry.lock:
        helper = _registry.helpers.get(model)
        if helper is not None:  # at most one per process and model, even once it has ended
            return helper if helper.poll() is None else None
        if not (is_cold(step_kernel) and is_cold(END_BLOCK_CALLS[model])):
            return None
        helper = _launch(model)
        if helper is None:
            return None
        _registry.helpers[model] = helper
        expect_from_helper(_end_block, _AnyHelper())
        return helper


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
