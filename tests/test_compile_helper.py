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
    with_helper = _cold_run("SeatEnv/TruckSeat-v2", tmp_path / "a")
    assert with_helper["started"] == [True] and with_helper["helper_exit"] == [0]
    # the shell came from the cache the helper wrote (the user's process waited for it), not compiled here
    assert (with_helper["hits"], with_helper["misses"]) == (1, 0)
    alone = _cold_run("SeatEnv/TruckSeat-v2", tmp_path / "b", helper=False)
    assert alone["started"] == [False]
    assert (alone["hits"], alone["misses"]) == (0, 1)
    assert with_helper["trace"] == alone["trace"]  # bit for bit


# slow: a cold compile; the seat-only model's helper is also checked by the two-model test below
@pytest.mark.slow
@needs_two_cpus
def test_the_seat_only_model_has_its_helper_too(tmp_path):
    run = _cold_run("SeatEnv/PaperSeat-v2", tmp_path)
    assert run["started"] == [True] and run["helper_exit"] == [0]
    assert (run["hits"], run["misses"]) == (1, 0)


# slow: a cold compile of the vectorised kernel (25-31 s on 2 cores); the helper's shell loaded by the
# user's process is checked by the first test above
@pytest.mark.slow
@needs_two_cpus
def test_a_vector_env_loads_the_shell_the_helper_compiled(tmp_path):
    """The vectorised truck kernel calls the shell with the helper's argument types, so a vector
    env's first use loads it too (8 envs: the vectorised physics kernel)."""
    run = _cold_run("SeatEnv/TruckSeat-v2", tmp_path, num_envs=8)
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


# --- one helper per process and model ------------------------------------------------------------

# A cold first use in a fresh process of the envs ``plan["make"]`` (ids, all made before any is
# reset), each reset and stepped once; with ``plan["dummy_vec"]`` they are SB3's DummyVecEnv. With
# ``plan["fork"]`` (ids), a process forked after the envs are made (and before any steps) makes,
# resets and steps those. Helpers are counted where processes start: every subprocess.Popen whose
# command runs the helper module, by model.
COUNT_CHILD = textwrap.dedent("""
    import json, multiprocessing, subprocess, sys, warnings
    warnings.simplefilter("ignore")
    launched = []
    class CountingPopen(subprocess.Popen):
        def __init__(self, args, *a, **k):
            super().__init__(args, *a, **k)
            if any("_compile_helper" in str(x) for x in args):
                launched.append(self)
    subprocess.Popen = CountingPopen
    import numpy as np, gymnasium as gym, seat_env
    from seat_env.envs import _shell

    def use(ids, dummy_vec):
        if dummy_vec:
            from stable_baselines3.common.vec_env import DummyVecEnv
            venv = DummyVecEnv([lambda i=i: gym.make(i) for i in ids])
            venv.reset()
            venv.step(np.zeros((len(ids), 1), dtype=np.float32))
        else:
            envs = [gym.make(i) for i in ids]
            for env in envs:
                env.reset(seed=1)
                env.step(np.zeros(1, dtype=np.float32))

    def shell_stats():
        s = _shell._end_block.stats
        return sum(s.cache_hits.values()), sum(s.cache_misses.values())

    def forked(ids, conn):
        del launched[:]  # the parent's, copied by the fork
        use(ids, False)
        conn.send({"launched": [p.args[-1] for p in launched], "shell": shell_stats()})

    plan = json.loads(sys.argv[1])
    if plan.get("fork"):
        envs = [gym.make(i) for i in plan["make"]]
        ctx = multiprocessing.get_context("fork")
        recv, send = ctx.Pipe(duplex=False)
        child = ctx.Process(target=forked, args=(plan["fork"], send))
        child.start()
        child_report = recv.recv()
        child.join(timeout=600)
        child_report["exitcode"] = child.exitcode
    else:
        use(plan["make"], plan.get("dummy_vec", False))
        child_report = None
    exits = [p.wait(timeout=300) for p in launched]
    print(json.dumps({"launched": [p.args[-1] for p in launched], "helper_exit": exits, "shell": shell_stats(),
                      "forked": child_report}))
""")


def _count_run(cache_dir, **plan):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    env[_compile_helper.ENV_SWITCH] = "1"
    out = subprocess.run([sys.executable, "-c", COUNT_CHILD, json.dumps(plan)], env=env, capture_output=True,
                         text=True, check=True, timeout=900).stdout
    return json.loads(out.strip().splitlines()[-1])


# slow: a cold compile; one helper for many envs is also checked by the two-model test below
@pytest.mark.slow
@needs_two_cpus
def test_sixteen_envs_in_one_process_start_one_helper(tmp_path):
    """RL Zoo's PPO layout: 16 gym.make envs in SB3's DummyVecEnv, made before any steps."""
    run = _count_run(tmp_path, make=["SeatEnv/TruckSeat-v2"] * 16, dummy_vec=True)
    assert run["launched"] == ["truck"] and run["helper_exit"] == [0]
    assert run["shell"] == [1, 0]  # loaded from the helper's cache entry, not compiled here


@needs_two_cpus
def test_one_helper_per_model_two_tasks_of_one_model_share_it(tmp_path):
    """Envs of two truck tasks and of the seat-only task, all made before any steps: one helper
    for the truck model (the two truck tasks' shells are one specialisation), one for seat_only
    (its own specialisation), and both shells are loaded from the cache, none compiled here."""
    ids = ["SeatEnv/TruckSeat-v2", "SeatEnv/TruckSeatRoad-v2", "SeatEnv/PaperSeat-v2"] * 3
    run = _count_run(tmp_path, make=ids)
    assert sorted(run["launched"]) == ["seat_only", "truck"] and run["helper_exit"] == [0, 0]
    assert run["shell"] == [2, 0]


@needs_two_cpus
def test_a_process_forked_after_a_helper_started_starts_none_and_loads_its_work(tmp_path):
    """SB3's SubprocVecEnv with ``fork``, in a process that had made an env: the forked worker
    starts no helper of its own and loads the shell the parent's helper compiled."""
    run = _count_run(tmp_path, make=["SeatEnv/TruckSeat-v2"], fork=["SeatEnv/TruckSeat-v2"] * 2)
    assert run["launched"] == ["truck"] and run["helper_exit"] == [0]
    assert run["forked"] == {"launched": [], "shell": [1, 0], "exitcode": 0}


class _RunningHelper:
    """A stand-in helper that runs until ``end`` is called."""

    def __init__(self, model):
        self.model, self.returncode = model, None

    def poll(self):
        return self.returncode

    def end(self):
        self.returncode = 0


@pytest.fixture
def fresh_registry(monkeypatch):
    """An empty helper registry and dispatcher waits, every kernel cold and two CPUs; ``launched``
    lists the models whose helpers ``_launch`` was asked to start (stand-ins, not processes)."""
    monkeypatch.setattr(_compile_helper, "_registry", _compile_helper._Registry())
    monkeypatch.setattr(_jit, "_helpers", {})
    monkeypatch.setattr(_compile_helper, "is_cold", lambda dispatcher: True)
    monkeypatch.setattr(_compile_helper, "_usable_cpus", lambda: 2)
    monkeypatch.setenv(_compile_helper.ENV_SWITCH, "1")
    launched = []

    def launch(model):
        time.sleep(0.01)  # widen the window between the check and the registration
        launched.append(model)
        return _RunningHelper(model)

    monkeypatch.setattr(_compile_helper, "_launch", launch)
    return launched


def test_concurrent_starts_launch_one_helper_per_model(fresh_registry):
    import threading

    calls = ["truck"] * 16 + ["seat_only"] * 4
    barrier = threading.Barrier(len(calls))
    got = [None] * len(calls)

    def call(k):
        barrier.wait()
        got[k] = _compile_helper.start(calls[k], None)

    threads = [threading.Thread(target=call, args=(k,)) for k in range(len(calls))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(fresh_registry) == ["seat_only", "truck"]
    assert all(h is got[0] for h in got[:16]) and all(h is got[16] for h in got[16:])
    assert got[0].model == "truck" and got[16].model == "seat_only"


def test_an_ended_helper_is_not_launched_again(fresh_registry):
    helper = _compile_helper.start("truck", None)
    assert _compile_helper.start("truck", None) is helper  # still running: the same one
    helper.end()  # its work is in the cache, or it failed and this process compiles the shell itself
    assert _compile_helper.start("truck", None) is None
    assert fresh_registry == ["truck"]


def test_the_shell_compile_of_each_model_waits_for_the_helpers(fresh_registry):
    """One wait serves the helpers of both models: it runs while either does (each compile of a
    new specialisation waits until its own is in the cache), and ends when both have."""
    from seat_env.envs._shell import _end_block

    truck = _compile_helper.start("truck", None)
    seat = _compile_helper.start("seat_only", None)
    wait = _jit._helpers[_end_block][0]
    assert wait.poll() is None
    truck.end()
    assert wait.poll() is None  # the seat-only helper still runs
    seat.end()
    assert wait.poll() == 0


def test_a_forked_process_sees_the_inherited_helper_run_and_end(fresh_registry):
    """Outside the process that launched it the helper is no child (``Popen.poll`` would say it had
    ended at once); the forked process follows it through the pipe and launches none itself."""
    helper = _compile_helper._spawn([sys.executable, "-c", "import time; time.sleep(1.5)"], dict(os.environ))
    _compile_helper._registry.helpers["truck"] = helper
    pid = os.fork()
    if pid == 0:  # the forked process: report through the exit status only
        code = 1
        try:
            running = _compile_helper.start("truck", None) is helper and helper.poll() is None
            ended = helper.wait(timeout=30) == 0 and helper.poll() == 0
            code = 0 if running and ended and _compile_helper.start("truck", None) is None and not fresh_registry else 2
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
    assert helper.wait(timeout=30) == 0 and fresh_registry == []
