"""Compilation helpers shared by the kernels."""

from __future__ import annotations

import logging
import os
import time
import types

from numba import njit, typeof
from numba.core import sigutils
from numba.core.cpu import CPUTargetOptions
from numba.core.registry import CPUDispatcher  # the dispatcher class ``njit`` builds

__all__ = ["PARALLEL_MIN_N", "COMPILE_SECONDS", "COMPILE_SECONDS_ONE_CORE", "COMPILE_SECONDS_VECTOR_TRUCK",
           "COMPILE_SECONDS_VECTOR_TRUCK_LITERAL", "kernel",
           "serial_and_parallel", "rebound_copies", "is_cold", "announce_compile", "expect_from_helper",
           "entry_point"]

logger = logging.getLogger("seat_env")

#: Seconds the first compile of one task's fused step and reset takes (cold ``make`` + ``reset`` +
#: first ``step`` of a single env, benchmarks/bench_startup.py, on the 2-core VM when idle, its AMD
#: EPYC host of 2026-12-20): with the compile helper on the second core (seat_env.envs._compile_helper),
#: TruckSeat and PaperSeat 8.4-9.9 s; on one core (:data:`COMPILE_SECONDS_ONE_CORE`) 13-16 s.
COMPILE_SECONDS = 10
COMPILE_SECONDS_ONE_CORE = 15
#: The same for a truck vector env of 8 or more envs, whose vectorised physics kernel has its
#: right-hand side inlined (docs/model.md, "Integrator"): 15 s measured with a sweep's two workers
#: on the VM's two cores (benchmarks/profile_compile.py --num-envs 8), where numba's IR inlining
#: had taken 147 s; on the idle VM 11.4 s with the compile helper, 16 s without (2026-12-23).
COMPILE_SECONDS_VECTOR_TRUCK = 15
#: The same under the literal sweep, whose vectorised kernel is still inlined at numba's IR level
#: (86 s measured on the idle development machine).
COMPILE_SECONDS_VECTOR_TRUCK_LITERAL = 90

_announced = False

#: Whether this numba knows its private ``_nrt`` option (:func:`kernel`'s ``nrt``); without it
#: every kernel compiles with numba's default, reference-counted arrays.
_HAS_NRT_OPTION = hasattr(CPUTargetOptions, "_nrt")

#: Batches of at least this many envs run the threaded variant of a kernel (below it, the
#: cost of waking the threads is not repaid).
PARALLEL_MIN_N = 256


class CompiledOnlyDispatcher(CPUDispatcher):
    """A numba dispatcher compiled without its CPython entry (``no_cpython_wrapper``): compiled
    callers link it as usual, and a call from Python raises instead of jumping into the missing
    entry (which crashes the interpreter)."""

    def __call__(self, *args, **kwargs):
        raise TypeError(f"{self.py_func.__module__}.{self.py_func.__qualname__} is compiled for calls from "
                        "other compiled code only (seat_env._jit.kernel without python=True)")

    def compile(self, sig):
        """numba's compile (or load from its cache) of ``sig``; first, if a helper process is
        compiling this function (:func:`expect_from_helper`), wait until its specialisation is in
        the on-disk cache or the helper has ended, so that this process loads it instead of
        compiling it a second time."""
        if self in _helpers and tuple(sigutils.normalize_signature(sig)[0]) not in self.overloads:
            process, deadline = _helpers[self]
            _wait_for_cache(self, sig, process, deadline)
            if process.poll() is not None:  # ended: a later specialisation compiles without waiting
                del _helpers[self]
        return super().compile(sig)


class LLVMInlinedDispatcher(CompiledOnlyDispatcher):
    """A compiled-only dispatcher whose machine-code definition carries LLVM's ``alwaysinline``:
    LLVM inlines it into each compiled caller, where the caller's loops can then vectorise
    across the inlined body.

    numba's own ``inline="always"`` inlines at its IR level and types the caller again with the
    callee's body in it, which for the truck's right-hand side in the vectorised kernel took most
    of a vector env's first-use minute. LLVM inlines a callee when the caller is optimised (numba
    links each callee's module into its callers) but leaves a body as large as that right-hand
    side out by its cost model; the attribute overrides the cost model. The attribute is set on
    every overload, compiled or loaded from numba's cache, before any caller links it.
    """

    def add_overload(self, cres):
        name = cres.fndesc.llvm_func_name
        library = cres.library
        for module in (library._final_module, library._shared_module):
            if module is None:
                continue
            try:
                fn = module.get_function(name)
            except NameError:  # a library loaded from the cache keeps its definition in the shared module
                continue
            if not fn.is_declaration:
                fn.add_function_attribute("alwaysinline")
        super().add_overload(cres)


#: ``{dispatcher: (helper process, deadline)}``: functions another process is compiling now.
_helpers: dict = {}


def expect_from_helper(dispatcher, process, timeout: float = 120.0) -> None:
    """Register that ``process`` (anything with ``Popen``'s ``poll``) is compiling ``dispatcher``
    (a compiled-only kernel) into the shared numba cache: while it runs, this process's own
    compile of a new specialisation of it waits until that specialisation is in the cache, up to
    ``timeout`` seconds, and then loads it (or compiles it after all, if the helper failed or is
    late)."""
    _helpers[dispatcher] = (process, time.monotonic() + timeout)


def _wait_for_cache(dispatcher, sig, process, deadline: float, poll: float = 0.02) -> None:
    """Until ``sig`` of ``dispatcher`` is in numba's cache (its index names it and the data file
    is written: numba saves the index first), ``process`` has exited or the ``deadline``
    (``time.monotonic``) has passed."""
    cache = dispatcher._cache
    try:
        key = cache._index_key(sig, dispatcher.targetctx.codegen())
    except Exception:  # noqa: BLE001 - numba internals differ across versions: the exit alone ends the wait
        key = None
    while process.poll() is None and time.monotonic() < deadline:
        if key is not None:
            try:
                files = cache._cache_file
                name = files._load_index().get(key)
                if name is not None and os.path.exists(files._data_path(name)):
                    return
            except Exception:  # noqa: BLE001 - an index being replaced reads as not there yet
                pass
        time.sleep(poll)


def kernel(*, python: bool = False, **flags):
    """The decorator of this package's compiled functions: ``numba.njit(cache=True, **flags)``
    without the wrappers that only Python or C callers use.

    numba builds two entry wrappers for every function it compiles, whoever calls it: a CPython
    one (unboxing each argument from a Python object, boxing the result) and a C-callback one.
    Each is generated, optimised by LLVM and cached per function, and the kernels' helpers take
    up to 33 arrays and scalars: leaving out the wrappers nobody calls cut a task's first-use
    compile by about a fifth (docs/integrations.md, "First use"). No function here is used as a
    C callback, so none gets that wrapper; the CPython one is kept only with ``python=True``, for
    what Python calls (the step and reset kernels, public helpers, what tests call). Calling a function built without
    it from Python raises ``TypeError`` naming it.

    ``nrt=False`` (with ``python=True``): the entry unboxes its array arguments without numba's
    reference-counted memory records (NRT meminfos; numba's private ``_nrt`` option, ignored by a
    numba without it). A call
    with nine arrays then allocates and frees no record per array, and the views taken of them
    inside carry none, so no callee counts references to them with atomic instructions (0.34 µs
    of the single TruckSeat env's 3.2 µs compiled step). The function must not allocate an array
    itself or keep one a callee returns (nothing would free it); its callees, compiled with NRT
    (every kernel sets the option, so none inherits the caller's), may allocate and free their
    own. ``tests/test_jit_wrappers.py`` counts NRT allocations per step.
    """
    llvm_inline = flags.pop("llvm_inline", False)
    nrt = flags.pop("nrt", True)
    if not (nrt or python):
        raise ValueError("nrt=False applies to kernels called from Python (python=True)")
    if _HAS_NRT_OPTION:
        # set on every kernel: a function that leaves it unset inherits its first caller's setting
        # (numba's ConfigStack), and numba's cache would hand that compile to every later caller
        flags["_nrt"] = bool(nrt)
    if python:
        if llvm_inline:
            raise ValueError("llvm_inline applies to compiled-only kernels (python=False)")
        return njit(cache=True, no_cfunc_wrapper=True, **flags)

    def decorate(fn):
        cls = LLVMInlinedDispatcher if llvm_inline else CompiledOnlyDispatcher
        dispatcher = cls(py_func=fn, locals={}, targetoptions=dict(
            nopython=True, no_cpython_wrapper=True, no_cfunc_wrapper=True, **flags))
        dispatcher.enable_caching()
        return dispatcher

    return decorate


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
        out.append(kernel(python=True, parallel=parallel, error_model="numpy", **flags)(clone))
    return tuple(out)


def rebound_copies(functions: dict, suffix: str, overrides: dict | None = None, inline: tuple = (),
                   python: tuple = (), llvm_inline: tuple = (), no_nrt: tuple = (), **flags) -> dict:
    """Compiled copies ``<name><suffix>`` of ``functions`` (``{global name: plain or jitted function}``,
    all of one module), without numba-IR inlining, that call each other's copies — and the
    ``overrides`` (``{global name: object}``) — instead of the originals.

    Only the copies named in ``python`` can be called from Python (:func:`kernel`'s ``python``).
    The copies named in ``inline`` are IR-inlined into their callers instead (``inline="always"``):
    for small helpers and wrappers called once, whose own compile (a numba pipeline, and LLVM
    optimising and emitting again every callee linked into each level) costs more than typing
    their body in the caller. The copies named in ``llvm_inline`` are compiled on their own and
    inlined by LLVM into their compiled callers (:class:`LLVMInlinedDispatcher`). The copies
    named in ``no_nrt`` (entries called from Python) are compiled with :func:`kernel`'s ``nrt=False``.

    What it is for: numba's ``inline="always"`` inlines at the IR level, which the vectorised
    truck kernel needs (LLVM does not inline across numba functions) but which costs most of the
    compile time. A path that cannot vectorise anyway (the single env's) runs copies of the same
    functions, with the same arithmetic, that compile in a fraction of the time. The copies carry
    their own names, so numba's on-disk cache keeps them apart from the originals.
    """
    for what, names in (("inline", inline), ("python", python), ("llvm_inline", llvm_inline), ("no_nrt", no_nrt)):
        unknown = set(names) - set(functions)
        if unknown:
            raise ValueError(f"{what}: names not among the functions copied: {sorted(unknown)}")
    py = {name: getattr(fn, "py_func", fn) for name, fn in functions.items()}
    scope = dict(next(iter(py.values())).__globals__)
    out = {}
    for name, fn in py.items():
        clone = types.FunctionType(fn.__code__, scope, f"{fn.__name__}{suffix}", fn.__defaults__, fn.__closure__)
        clone.__qualname__ = clone.__name__
        clone.__doc__ = fn.__doc__
        clone.__module__ = fn.__module__
        out[name] = kernel(python=name in python, error_model="numpy", llvm_inline=name in llvm_inline,
                           nrt=name not in no_nrt, inline="always" if name in inline else "never", **flags)(clone)
    scope.update(out)
    scope.update(overrides or {})
    return out


def entry_point(dispatcher, args: tuple):
    """The compiled CPython entry of ``dispatcher``'s specialisation for the numba types of
    ``args`` (compiled, or loaded from numba's cache, now if it is not yet).

    Calling it skips the dispatcher's matching of each argument's type to its specialisations
    (about 0.3 µs a call for nine arrays). The entry unboxes every argument as the type it was
    compiled for without checking it, so it may only be called with arguments of exactly those
    types: the single env binds its arrays once and calls it with those.
    """
    return dispatcher.compile(tuple(typeof(a) for a in args))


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
