"""Compilation helpers shared by the kernels."""

from __future__ import annotations

import logging
import types

from numba import njit

__all__ = ["PARALLEL_MIN_N", "COMPILE_SECONDS", "COMPILE_SECONDS_VECTOR_TRUCK", "serial_and_parallel", "rebound_copies", "is_cold",
           "announce_compile"]

logger = logging.getLogger("seat_env")

#: Seconds the first compile of one task's fused step and reset takes (cold ``make`` + ``reset`` +
#: first ``step`` of a single env, benchmarks/bench_startup.py, on the 2-core VM when idle:
#: TruckSeat 15.4 s, PaperSeat 14.2 s on its AMD EPYC host of 2026-12-19; less on a faster machine).
COMPILE_SECONDS = 15
#: The same for a truck vector env of 8 or more envs, whose vectorised physics kernel is inlined at
#: numba's IR level (docs/model.md, "Integrator": 86 s measured on the development machine).
COMPILE_SECONDS_VECTOR_TRUCK = 90

_announced = False

#: Batches of at least this many envs run the threaded variant of a kernel (below it, the
#: cost of waking the threads is not repaid).
PARALLEL_MIN_N = 256


def serial_and_parallel(fn, **flags):
    """``(serial, threaded)`` numba compilations of ``fn``, whose loops over envs use ``prange``.

    Each variant is a copy of ``fn`` under its own name (``<name>_serial``/``<name>_parallel``):
    numba's on-disk cache is keyed by the function's name, so a shared name would hand the
    threaded dispatcher the serial machine code. ``error_model="numpy"`` (float division by
    zero gives inf rather than raising) keeps the loops free of the raise branch, which would
    stop them from running in parallel and from vectorising.
    """
    out = []
    for variant, parallel in (("serial", False), ("parallel", True)):
        clone = types.FunctionType(fn.__code__, fn.__globals__, f"{fn.__name__}_{variant}",
                                   fn.__defaults__, fn.__closure__)
        clone.__qualname__ = clone.__name__
        clone.__doc__ = fn.__doc__
        clone.__module__ = fn.__module__
        out.append(njit(cache=True, parallel=parallel, error_model="numpy", **flags)(clone))
    return tuple(out)


def rebound_copies(functions: dict, suffix: str, overrides: dict | None = None, inline: tuple = (),
                   **flags) -> dict:
    """Compiled copies ``<name><suffix>`` of ``functions`` (``{global name: plain or jitted function}``,
    all of one module), without numba-IR inlining, that call each other's copies — and the
    ``overrides`` (``{global name: object}``) — instead of the originals.

    The copies named in ``inline`` are IR-inlined into their callers instead (``inline="always"``):
    for small helpers and wrappers called once, whose own compile (a numba pipeline, and LLVM
    optimising and emitting again every callee linked into each level) costs more than typing
    their body in the caller.

    What it is for: numba's ``inline="always"`` inlines at the IR level, which the vectorised
    truck kernel needs (LLVM does not inline across numba functions) but which costs most of the
    compile time. A path that cannot vectorise anyway (the single env's) runs copies of the same
    functions, with the same arithmetic, that compile in a fraction of the time. The copies carry
    their own names, so numba's on-disk cache keeps them apart from the originals.
    """
    unknown = set(inline) - set(functions)
    if unknown:
        raise ValueError(f"inline: names not among the functions copied: {sorted(unknown)}")
    py = {name: getattr(fn, "py_func", fn) for name, fn in functions.items()}
    scope = dict(next(iter(py.values())).__globals__)
    out = {}
    for name, fn in py.items():
        clone = types.FunctionType(fn.__code__, scope, f"{fn.__name__}{suffix}", fn.__defaults__, fn.__closure__)
        clone.__qualname__ = clone.__name__
        clone.__doc__ = fn.__doc__
        clone.__module__ = fn.__module__
        out[name] = njit(cache=True, error_model="numpy", inline="always" if name in inline else "never",
                         **flags)(clone)
    scope.update(out)
    scope.update(overrides or {})
    return out


def is_cold(dispatcher) -> bool:
    """Whether the next call of the numba ``dispatcher`` compiles: it holds no compiled signature
    and numba's on-disk cache index for it is missing, of another numba version or stale (its
    source changed). A cheap look (one small file), made before a compile that takes a minute."""
    if dispatcher.signatures:
        return False
    try:
        return not dispatcher._cache._cache_file._load_index()
    except Exception:  # noqa: BLE001 - numba internals differ across versions: assume a compile
        return True


def announce_compile(*dispatchers, seconds: int = COMPILE_SECONDS) -> None:
    """Say once per process, on the ``seat_env`` logger (stderr when logging is not set up),
    that the kernels are about to be compiled (for about ``seconds``), if any of ``dispatchers`` is cold."""
    global _announced
    if _announced or not any(is_cold(d) for d in dispatchers):
        return
    _announced = True
    logger.warning("compiling seat_env kernels (first use only, ~%d s); later runs load them from "
                   "numba's cache", seconds)
