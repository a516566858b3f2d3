"""Tests of the Gymnasium environments: checkers, seeding, vector/single agreement, autoreset,
the SB3 adapter, rewards, input validation, info, observation and rendering."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import seat_env
from seat_env.envs import TERMINATION_PENALTY, TASK_DEFAULTS, make_config, observation_table
from seat_env.envs.ids import parse_env_id
from seat_env.params import ModelParams, SeatParams

#: the -v0 id of every task (``TASK_DEFAULTS`` alone: the ``exp(−c)`` reward)
V0_IDS = seat_env.TASK_IDS
#: the ids users build: the newest version of every task
IDS = tuple(parse_env_id(t)[0] for t in TASK_DEFAULTS)
SWEEP_IDS = tuple(parse_env_id(t)[0] for t in ("PaperSeat", "TruckSeat", "TruckSeatRandom"))
SHORT = 0.05  # s: 50 control periods
FLOAT_INFO = ("t", "x_h", "x_hd", "tracking_error", "seat_accel", "x_s", "actuator_force", "load_pressure",
              "spool_position", "stroke", "excitation_freq_hz")
METRIC_KEYS = ("tracking_rms", "tracking_max", "peak_force", "chattering_energy")


def actions(n: int, seed: int = 0, n_envs: int | None = None) -> np.ndarray:
    rng = np.random.default_rng(seed)
    shape = (n, 1) if n_envs is None else (n, n_envs, 1)
    return rng.uniform(-1, 1, shape).astype(np.float32)


def rollout(env, seed, acts):
    obs, info0 = env.reset(seed=seed)
    out = [(obs, None, None, None, info0)]
    for a in acts:
        o, r, te, tr, info = env.step(a)
        out.append((o, r, te, tr, info))
        if te or tr:
            break
    return out


def same_info(a: dict, b: dict) -> bool:
    if a.keys() != b.keys():
        return False
    for k in a:
        va, vb = a[k], b[k]
        if isinstance(va, dict):
            if not same_info(va, vb):
                return False
        elif isinstance(va, (list, tuple)):
            if list(va) != list(vb):
                return False
        elif va != vb and not (isinstance(va, float) and math.isnan(va) and math.isnan(vb)):
            return False
    return True


def excitation_samples(env, times=np.linspace(0.0, SHORT, 26)) -> np.ndarray:
    exc = env.unwrapped.sim.excitation
    return np.array([np.concatenate(exc.sample(np.array([t]))).ravel() for t in times])


# ---------------------------------------------------------------------------- checkers
@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, render_mode="rgb_array", episode_duration=SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker reports problems as warnings
        check_env(env.unwrapped, skip_render_check=False)


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env(env_id):
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(env_id, episode_duration=SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, warn=True)


@pytest.mark.legacy_id
def test_registered_ids():
    assert set(V0_IDS) == {f"SeatEnv/{t}-v0" for t in TASK_DEFAULTS}
    for env_id in V0_IDS:
        spec = gym.spec(env_id)
        assert spec.vector_entry_point == "seat_env.envs.vector:SeatVectorEnv"
        assert isinstance(gym.make(env_id).unwrapped, seat_env.SeatEnv)


# ---------------------------------------------------------------------------- determinism
@pytest.mark.parametrize("env_id", IDS)
def test_seed_reproduces_episode(env_id):
    acts = actions(40)
    env1, env2 = gym.make(env_id, episode_duration=SHORT), gym.make(env_id, episode_duration=SHORT)
    a = rollout(env1, 7, acts)
    b = rollout(env2, 7, acts)
    # a used env reset with the same seed again reproduces it too
    rollout(env1, 99, acts[:5])
    c = rollout(env1, 7, acts)
    for other in (b, c):
        assert len(a) == len(other)
        for (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) in zip(a, other):
            assert np.array_equal(o1, o2)
            assert r1 == r2 and te1 == te2 and tr1 == tr2
            assert same_info(i1, i2)


def test_different_seeds_differ_random():
    env = gym.make("SeatEnv/TruckSeatRandom-v2", episode_duration=SHORT)
    obs1, info1 = env.reset(seed=1)
    obs2, info2 = env.reset(seed=2)
    assert info1["true_params"]["seat"]["mass"] != info2["true_params"]["seat"]["mass"]
    assert info1["true_params"]["hydraulic"]["alpha"] != info2["true_params"]["hydraulic"]["alpha"]
    assert not np.array_equal(obs1, obs2)  # sensor noise differs
    # randomised parameters stay inside their box
    assert 50.0 <= info1["true_params"]["seat"]["mass"] <= 100.0


def test_different_seeds_differ_road():
    env = gym.make("SeatEnv/TruckSeatRoad-v2", episode_duration=SHORT)
    env.reset(seed=1)
    road1 = excitation_samples(env)
    env.reset(seed=2)
    road2 = excitation_samples(env)
    assert np.abs(road1 - road2).max() > 1e-5
    # an unseeded reset continues the stream: a new road, not a repeat
    env.reset()
    assert np.abs(excitation_samples(env) - road2).max() > 1e-5


def test_deterministic_tasks_ignore_seed_unless_they_draw_phases():
    """Without ``random_phase`` (every id before -v2) a task with no random input ignores its seed;
    a -v2 episode is a new draw for every seed."""
    fixed = gym.make("SeatEnv/TruckSeat-v2", episode_duration=SHORT, random_phase=False)
    a = rollout(fixed, 1, actions(10))
    b = rollout(fixed, 2, actions(10))
    assert all(np.array_equal(x[0], y[0]) for x, y in zip(a, b))
    drawn = gym.make("SeatEnv/TruckSeat-v2", episode_duration=SHORT)
    a = rollout(drawn, 1, actions(10))
    b = rollout(drawn, 2, actions(10))
    assert not np.array_equal(a[-1][0], b[-1][0])


# ---------------------------------------------------------------------------- stream independence
@pytest.mark.parametrize("task", ["TruckSeatRandom", "TruckSeatRoad"])
def test_noise_does_not_change_road_or_params(task):
    envs = {flag: gym.make(parse_env_id(task)[0], episode_duration=SHORT, sensor_noise=flag,
                           randomize=True) for flag in (False, True)}
    infos = {flag: env.reset(seed=11)[1] for flag, env in envs.items()}
    assert np.array_equal(excitation_samples(envs[False]), excitation_samples(envs[True]))
    assert infos[False]["true_params"] == infos[True]["true_params"]
    obs = {flag: env.step(np.zeros(1, np.float32))[0] for flag, env in envs.items()}
    assert not np.array_equal(obs[False], obs[True])  # the noise is really on


@pytest.mark.parametrize("task", ["TruckSeatRandom", "TruckSeatRoad"])
def test_randomize_does_not_change_road(task):
    envs = {flag: gym.make(parse_env_id(task)[0], episode_duration=SHORT, randomize=flag)
            for flag in (False, True)}
    infos = {flag: env.reset(seed=3)[1] for flag, env in envs.items()}
    assert np.array_equal(excitation_samples(envs[False]), excitation_samples(envs[True]))
    assert infos[False]["true_params"] != infos[True]["true_params"]  # randomisation is really on


def test_randomize_does_not_change_noise():
    envs = {flag: gym.make("SeatEnv/TruckSeatRoad-v2", episode_duration=SHORT, randomize=flag,
                           sensor_noise=True) for flag in (False, True)}
    sims = {}
    for flag, env in envs.items():
        env.reset(seed=4)
        sims[flag] = env.unwrapped.sim._noise.copy()
    assert np.array_equal(sims[False], sims[True])


# ---------------------------------------------------------------------------- vector == singles
@pytest.mark.parametrize("n", [4, 9])  # 9: a truck batch of SMALL_BATCH or more runs the vectorised kernel
@pytest.mark.parametrize("env_id", IDS)
def test_vector_equals_singles(env_id, n, **task_kwargs):
    duration = 0.02  # 20 steps: the run crosses one autoreset
    kw = dict(episode_duration=duration, t_reach=0.0, **task_kwargs)  # t_reach 0: metrics over the whole episode
    venv = gym.make_vec(env_id, num_envs=n, **kw)
    assert isinstance(venv, seat_env.SeatVectorEnv)
    singles = [gym.make(env_id, **kw) for _ in range(n)]
    vobs, vinfo = venv.reset(seed=21)
    sobs = [e.reset(seed=21 + i) for i, e in enumerate(singles)]
    assert np.array_equal(vobs, np.stack([o for o, _ in sobs]))
    for i in range(n):
        assert seat_env.envs.unbatch_info(vinfo, i)["true_params"] == sobs[i][1]["true_params"]
    acts = actions(45, seed=5, n_envs=n)
    pending = [False] * n
    for a in acts:
        vo, vr, vte, vtr, vi = venv.step(a)
        for i, env in enumerate(singles):
            if pending[i]:  # NEXT_STEP: this step is the reset
                o, _ = env.reset()
                r, te, tr, info = 0.0, False, False, None
                pending[i] = False
            else:
                o, r, te, tr, info = env.step(a[i])
                pending[i] = te or tr
            assert np.array_equal(vo[i], o)
            assert vr[i] == r and vte[i] == te and vtr[i] == tr
            if info is not None:
                for k in FLOAT_INFO + ("action_clipped", "end_stop"):
                    assert vi[k][i] == info[k], k
                if te or tr:
                    for k in METRIC_KEYS:
                        assert vi["episode_metrics"][k][i] == info["episode_metrics"][k]
    assert venv.sim.t.max() < duration  # episodes restarted


@pytest.mark.slow  # compiles the vectorised kernel with the literal sweep's path (about a minute)
@pytest.mark.parametrize("env_id", ["SeatEnv/TruckSeat-v2", "SeatEnv/TruckSeatRandom-v2"])
def test_vector_equals_singles_under_the_literal_sweep(env_id):
    from seat_env.envs._shell import STEP_KERNELS

    assert gym.make_vec(env_id, num_envs=9, excitation_kwargs={"mode": "literal"}).unwrapped.sim._step_kernel \
        is STEP_KERNELS["truck"][0]
    test_vector_equals_singles(env_id, 9, excitation_kwargs={"mode": "literal"})


def test_vector_seed_list():
    venv = gym.make_vec("SeatEnv/TruckSeatRoad-v2", num_envs=3, episode_duration=SHORT)
    o1, _ = venv.reset(seed=[10, 11, 12])
    r1 = venv.sim.excitation.sample(np.full(3, 0.03))[0]
    o2, _ = venv.reset(seed=10)
    r2 = venv.sim.excitation.sample(np.full(3, 0.03))[0]
    assert np.array_equal(r1, r2)
    with pytest.raises(ValueError, match="seed"):
        venv.reset(seed=[1, 2])


# ---------------------------------------------------------------------------- autoreset
def test_autoreset_next_step():
    steps = 10
    # without random_phase the fresh episode repeats the first: what the autoreset's order shows
    venv = gym.make_vec("SeatEnv/TruckSeat-v2", num_envs=3, episode_duration=steps * 1e-3, random_phase=False)
    obs0, _ = venv.reset(seed=0)
    a = np.full((3, 1), 0.2, np.float32)
    first = venv.step(a)
    for k in range(2, steps + 1):
        obs, rew, te, tr, info = venv.step(a)
        assert tr.all() == (k == steps) and not te.any()
    assert "episode_metrics" in info and info["_episode_metrics"].all()
    assert set(METRIC_KEYS) <= set(info["episode_metrics"])
    obs, rew, te, tr, info = venv.step(a)  # the reset step: the action is ignored
    assert np.array_equal(obs, obs0)
    assert np.all(rew == 0.0) and not te.any() and not tr.any()
    assert np.all(venv.sim.t == 0.0)
    again = venv.step(a)  # the fresh episode repeats the first
    assert np.array_equal(again[0], first[0]) and np.array_equal(again[1], first[1])


def test_autoreset_same_step():
    steps = 10
    kw = dict(num_envs=2, episode_duration=steps * 1e-3, random_phase=False)  # a fresh episode repeats the first
    nxt = gym.make_vec("SeatEnv/TruckSeat-v2", **kw)
    same = gym.make_vec("SeatEnv/TruckSeat-v2", autoreset_mode="same_step", **kw)
    assert same.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP
    obs0, _ = same.reset(seed=0)
    nxt.reset(seed=0)
    a = np.full((2, 1), -0.3, np.float32)
    first = same.step(a)
    nxt.step(a)
    for _ in range(steps - 1):
        obs, rew, te, tr, info = same.step(a)
        ref = nxt.step(a)
    assert tr.all()
    assert info["_final_obs"].all()
    for i in range(2):
        assert np.array_equal(info["final_obs"][i], ref[0][i])
    assert np.array_equal(obs, obs0)  # already reset
    assert np.array_equal(rew, ref[1])  # the reward of the last step is kept
    again = same.step(a)
    assert np.array_equal(again[0], first[0]) and np.array_equal(again[1], first[1])
    with pytest.raises(ValueError, match="autoreset_mode"):
        gym.make_vec("SeatEnv/TruckSeat-v2", num_envs=2, autoreset_mode="disabled")


# ---------------------------------------------------------------------------- SB3
def test_sb3_adapter_truncation_and_vecmonitor():
    from stable_baselines3.common.vec_env import VecMonitor

    from seat_env.envs.sb3 import make_sb3_vec_env

    steps = 10
    # without random_phase the new episode repeats the first (the last assert)
    venv = VecMonitor(make_sb3_vec_env("TruckSeat", num_envs=3, seed=0, episode_duration=steps * 1e-3,
                                       random_phase=False))
    obs0 = venv.reset()
    assert obs0.shape == (3,) + venv.observation_space.shape
    a = np.full((3, 1), 0.1, np.float32)
    total = np.zeros(3)
    for k in range(steps):
        obs, rew, done, infos = venv.step(a)
        assert rew.dtype == np.float32 and done.dtype == bool
        total += rew
        assert done.all() == (k == steps - 1)
    for i, info in enumerate(infos):
        assert info["TimeLimit.truncated"] is True
        assert info["terminal_observation"].shape == obs0.shape[1:]
        assert not np.array_equal(info["terminal_observation"], obs0[i])
        assert info["episode"]["l"] == steps
        assert info["episode"]["r"] == pytest.approx(total[i], rel=1e-5)
        assert set(METRIC_KEYS) <= set(info["episode_metrics"])
    assert np.array_equal(obs, obs0)  # the new episode's first observation


@pytest.mark.legacy_id  # the exp(−c) reward's range
def test_sb3_adapter_termination_is_not_truncation():
    from seat_env.envs.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env("SeatEnv/TruckSeat-v0", num_envs=2, seed=0, episode_duration=1.0)  # the exp-form reward
    venv.reset()
    for _ in range(400):
        obs, rew, done, infos = venv.step(np.ones((2, 1), np.float32))
        if done.any():
            break
    assert done.all()
    assert all(info["TimeLimit.truncated"] is False for info in infos)
    assert np.all(rew == TERMINATION_PENALTY)


def test_sb3_make_vec_env():
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env("SeatEnv/TruckSeat-v2", n_envs=2, env_kwargs=dict(episode_duration=0.005))
    obs = venv.reset()
    assert obs.shape == (2, 12)
    for _ in range(6):
        obs, rew, done, infos = venv.step(np.zeros((2, 1), np.float32))
    assert np.isfinite(obs).all()
    # the 5th step truncated (Monitor wrapper) and the env was reset
    assert venv.num_envs == 2


@pytest.mark.legacy_id  # the exp(−c) reward's range
def test_sb3_make_vec_env_default_kwargs():
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env("SeatEnv/TruckSeat-v0", n_envs=2)
    venv.reset()
    obs, rew, done, infos = venv.step(np.zeros((2, 1), np.float32))
    assert obs.shape == (2, 12) and np.all((rew > 0) & (rew <= 1)) and not done.any()


# ---------------------------------------------------------------------------- reward
@pytest.mark.legacy_id  # the exp(−c) reward of the -v0 ids
@pytest.mark.parametrize("env_id", V0_IDS)
def test_rewards_in_unit_interval(env_id):
    env = gym.make(env_id, episode_duration=SHORT)
    for o, r, te, tr, info in rollout(env, 0, actions(60))[1:]:
        if not te:
            assert 0.0 < r <= 1.0
            cost = info["cost_tracking"] + info["cost_comfort"] + info["cost_chattering"] + info["cost_effort"]
            assert r == pytest.approx(math.exp(-min(cost, 80.0)))


@pytest.mark.legacy_id  # the exp(−c) reward's range
def test_no_pay_to_quit():
    assert TERMINATION_PENALTY < 0
    push = np.ones((2000, 1), np.float32)  # full spool opening: drives the seat to its end stop
    end = rollout(gym.make("SeatEnv/TruckSeat-v0", episode_duration=2.0), 0, push)[1:]
    o, r, te, tr, info = end[-1]
    assert te and not tr and info["end_stop"] and abs(info["stroke"]) > 0.1
    assert r == TERMINATION_PENALTY
    assert all(0 < x[1] <= 1 for x in end[:-1])
    assert "episode_metrics" in info
    cont = rollout(gym.make("SeatEnv/TruckSeat-v0", episode_duration=2.0, terminate_on_end_stop=False),
                   0, push[:len(end)])[1:]
    assert len(cont) == len(end) and not any(x[2] for x in cont)
    assert [x[1] for x in cont[:-1]] == [x[1] for x in end[:-1]]  # same prefix
    assert cont[-1][4]["end_stop"]
    assert sum(x[1] for x in end) < sum(x[1] for x in cont)


@pytest.mark.legacy_id  # the exp(−c) reward's range
def test_paper_seat_does_not_terminate_on_end_stop():
    env = gym.make("SeatEnv/PaperSeat-v0", episode_duration=0.5)
    hit = False
    for o, r, te, tr, info in rollout(env, 0, np.zeros((600, 1), np.float32))[1:]:
        assert not te and 0 < r <= 1 and np.float32(r) > 0  # huge errors: tiny but positive
        hit |= info["end_stop"]
    assert tr and hit


# ---------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("env_id", ["SeatEnv/PaperSeat-v2", "SeatEnv/TruckSeatRandom-v2"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nonfinite_action_raises_and_keeps_state(env_id, bad):
    ref, env = gym.make(env_id), gym.make(env_id)
    ref.reset(seed=3)
    env.reset(seed=3)
    a = np.array([0.4], np.float32)
    for e in (ref, env):
        e.step(a)
    with pytest.raises(ValueError, match="action"):
        env.unwrapped.step(np.array([bad], np.float32))
    r1, r2 = ref.step(-a), env.step(-a)
    assert np.array_equal(r1[0], r2[0]) and r1[1] == r2[1] and same_info(r1[4], r2[4])


def test_wrong_action_shape_raises():
    env = gym.make("SeatEnv/TruckSeat-v2").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape.*\(2,\)"):
        env.step(np.zeros(2, np.float32))
    with pytest.raises(ValueError, match=r"\(1, 3\)"):
        env.step(np.zeros((1, 3), np.float32))
    venv = gym.make_vec("SeatEnv/TruckSeat-v2", num_envs=3)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"\(3, 1\)"):
        venv.step(np.zeros((2, 1), np.float32))


@pytest.mark.parametrize("env_id", ["SeatEnv/PaperSeat-v2", "SeatEnv/TruckSeat-v2"])
@pytest.mark.parametrize("big,sat", [(5.0, 1.0), (-1.5, -1.0)])
def test_out_of_range_action_is_clipped(env_id, big, sat):
    ref, env = gym.make(env_id).unwrapped, gym.make(env_id).unwrapped
    ref.reset(seed=0)
    env.reset(seed=0)
    o1, r1, _, _, i1 = ref.step(np.array([sat], np.float32))
    o2, r2, _, _, i2 = env.step(np.array([big], np.float32))
    assert i2["action_clipped"] and not i1["action_clipped"]
    assert np.array_equal(o1, o2) and r1 == r2
    assert np.array_equal(ref.sim.state, env.sim.state)


def test_unknown_kwarg_raises():
    with pytest.raises(TypeError, match="no_such_option"):
        gym.make("SeatEnv/TruckSeat-v2", no_such_option=1)
    with pytest.raises(TypeError, match="no_such_option"):
        gym.make_vec("SeatEnv/TruckSeat-v2", num_envs=2, no_such_option=1)


@pytest.mark.parametrize("kwargs,name", [
    (dict(seat_mass=-1), "seat_mass"),
    (dict(control_period=0), "control_period"),
    (dict(episode_duration=float("nan")), "episode_duration"),
    (dict(action_delay=-1), "action_delay"),
    (dict(observation_mode="pixels"), "observation_mode"),
    (dict(reward_weights={"tracking": -1.0}), "reward_weights.tracking"),
    (dict(sensor_noise={"position": float("inf")}), "sensor_noise.position"),
    (dict(n_substeps=0), "n_substeps"),
    (dict(excitation="sprung_sweep"), "excitation"),
])
def test_bad_option_value_raises(kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make("SeatEnv/TruckSeat-v2", **kwargs)


def test_bad_params_raise():
    with pytest.raises(ValueError, match="SeatParams.mass"):
        gym.make("SeatEnv/TruckSeat-v2", params=ModelParams(seat=SeatParams(mass=-1)))
    with pytest.raises(ValueError, match="params"):
        gym.make("SeatEnv/TruckSeat-v2", params={"seat": {"mass": 70}})
    with pytest.raises(ValueError, match="render_mode"):
        seat_env.SeatEnv("TruckSeat", render_mode="human")


def test_reset_options_rejected():
    env = gym.make("SeatEnv/TruckSeat-v2").unwrapped
    with pytest.raises(ValueError, match="options"):
        env.reset(seed=0, options={"x": 1})


# ---------------------------------------------------------------------------- info
@pytest.mark.parametrize("env_id", IDS)
def test_step_info(env_id):
    env = gym.make(env_id, episode_duration=SHORT, t_reach=0.0)
    steps = rollout(env, 0, actions(60))
    reset_info = steps[0][4]
    assert {"nominal_params", "true_params"} <= set(reset_info)
    for o, r, te, tr, info in steps[1:]:
        for k in FLOAT_INFO:
            assert type(info[k]) is float, k
            assert math.isfinite(info[k]), k
        assert info["tracking_error"] == info["x_h"] - info["x_hd"]
        assert info["stroke"] == pytest.approx(info["x_h"] - info["x_s"], abs=1e-12)
        if env_id == "SeatEnv/PaperSeat-v2":
            assert info["spool_position"] == 0.0 and info["load_pressure"] == 0.0
        if env_id in SWEEP_IDS:
            assert 0.1 <= info["excitation_freq_hz"] <= 10.0
        else:
            assert info["excitation_freq_hz"] == 0.0
    assert steps[-1][3]  # truncated at the end of the short episode
    assert all("episode_metrics" not in s[4] for s in steps[1:-1])
    em = steps[-1][4]["episode_metrics"]
    for k in METRIC_KEYS:
        assert isinstance(em[k], float) and math.isfinite(em[k]) and em[k] >= 0, k
    assert steps[1][4]["t"] == pytest.approx(1e-3) and steps[-1][4]["t"] == pytest.approx(SHORT)


@pytest.mark.parametrize("env_id", SWEEP_IDS)
def test_sweep_frequency_over_episode(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    t = np.linspace(0.0, make_config(env.unwrapped.task).episode_duration, 501)
    f = np.array([env.unwrapped.sim.excitation.frequency_hz(np.array([x]))[0] for x in t])
    assert f.min() >= 0.1 - 1e-9 and f.max() <= 10.0 + 1e-9
    assert f.max() - f.min() > 5.0  # it sweeps


def test_nominal_params_hide_true_params():
    env = gym.make("SeatEnv/TruckSeatRandom-v2")
    _, info = env.reset(seed=8)
    true, nominal = info["true_params"], info["nominal_params"]
    base = ModelParams().as_dict()

    def values(x):
        if isinstance(x, dict):
            for v in x.values():
                yield from values(v)
        elif isinstance(x, (list, tuple)):
            for v in x:
                yield from values(v)
        elif isinstance(x, (int, float)) and not isinstance(x, bool):
            yield float(x)

    known = set(values(nominal))
    changed = [(g, n, v) for g, d in true.items() for n, v in d.items() if v != base[g][n]]
    assert len(changed) >= 5  # the randomised fields
    assert true["seat"]["mass"] != base["seat"]["mass"]
    for g, n, v in changed:
        assert v not in known, f"{g}.{n} leaks into nominal_params"
    # the nominal (controller) knowledge is the same whatever the draw
    _, info2 = env.reset(seed=9)
    assert info2["nominal_params"] == nominal and info2["true_params"] != true


def test_seat_mass_kwarg_changes_truth_not_nominal():
    env = gym.make("SeatEnv/TruckSeat-v2", seat_mass=95.0, episode_duration=SHORT)
    _, info = env.reset(seed=0)
    assert info["true_params"]["seat"]["mass"] == 95.0
    assert 95.0 not in info["nominal_params"]["seat"].values()
    ref = gym.make("SeatEnv/TruckSeat-v2", episode_duration=SHORT)
    ref.reset(seed=0)
    a = np.array([0.5], np.float32)
    for _ in range(20):
        o, *_ = env.step(a)
        o_ref, *_ = ref.step(a)
    assert not np.array_equal(o, o_ref)


# ---------------------------------------------------------------------------- observation
@pytest.mark.parametrize("env_id", IDS)
def test_observation(env_id):
    env = gym.make(env_id, episode_duration=SHORT)
    space = env.observation_space
    table = env.unwrapped.observation_table
    assert len(table) == space.shape[0]
    for k, row in enumerate(table):
        assert row["index"] == k and row["name"] and row["unit"] and row["scale"] > 0
    assert len({row["name"] for row in table}) == len(table)
    for o, *_ in rollout(env, 0, actions(60)):
        assert o.dtype == np.float32 and o.shape == space.shape
        assert np.isfinite(o).all() and space.contains(o)
    full = gym.make(env_id, observation_mode="full_state", episode_duration=SHORT)
    assert full.observation_space.shape[0] > space.shape[0]
    assert len(full.unwrapped.observation_table) == full.observation_space.shape[0]
    for o, *_ in rollout(full, 0, actions(10)):
        assert full.observation_space.contains(o)


def test_observation_table_function():
    for task in ("PaperSeat", "TruckSeat"):
        rows = observation_table(make_config(task))
        assert [r["name"] for r in rows][:3] == ["x_h", "xdot_h", "x_hd"]
        assert rows[-1]["name"] == "prev_action"
    env = gym.make("SeatEnv/TruckSeat-v2").unwrapped
    obs, info = env.reset(seed=0)
    assert info["nominal_params"]["observation_names"] == env.observation_names


def test_observation_is_scaled_measurement():
    env = gym.make("SeatEnv/TruckSeat-v2", episode_duration=SHORT)
    env.reset(seed=0)
    names = env.unwrapped.observation_names
    scales = {r["name"]: r["scale"] for r in env.unwrapped.observation_table}
    for _ in range(30):
        o, r, te, tr, info = env.step(np.array([0.7], np.float32))
    for name, key in (("x_h", "x_h"), ("x_hd", "x_hd"), ("x_s", "x_s"), ("stroke", "stroke"),
                      ("load_pressure", "load_pressure"), ("spool_position", "spool_position")):
        assert o[names.index(name)] == pytest.approx(info[key] / scales[name], rel=1e-5, abs=1e-6), name
    assert o[names.index("prev_action")] == pytest.approx(0.7)


def test_action_delay():
    env = gym.make("SeatEnv/TruckSeat-v2", action_delay=1, episode_duration=SHORT)
    env.reset(seed=0)
    _, _, _, _, i1 = env.step(np.array([0.5], np.float32))
    _, _, _, _, i2 = env.step(np.array([0.0], np.float32))
    assert i1["action_applied"] == 0.0
    assert i2["action_applied"] == pytest.approx(0.5 * ModelParams().hydraulic.spool_travel)


# ---------------------------------------------------------------------------- render
@pytest.mark.parametrize("env_id", ["SeatEnv/PaperSeat-v2", "SeatEnv/TruckSeatBump-v2"])
def test_render_frame(env_id, tmp_path):
    env = gym.make(env_id, render_mode="rgb_array", episode_duration=0.3)
    env.reset(seed=0)
    empty = env.render()  # right after reset: no trace yet
    for k in range(250):
        env.step(np.array([0.3 * math.sin(0.02 * k)], np.float32))
    frame = env.render()
    for f in (empty, frame):
        assert isinstance(f, np.ndarray) and f.dtype == np.uint8 and f.ndim == 3 and f.shape[2] == 3
        assert f.shape[0] >= 200 and f.shape[1] >= 200
        assert f.std() > 10 and len(np.unique(f.reshape(-1, 3), axis=0)) > 50  # not blank
    assert empty.shape == frame.shape and not np.array_equal(empty, frame)
    plain = gym.make(env_id)
    plain.reset(seed=0)
    assert plain.render() is None  # render_mode None


def test_render_saves_png(tmp_path):
    import matplotlib.image as mpimg

    env = gym.make("SeatEnv/TruckSeat-v2", render_mode="rgb_array", episode_duration=0.2)
    env.reset(seed=0)
    for _ in range(150):
        env.step(np.array([0.2], np.float32))
    path = tmp_path / "frame.png"
    mpimg.imsave(path, env.render())
    back = mpimg.imread(path)
    assert back.shape[:2] == env.render().shape[:2]


def test_staggered_autoreset_keeps_other_envs_noise_streams():
    """One env ends early (end stop) and resets; the others' noisy observations are untouched."""
    n, steps, seed = 3, 220, 7
    venv = gym.make_vec("SeatEnv/TruckSeatRandom-v2", num_envs=n, episode_duration=0.5)
    obs, _ = venv.reset(seed=seed)
    singles = [gym.make("SeatEnv/TruckSeatRandom-v2", episode_duration=0.5) for _ in range(n)]
    s_obs = [e.reset(seed=seed + i)[0] for i, e in enumerate(singles)]
    for i in range(n):
        np.testing.assert_array_equal(obs[i], s_obs[i])
    actions = np.zeros((n, 1), dtype=np.float32)
    actions[0] = 1.0  # drives env 0 into its end stop long before the others end
    ended_early = False
    for _ in range(steps):
        obs, _, term, trunc, info = venv.step(actions)
        ended_early |= bool(term[0])
        for i in (1, 2):
            o, _, _, _, inf = singles[i].step(actions[i])
            np.testing.assert_array_equal(obs[i], o)
            assert info["x_h"][i] == inf["x_h"]
    assert ended_early, "env 0 should have hit its end stop and reset"


def test_next_step_reset_info_describes_the_new_episode():
    venv = gym.make_vec("SeatEnv/TruckSeat-v2", num_envs=2, episode_duration=0.01)
    venv.reset(seed=0)
    for _ in range(10):
        _, _, _, trunc, _ = venv.step(np.zeros((2, 1), dtype=np.float32))
    assert trunc.all()
    _, reward, _, _, info = venv.step(np.zeros((2, 1), dtype=np.float32))
    assert np.all(reward == 0.0)
    assert np.all(info["t"] == 0.0) and np.all(info["x_h"] == 0.0) and np.all(info["action_applied"] == 0.0)
