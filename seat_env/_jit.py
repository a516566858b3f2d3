"""Compilation helpers shared by the kernels."""

from __future__ import annotations

import types

from numba import njit

__all__ = ["PARALLEL_MIN_N", "serial_and_parallel"]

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
