"""The first-use compile helper (``seat_env.envs._compile_helper``): a second process compiles the
step's shell (``_end_block``) into numba's cache while the user's process compiles the rest; the
user's process then loads it instead of compiling it, and steps exactly as if it had compiled
everything itself."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import time

import pytest

from seat_env import _jit
from seat_env.envs import _compile_helper

# A cold first use in a fresh process: make + reset + 20 steps of a single env; what the
# shell's dispatcher reports (compiled here = cache miss, loaded = hit), whether a helper ran,
# and the observations.
CHILD = textwrap.dedent("""
    import json, sys, warnings
    warnings.simplefilter("ignore")
    import numpy as np, gymnasium as gym, seat_env
    from seat_env import _jit
    from seat_env.envs import _compile_helper, _shell

    started, helpers = [], []
    real_start = _compile_helper.start
    def spy(model, step):
        p = real_start(model, step)
        started.append(p is not None)
        helpers.extend([p] if p is not None else [])
        return p
    _compile_helper.start = spy
    import seat_env.envs.core as core
    core.start_compile_helper = spy

    n = int(sys.argv[2])  # 0: a single env, else a vector env of n envs
    env = gym.make(sys.argv[1]) if n == 0 else gym.make_vec(sys.argv[1], num_envs=n)
    obs, _ = env.reset(seed=3)
    trace = [obs.tolist()]
    for k in range(20):
        a = np.array([0.3 * np.sin(0.7 * k)], dtype=np.float32)
        obs, *_ = env.step(a if n == 0 else np.tile(a, (n, 1)))
        trace.append(obs.tolist())
    stats = _shell._end_block.stats
    exits = [p.wait(timeout=300) for p in helpers]
    print(json.dumps({"started": started, "helper_exit": exits, "hits": sum(stats.cache_hits.values()),
                      "misses": sum(stats.cache_misses.values()), "trace": trace}))
""")


def _cold_run(env_id, cache_dir, helper=True, num_envs=0):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    env[_compile_helper.ENV_SWITCH] = "1" if helper else "0"
    out = subprocess.run([sys.executable, "-c", CHILD, env_id, str(num_envs)], env=env, capture_output=True,
                         text=True, check=True, timeout=600).stdout
    return json.loads(out.strip().splitlines()[-1])


needs_two_cpus = pytest.mark.skipif(_compile_helper._usable_cpus() < 2, reason="the helper needs a second CPU")


@needs_two_cpus
def test_the_user_process_loads_the_shell_the_helper_compiled_and_steps_the_same(tmp_path):
    with_helper = _cold_run("SeatEnv/TruckSeat-v1", tmp_path / "a")
    assert with_helper["started"] == [True] and with_helper["helper_exit"] == [0]
    # the shell came from the cache the helper wrote (the user's process waited for it), not compiled here
    assert (with_helper["hits"], with_helper["misses"]) == (1, 0)
    alone = _cold_run("SeatEnv/TruckSeat-v1", tmp_path / "b", helper=False)
    assert alone["started"] == [False]
    assert (alone["hits"], alone["misses"]) == (0, 1)
    assert with_helper["trace"] == alone["trace"]  # bit for bit


@needs_two_cpus
def test_the_seat_only_model_has_its_helper_too(tmp_path):
    run = _cold_run("SeatEnv/PaperSeat-v1", tmp_path)
    assert run["started"] == [True] and run["helper_exit"] == [0]
    assert (run["hits"], run["misses"]) == (1, 0)


@needs_two_cpus
def test_a_vector_env_loads_the_shell_the_helper_compiled(tmp_path):
    """The vectorised truck kernel calls the shell with the helper's argument types, so a vector
    env's first use loads it too (8 envs: the vectorised physics kernel)."""
    run = _cold_run("SeatEnv/TruckSeat-v1", tmp_path, num_envs=8)
    assert run["started"] == [True] and run["helper_exit"] == [0]
    assert (run["hits"], run["misses"]) == (1, 0)


class _FakeProcess:
    def __init__(self, exits_after: float):
        self.t_exit = time.monotonic() + exits_after

    def poll(self):
        return 0 if time.monotonic() >= self.t_exit else None


class _NoCacheYet:
    """A stand-in dispatcher whose cache index never holds the signature."""

    class _cache:
        @staticmethod
        def _index_key(sig, codegen):
            return ("key", sig)

        class _cache_file:
            @staticmethod
            def _load_index():
                return {}

            @staticmethod
            def _data_path(name):
                return name

    class targetctx:
        @staticmethod
        def codegen():
            return None


def _cached(data_path):
    """A stand-in whose index names the signature's data file ``data_path``."""
    class Cached(_NoCacheYet):
        class _cache(_NoCacheYet._cache):
            class _cache_file(_NoCacheYet._cache._cache_file):
                @staticmethod
                def _load_index():
                    return {("key", ()): str(data_path)}

    return Cached


def test_the_wait_ends_when_the_helper_exits_or_at_the_deadline():
    t0 = time.monotonic()
    _jit._wait_for_cache(_NoCacheYet, (), _FakeProcess(0.2), deadline=t0 + 30.0)
    assert 0.15 < time.monotonic() - t0 < 5.0  # the helper's exit ended it
    t0 = time.monotonic()
    _jit._wait_for_cache(_NoCacheYet, (), _FakeProcess(30.0), deadline=t0 + 0.2)
    assert 0.15 < time.monotonic() - t0 < 5.0  # the deadline ended it


def test_the_wait_ends_once_the_signature_and_its_data_file_are_in_the_cache(tmp_path):
    data = tmp_path / "f.nbc"
    t0 = time.monotonic()
    # numba writes the index before the data file: an index entry alone does not end the wait
    _jit._wait_for_cache(_cached(data), (), _FakeProcess(0.3), deadline=t0 + 30.0)
    assert time.monotonic() - t0 > 0.25
    data.write_bytes(b"x")
    t0 = time.monotonic()
    _jit._wait_for_cache(_cached(data), (), _FakeProcess(30.0), deadline=t0 + 30.0)
    assert time.monotonic() - t0 < 5.0


def test_no_helper_when_switched_off_or_when_the_kernels_are_compiled(monkeypatch):
    from seat_env.envs._shell import step_kernel

    step = step_kernel("truck", 1, False)
    monkeypatch.setenv(_compile_helper.ENV_SWITCH, "0")
    assert _compile_helper.start("truck", step) is None
    monkeypatch.setenv(_compile_helper.ENV_SWITCH, "1")
    monkeypatch.setattr(_compile_helper, "is_cold", lambda dispatcher: False)
    assert _compile_helper.start("truck", step) is None
