"""The compiled functions' entry wrappers (``seat_env._jit.kernel``): helpers called only from
compiled code are built without numba's CPython and C-callback wrappers (a large share of the
first-use compile), refuse a call from Python with an error naming them instead of crashing,
and still link into their compiled callers from numba's on-disk cache."""

from __future__ import annotations

import importlib
import os
import pkgutil
import platform
import re
import subprocess
import sys
import textwrap

import pytest
from numba.core.registry import CPUDispatcher

import seat_env
from seat_env import _jit
from seat_env.envs import _shell


def _package_dispatchers():
    """``{qualified name: dispatcher}`` of every numba function in seat_env's modules (module
    globals and the dicts/tuples of kernels they hold)."""
    found = {}
    for info in pkgutil.walk_packages(seat_env.__path__, "seat_env."):
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            items = obj.values() if isinstance(obj, dict) else obj if isinstance(obj, tuple) else (obj,)
            for item in items:
                if isinstance(item, CPUDispatcher) and item.py_func.__module__.startswith("seat_env."):
                    found[f"{item.py_func.__module__}.{item.py_func.__qualname__}"] = item
    return found


def test_a_compiled_only_helper_refuses_a_python_call_by_name():
    assert isinstance(_shell._observe, _jit.CompiledOnlyDispatcher)
    with pytest.raises(TypeError, match=r"seat_env\.envs\._shell\._observe is compiled for calls from other compiled"):
        _shell._observe(None, None, None, None, None, 0)


def test_every_kernel_builds_only_the_wrappers_its_callers_use():
    dispatchers = _package_dispatchers()
    assert len(dispatchers) > 50  # the walk found the kernels (56 decorated, plus their copies)
    compiled_only = {n for n, d in dispatchers.items() if isinstance(d, _jit.CompiledOnlyDispatcher)}
    assert len(compiled_only) > 30
    for name, d in dispatchers.items():
        assert d.targetoptions.get("no_cfunc_wrapper"), name
        assert bool(d.targetoptions.get("no_cpython_wrapper")) == (name in compiled_only), name
    # what Python calls keeps its entry: every step and reset kernel the shell can pick
    for model in ("truck", "seat_only"):
        assert not isinstance(_shell.RESET_KERNELS[model], _jit.CompiledOnlyDispatcher)
        for n_envs in (1, 8, 4096):
            for literal in (False, True):
                assert not isinstance(_shell.step_kernel(model, n_envs, literal), _jit.CompiledOnlyDispatcher)


def test_rebound_copies_refuses_unknown_python_names():
    with pytest.raises(ValueError, match="python: names not among the functions copied: .*'nope'"):
        _jit.rebound_copies({"_observe": _shell._observe}, "_x", python=("nope",))


MODULE = textwrap.dedent("""
    from seat_env._jit import kernel

    @kernel(error_model="numpy")
    def callee(x, k):
        return x * k + 1.0

    @kernel(python=True)
    def caller(x):
        s = 0.0
        for k in range(4):
            s += callee(x, k)
        return s
""")

RUN = textwrap.dedent("""
    import sys
    sys.path.insert(0, sys.argv[1])
    import jit_wrapper_probe as m
    print(m.caller(2.0), sum(m.caller.stats.cache_hits.values()), sum(m.caller.stats.cache_misses.values()))
""")


def test_a_caller_of_compiled_only_helpers_is_cached_and_reloaded(tmp_path):
    (tmp_path / "jit_wrapper_probe.py").write_text(MODULE)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))

    def run():
        out = subprocess.run([sys.executable, "-c", RUN, str(tmp_path)], env=env, capture_output=True, text=True,
                             check=True).stdout.split()
        return float(out[0]), int(out[1]), int(out[2])

    expected = sum(2.0 * k + 1.0 for k in range(4))
    assert run() == (expected, 0, 1)  # compiled, and saved to the cache
    assert run() == (expected, 1, 0)  # a fresh process loads it


@pytest.mark.parametrize("env_id", ["SeatEnv/TruckSeat-v2", "SeatEnv/PaperSeat-v2", "SeatEnv/TruckSeatRoad-v2", "SeatEnv/TruckSeatRandom-v2"])
def test_the_single_env_steps_through_its_one_specialisation_s_entry(env_id):
    """``step_one`` calls the compiled entry of the very specialisation the dispatcher would pick
    for the env's arrays (``_jit.entry_point``), and steps bit-identically to the dispatcher's
    call (``step_arrays``) on a copy."""
    import copy

    import gymnasium as gym
    import numpy as np
    from numba import typeof

    env = gym.make(env_id).unwrapped
    env.reset(seed=5)
    twin = copy.deepcopy(env)
    for k in range(40):
        a = np.array([np.sin(0.3 * k) * 1.2], np.float32)  # some steps clipped
        v, clipped = env.sim.step_one(a)
        info, c = twin.sim.step_arrays(a)
        assert v == info[:, 0].tolist() and clipped == bool(c[0])
        assert np.array_equal(env.sim.last_obs, twin.sim.last_obs)
    sim = env.sim
    key = tuple(typeof(x) for x in sim._args_one)
    assert sim._step_kernel.signatures == [key]  # one specialisation, the one of the bound arrays
    assert sim._step_entry is sim._step_kernel.overloads[key].entry_point
    assert copy.deepcopy(env).sim._step_entry is None  # a copy finds its own at its first step


def test_the_rig_steps_through_its_fused_step_s_entry():
    """The seat-test rig's single env calls the compiled entry of its fused step's one
    specialisation for its arrays, as the truck envs do, and steps bit-identically to the
    dispatcher's call (the vector env's path) on a copy; a copy finds its own entry."""
    import copy

    import numpy as np
    from numba import typeof

    from seat_env.envs.seat_test import SeatTestEnv, _rig_env_step

    env = SeatTestEnv(episode_duration=2.0)
    env.reset(seed=5)
    twin = copy.deepcopy(env)
    for k in range(40):
        a = np.array([np.sin(0.3 * k) * 1.2], np.float32)  # some steps clipped
        got = env.step(a)
        twin._rigs.prev_action[0] = min(max(float(a[0]), -1.0), 1.0)
        _rig_env_step(*twin._rigs._args)  # the dispatcher's call
        assert np.array_equal(got[0], twin._rigs._obs[0]) and got[1] == twin._rigs._reward[0]
    rigs = env._rigs
    key = tuple(typeof(x) for x in rigs._args)
    assert key in _rig_env_step.overloads and rigs._step_entry is _rig_env_step.overloads[key].entry_point
    assert copy.deepcopy(env)._rigs._step_entry is None


NRT_RUN = textwrap.dedent("""
    import sys
    import gymnasium as gym
    import numpy as np
    import seat_env
    from numba.core.runtime import rtsys

    def counts():
        s = rtsys.get_allocation_stats()
        return s.mi_alloc, s.mi_free

    for env_id in sys.argv[1:]:
        env_id, _, n = env_id.partition(":")  # "id:N": a vector env of N envs
        n = int(n) if n else None
        env = gym.make(env_id) if n is None else gym.make_vec(env_id, num_envs=n)
        env.reset(seed=1)
        a = env.action_space.sample() * 0
        for _ in range(5):  # compile / load, first-step bookkeeping
            env.step(a)
        a0, f0 = counts()
        for _ in range(300):
            env.step(a)
        a1, f1 = counts()
        print(env_id, n, a1 - a0, f1 - f0)
""")


def test_kernel_nrt_false_is_for_python_entries_only():
    with pytest.raises(ValueError, match="nrt=False applies to kernels called from Python"):
        _jit.kernel(nrt=False)


#: Single envs, then vector envs ("id:N") in the same process: N = 2 steps through the single
#: env's kernel (by its dispatcher), N = 9 through the vectorised kernel, with NRT records, whose
#: callees the single env's kernel shares.
NRT_IDS = ["SeatEnv/TruckSeat-v2", "SeatEnv/PaperSeat-v2", "SeatEnv/TruckSeatRoad-v2", "SeatEnv/TruckSeatBump-v2",
           "SeatEnv/SeatTest-v0", "SeatEnv/TruckSeat-v2:2", "SeatEnv/PaperSeat-v2:2", "SeatEnv/SeatTest-v0:2",
           "SeatEnv/TruckSeat-v2:9"]


def _check_nrt_counts(env: dict) -> None:
    out = subprocess.run([sys.executable, "-c", NRT_RUN, *NRT_IDS], env=dict(env, NUMBA_NRT_STATS="1"),
                         capture_output=True, text=True, check=True)
    rows = [line.split() for line in out.stdout.splitlines()]
    assert len(rows) == len(NRT_IDS), out.stdout + out.stderr
    for env_id, n, allocated, freed in rows:
        assert int(allocated) == int(freed), (env_id, n, allocated, freed)  # nothing leaks or is freed early
        if n in ("None", "2"):
            assert int(allocated) == 0, (env_id, n, allocated)


def test_the_single_env_steps_allocate_no_nrt_record():
    """The single env's step entries unbox their nine arrays without NRT records
    (``kernel(nrt=False)``): a step allocates none (with records, nine a step). A vector env
    with records frees every one it allocates, also after the single envs ran in its process.
    The road and bump tasks' knot kernels, called from Python every period, allocate none either.
    Counted by numba's NRT statistics, which must be switched on at start-up."""
    for model, literal in (("truck", False), ("truck", True), ("seat_only", False)):
        assert _shell.step_kernel(model, 1, literal).targetoptions.get("_nrt") is False, (model, literal)
    _check_nrt_counts(dict(os.environ))


def test_every_kernel_sets_nrt_itself():
    """Every kernel sets ``_nrt`` itself, so none inherits it from its first caller (next test)."""
    for name, d in _package_dispatchers().items():
        assert d.targetoptions.get("_nrt") in (True, False), name


NRT_PROBE = textwrap.dedent("""
    from seat_env._jit import kernel

    @kernel(error_model="numpy")
    def first(r):
        return r[0]

    @kernel(error_model="numpy")
    def row(a):
        return first(a[1])  # a row view, counted under NRT

    @kernel(python=True, nrt=False)
    def lean(a):
        return row(a)
""")

NRT_PROBE_RUN = textwrap.dedent("""
    import sys
    import numpy as np
    sys.path.insert(0, sys.argv[1])
    import jit_nrt_probe as m
    print(m.lean(np.arange(6.0).reshape(2, 3)))
    print("NRT_incref" in m.row.inspect_llvm(m.row.signatures[0]))
""")


def test_a_helper_first_compiled_for_an_nrt_less_entry_keeps_its_reference_counts(tmp_path):
    """A numba function that leaves ``_nrt`` unset inherits it from the caller it is first
    compiled for (numba's ConfigStack), and numba's cache hands that compile to every later
    caller: shell helpers first compiled for the single env's NRT-less entry left the views
    they take uncounted in the vectorised kernel, whose arrays have NRT records, and a test run
    crashed there (heap corruption). ``kernel`` sets ``_nrt`` on every function: a helper first
    compiled for an NRT-less entry still counts the row view it takes (its IR increfs it).
    Fresh process, empty cache."""
    (tmp_path / "jit_nrt_probe.py").write_text(NRT_PROBE)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", NRT_PROBE_RUN, str(tmp_path)], env=env, capture_output=True,
                         text=True, check=True).stdout.split()
    assert out == ["3.0", "True"]


#: The LLVM targets the IR checks below compile for: the host's own (compiled and run), and where
#: the host is x86-64 the narrowest vector unit every such host has (SSE2, ``<2 x double>``;
#: compiled and run) and an AVX-512 one (AMD Zen 4, ``<8 x double>``; compiled, not run, since
#: this host may lack it), set as numba allows, by ``NUMBA_CPU_NAME`` and ``NUMBA_CPU_FEATURES``.
#: What is asserted holds at any width: no call is left and the loop works on vectors of doubles.
_X86 = platform.machine().lower() in ("x86_64", "amd64")
TARGETS = [pytest.param(None, id="host")] + ([
    pytest.param(("x86-64", "+sse2"), id="x86-64-sse2"),
    pytest.param(("znver4", "+avx512f,+avx512dq,+avx512vl,+avx512bw,+evex512,+avx2,+avx,+fma"), id="znver4-avx512"),
] if _X86 else [])

#: a vector of doubles in LLVM IR, of any fixed or scalable width (``<4 x double>``, ``<vscale x 2 x double>``)
_DOUBLE_VECTOR = r"<(?:vscale x )?(\d+) x double>"


def _target_env(tmp_path, target) -> tuple[dict, bool]:
    """The environment of a fresh process compiling for ``target`` with an empty cache, and
    whether that process may run what it compiles (the host's code, or SSE2 on x86-64)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    for var in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES"):
        env.pop(var, None)
    if target is None:
        return env, True
    env["NUMBA_CPU_NAME"], env["NUMBA_CPU_FEATURES"] = target
    return env, target[0] == "x86-64"


def test_the_ir_pattern_finds_vectors_of_any_width():
    ir = "%a = fadd <8 x double> %x, %y\n%b = load <2 x double>, ptr %p\n%c = fmul <vscale x 2 x double> %u, %v"
    assert sorted(int(w) for w in re.findall(_DOUBLE_VECTOR, ir)) == [2, 2, 8]
    assert not re.findall(_DOUBLE_VECTOR, "%s = fadd double %x, %y\n%v = load <4 x i64>, ptr %p")


LLVM_MODULE = textwrap.dedent("""
    from seat_env._jit import kernel

    @kernel(error_model="numpy", llvm_inline=True)
    def callee(x, k):
        s = x
        for _ in range(3):  # a body LLVM's cost model alone might not inline
            s = s * k + x * x - k / (1.0 + x * x) + s * s * 1e-3
        return s

    @kernel(python=True, error_model="numpy")
    def first(a, out):
        for j in range(a.shape[0]):
            out[j] = callee(a[j], 0.5)

    @kernel(python=True, error_model="numpy")
    def second(a, out):
        for j in range(a.shape[0]):
            out[j] = callee(a[j], 0.25) + 1.0
""")

LLVM_RUN = textwrap.dedent("""
    import re
    import sys
    import numpy as np
    from numba import float64
    sys.path.insert(0, sys.argv[1])
    import llvm_inline_probe as m
    f = getattr(m, sys.argv[2])
    f.compile((float64[::1], float64[::1]))
    ir = f.inspect_llvm(f.signatures[0])
    calls = len(re.findall(r"\\bcall\\b[^\\n]*@\\S*callee", ir))
    widths = sorted({int(w) for w in re.findall(sys.argv[4], ir)})
    hits = sum(m.callee.stats.cache_hits.values())
    err = "-"  # not run
    if sys.argv[3] == "run":  # the compiled loop agrees with the Python functions it was compiled from
        a = np.linspace(0.0, 1.0, 37)  # not a multiple of any vector width: the remainder loop runs too
        out = np.empty_like(a)
        f(a, out)
        ref = np.empty_like(a)
        m.callee = m.callee.py_func  # the compiled-only callee refuses Python's calls
        f.py_func(a, ref)
        err = float(np.max(np.abs(out - ref) / np.abs(ref)))
    print(calls, hits, ",".join(map(str, widths)) or "-", err)
""")


@pytest.mark.parametrize("target", TARGETS)
def test_an_llvm_inlined_helper_is_inlined_also_when_loaded_from_the_cache(tmp_path, target):
    """``kernel(llvm_inline=True)``: the callee's body is inlined into its compiled callers (no
    call left) and their loop vectorises, at whatever width the target's vector unit gives, both
    when it was just compiled and when a later process loads it from numba's cache and compiles a
    new caller against it; where the target runs here, the results agree with the Python
    functions to rounding."""
    (tmp_path / "llvm_inline_probe.py").write_text(LLVM_MODULE)
    env, runs = _target_env(tmp_path, target)

    def run(name):
        out = subprocess.run([sys.executable, "-c", LLVM_RUN, str(tmp_path), name, "run" if runs else "compile",
                              _DOUBLE_VECTOR], env=env, capture_output=True, text=True, check=True).stdout.split()
        calls, hits, widths, err = out
        assert widths != "-" and min(map(int, widths.split(","))) >= 2, (name, target, widths)  # vectorised
        if runs:
            assert float(err) < 1e-12, (name, target, err)
        return int(calls), int(hits)

    assert run("first") == (0, 0)   # compiled, inlined, vectorised
    assert run("second") == (0, 1)  # the callee from the cache, inlined into a new caller


KERNEL_RUN = textwrap.dedent("""
    import re
    import sys
    import numba
    import numpy as np
    from numba import typeof
    from seat_env.dynamics import truck as T
    from seat_env.params import ModelParams, pack_truck

    @numba.njit(error_model="numpy")
    def run(state, params, road0, road1, cmd, herm, n_sub, h, out, t0):
        T.step_block_interpolated(state, params, road0, road1, cmd, herm, n_sub, h, 0, state.shape[1], out, False,
                                  0.0, 0.0, 0.0, t0)

    n = 8
    params = np.ascontiguousarray(np.repeat(pack_truck(ModelParams())[:, None], n, axis=1))
    road = np.zeros((4, n))
    args = (np.zeros((12, n)), params, road, road, np.zeros(n), T.hermite_table(4, 1e-3), 4, 0.25e-3,
            np.empty((9, n)), np.zeros(n))
    run.compile(tuple(typeof(x) for x in args))
    if sys.argv[1] == "run":
        run(*args)
    k = T.step_block_interpolated
    ir = k.inspect_llvm(k.signatures[0])
    widths = sorted({int(w) for w in re.findall(sys.argv[2], ir)})
    print(len(re.findall(r"\\bcall\\b[^\\n]*@\\S*_eval_vec", ir)), ",".join(map(str, widths)) or "-")
""")


@pytest.mark.parametrize("target", TARGETS)
def test_the_vectorised_truck_kernel_has_the_right_hand_side_inlined(tmp_path, target):
    """The vector env's physics kernel calls no right-hand side: LLVM inlined ``_eval_vec``, which
    lets the loop over envs vectorise at the target's width (compiled in a fresh process with an
    empty cache, so its IR is there to read)."""
    env, runs = _target_env(tmp_path, target)
    out = subprocess.run([sys.executable, "-c", KERNEL_RUN, "run" if runs else "compile", _DOUBLE_VECTOR], env=env,
                         capture_output=True, text=True, check=True).stdout.split()
    calls, widths = out
    assert calls == "0", (target, out)
    assert widths != "-" and min(map(int, widths.split(","))) >= 2, (target, out)
