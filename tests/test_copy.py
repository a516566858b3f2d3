"""Copies and pickles of the envs step bit-identically to the original and are independent of it.

Every registered id, single (through ``gym.make``'s wrappers and unwrapped) and vector, copied
mid-episode and at an episode end (the next step resets / autoresets), with ``copy.copy``,
``copy.deepcopy``, ``pickle`` and ``cloudpickle``; and SB3's ``SubprocVecEnv`` of a captured env.
The copy runs first and the original afterwards under the same actions: a copy that shared
state with the original would move the original on and the two runs would differ.
"""

from __future__ import annotations

import copy
import os
import pickle
import subprocess
import sys
import textwrap

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest
from bitwise import assert_same_bits

from seat_env.envs import TASK_DEFAULTS, parse_env_id

#: the ids users build: the newest version of every task
IDS = tuple(parse_env_id(t)[0] for t in TASK_DEFAULTS)
EPISODE = 0.06  # s: 60 control periods, so a few hundred steps cross several resets
N_STEPS = 150
COPIERS = {
    "copy": copy.copy,
    "deepcopy": copy.deepcopy,
    "pickle": lambda obj: pickle.loads(pickle.dumps(obj)),
    "cloudpickle": lambda obj: cloudpickle.loads(cloudpickle.dumps(obj)),
}
#: Copy points: mid-episode, and on the step that ends an episode (the next step resets).
AT = {"mid": 25, "end": 60}


def short_kwargs(env_id: str) -> dict:
    kw = dict(episode_duration=EPISODE, t_reach=0.02)
    if "Bump" in env_id:
        kw["excitation_kwargs"] = {"t_start": 0.01}  # the bump is crossed inside the short episode
    return kw


def single_run(env, acts, done: bool) -> list:
    """Step ``env`` through ``acts``, resetting (no seed: the streams continue) after an episode end."""
    out = []
    for a in acts:
        if done:
            out.append(env.reset())
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, term, trunc, info))
        done = term or trunc
    return out


def vector_run(env, acts) -> list:
    return [env.step(a) for a in acts]


def actions(n: int, n_envs: int | None = None) -> np.ndarray:
    shape = (n, 1) if n_envs is None else (n, n_envs, 1)
    return np.random.default_rng(7).uniform(-1.2, 1.2, shape).astype(np.float32)


@pytest.mark.parametrize("at", AT)
@pytest.mark.parametrize("how", COPIERS)
@pytest.mark.parametrize("env_id", IDS)
def test_single_env_copy_steps_like_the_original(env_id, how, at):
    env = gym.make(env_id, **short_kwargs(env_id))
    env.reset(seed=11)
    acts = actions(AT[at] + N_STEPS)
    done = False
    for a in acts[:AT[at]]:
        _, _, term, trunc, _ = env.step(a)
        done = term or trunc
    assert done == (at == "end")
    # copy.copy of a Gymnasium wrapper is the wrapper's own shallow copy (it shares the env):
    # only the env itself promises an independent copy.copy
    target = env.unwrapped if how == "copy" else env
    clone = COPIERS[how](target)
    untouched = target.unwrapped.sim.W.copy()
    got = single_run(clone, acts[AT[at]:], done)
    np.testing.assert_array_equal(target.unwrapped.sim.W, untouched)  # the copy shares nothing
    want = single_run(target, acts[AT[at]:], done)
    assert_same_bits(got, want)
    assert sum(1 for step in want if len(step) == 2) >= 2  # the run crossed resets


@pytest.mark.parametrize("at", AT)
@pytest.mark.parametrize("how", COPIERS)
@pytest.mark.parametrize("env_id", IDS)
def test_vector_env_copy_steps_like_the_original(env_id, how, at):
    n = 3
    mode = "same_step" if "Road" in env_id else "next_step"
    env = gym.make_vec(env_id, num_envs=n, autoreset_mode=mode, **short_kwargs(env_id))
    env.reset(seed=[5, 0, 9])
    acts = actions(AT[at] + N_STEPS, n)
    for a in acts[:AT[at]]:
        env.step(a)
    clone = COPIERS[how](env)
    untouched = env.sim.W.copy()
    got = vector_run(clone, acts[AT[at]:])
    np.testing.assert_array_equal(env.sim.W, untouched)  # the copy shares nothing
    want = vector_run(env, acts[AT[at]:])
    assert_same_bits(got, want)
    assert sum(bool(np.any(step[3])) for step in want) >= 2


def test_copy_of_a_wrapper_shares_the_env_and_deepcopy_does_not():
    """What the docs say about ``copy.copy`` through Gymnasium's wrappers."""
    env = gym.make("SeatEnv/TruckSeat-v2")
    assert copy.copy(env).unwrapped is env.unwrapped
    assert copy.copy(env.unwrapped) is not env.unwrapped
    assert copy.deepcopy(env).unwrapped.sim.W is not env.unwrapped.sim.W


def test_random_task_pickled_copy_keeps_its_noise_stream():
    """The reported case: a pickled TruckSeatRandom env past its 64-row noise chunk."""
    env = gym.make("SeatEnv/TruckSeatRandom-v2")
    env.reset(seed=2)
    acts = actions(400)
    for a in acts[:10]:
        env.step(a)
    clone = pickle.loads(pickle.dumps(env))
    got = single_run(clone, acts[10:], False)
    want = single_run(env, acts[10:], False)
    assert_same_bits(got, want)
    assert 0 <= clone.unwrapped.sim._noise_pos[0] < clone.unwrapped.sim._noise_chunk


def test_copies_are_independent_of_later_resets_of_the_original():
    env = gym.make_vec("SeatEnv/TruckSeatRoad-v2", num_envs=2, **short_kwargs("TruckSeatRoad"))
    env.reset(seed=1)
    clone = copy.deepcopy(env)
    profile = clone.sim.excitation.profile(0)[1]
    env.reset(seed=99)  # redraws the original's roads
    np.testing.assert_array_equal(clone.sim.excitation.profile(0)[1], profile)
    assert not np.array_equal(env.sim.excitation.profile(0)[1], profile)


_SUBPROC = textwrap.dedent("""
    import copy, sys
    import gymnasium as gym
    import numpy as np
    import seat_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    if __name__ == "__main__":
        env = gym.make("SeatEnv/TruckSeatRandom-v2", episode_duration=0.06)
        env.reset(seed=4)
        for _ in range(10):
            env.step(np.zeros(1, np.float32))
        venv = SubprocVecEnv([lambda: env], start_method=sys.argv[1])  # pickles the captured env
        try:
            acts = np.random.default_rng(3).uniform(-1, 1, (150, 1, 1)).astype(np.float32)
            np.testing.assert_array_equal(venv.reset()[0], env.reset()[0])  # SB3: obs only
            for a in acts:
                obs, reward, _, _ = venv.step(a)
                o1, r1, te, tr, _ = env.step(a[0])
                if te or tr:  # SB3 resets a finished env at once
                    o1 = env.reset()[0]
                np.testing.assert_array_equal(obs[0], o1)
                assert reward[0] == r1
        finally:
            venv.close()
        print("same")
""")


@pytest.mark.slow  # a fresh interpreter importing SB3 and torch: ~10 s
def test_subproc_vec_env_of_a_captured_env(tmp_path):
    """SB3's ``SubprocVecEnv([lambda: env])`` ships the env by cloudpickle to a fresh process."""
    script = tmp_path / "subproc.py"
    script.write_text(_SUBPROC)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    res = subprocess.run([sys.executable, str(script), "forkserver"], capture_output=True, text=True,
                         timeout=300, env=env)
    assert res.returncode == 0 and "same" in res.stdout, res.stderr[-3000:]
