"""Strict validation of the env options, actions and vector reset seeds, and a fuzz of each.

Every bad option raises a clean ``ValueError`` (``TypeError`` for unknown names) naming the
option and the value, at construction; a non-numeric action raises ``TypeError`` naming the
action and the expected shape and leaves the state unchanged.
"""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

import seat_env
from seat_env.envs import TASK_DEFAULTS, TaskConfig, make_config
from seat_env.envs.ids import parse_env_id
from seat_env.params import ModelParams

TASKS = tuple(TASK_DEFAULTS)


@pytest.mark.parametrize("kwargs,name", [
    (dict(randomize="no"), "randomize"),
    (dict(randomize="False"), "randomize"),
    (dict(randomize=1), "randomize"),
    (dict(terminate_on_end_stop="no"), "terminate_on_end_stop"),
    (dict(seat_mass=True), "seat_mass"),
    (dict(seat_mass="95"), "seat_mass"),
    (dict(action_delay=True), "action_delay"),
    (dict(action_delay=1.0), "action_delay"),
    (dict(action_delay=10 ** 9), "action_delay"),
    (dict(n_substeps=True), "n_substeps"),
    (dict(n_substeps=2.0), "n_substeps"),
    (dict(episode_duration="10"), "episode_duration"),
    (dict(episode_duration=1e-5), "episode_duration"),
    (dict(control_period=0.01), "control_period"),
    (dict(max_force=False), "max_force"),
    (dict(initial_state="ab"), "initial_state"),
    (dict(initial_state=(0.1, "1")), "initial_state"),
    (dict(initial_state=(True, 0.0)), "initial_state"),
    (dict(model=1), "model"),
    (dict(model=["truck"]), "model"),
    (dict(excitation=np.array(["bump"])), "excitation"),
    (dict(reference="sinus"), "reference"),
    (dict(excitation_kwargs="road_class=C"), "excitation_kwargs"),
    (dict(excitation_kwargs=[("amplitude", 0.01)]), "excitation_kwargs"),
    (dict(excitation_kwargs={1: 2}), "excitation_kwargs"),
    (dict(excitation_kwargs={"amplitude": True}), "excitation_kwargs"),
    (dict(excitation_kwargs={"amplitude": "0.01"}), "excitation_kwargs"),
    (dict(excitation_kwargs={"n_envs": 3}), "excitation_kwargs"),
    (dict(reference_kwargs=None), "reference_kwargs"),
    (dict(sensor_noise="yes"), "sensor_noise"),
    (dict(sensor_noise=1), "sensor_noise"),
    (dict(sensor_noise={"position": True}), "sensor_noise.position"),
    (dict(reward_weights={"tracking": 1e308}), "reward_weights.tracking"),
    (dict(reward_weights={"comfort": "1"}), "reward_weights.comfort"),
    (dict(reward_weights=[1, 2]), "reward_weights"),
    (dict(chattering_cutoff_hz=500.0), "chattering_cutoff_hz"),
    (dict(chattering_cutoff_hz=0.0), "chattering_cutoff_hz"),
    (dict(t_reach=None), "t_reach"),
])
def test_bad_option_raises_value_error_naming_it(kwargs, name):
    with pytest.raises(ValueError, match=name) as exc:
        gym.make("SeatEnv/TruckSeat-v2", **kwargs)
    assert "got" in str(exc.value)  # and the value


@pytest.mark.parametrize("task,kwargs,match", [
    ("TruckSeatRoad", dict(excitation_kwargs={"duration": 5.0}), "excitation_kwargs.duration"),
    ("TruckSeatRoad", dict(excitation_kwargs={"dtype": "float16"}), "float32"),
    ("TruckSeatRoad", dict(excitation_kwargs={"dtype": "foo"}), "float64"),
    ("TruckSeatRoad", dict(road_class=["C"]), "excitation_kwargs"),
    ("TruckSeatBump", dict(excitation_kwargs={"tracks": "middle"}), "tracks"),
    ("PaperSeat", dict(seat_force_law="cubic"), "'linear', 'nonlinear'"),
    ("PaperSeat", dict(observation_mode="pixels"), "'measured', 'full_state'"),
])
def test_cross_field_and_enum_checks_at_construction(task, kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_config(task, **kwargs)


def test_accepted_values_are_normalised():
    cfg = make_config("TruckSeat", randomize=np.bool_(True), n_substeps=np.int64(2), seat_mass=np.float32(80.0),
                      episode_duration=2, initial_state=np.array([0.0, 0.1]))
    assert cfg.randomize is True and type(cfg.n_substeps) is int and type(cfg.seat_mass) is float
    assert type(cfg.episode_duration) is float and cfg.initial_state == (0.0, 0.1)


def test_num_envs_must_be_a_positive_int():
    for bad in (True, 0, 2.0, "2"):
        with pytest.raises((ValueError, TypeError), match="num_envs"):
            gym.make_vec("SeatEnv/TruckSeat-v2", num_envs=bad)


# ---------------------------------------------------------------------------- actions
NON_NUMERIC = ["0.5", {"a": 0.5}, None, np.array(["0.5"]), np.array([0.5], dtype=object), np.array([None]),
               [None], np.array([True]), np.array([1 + 2j]), object(), [[0.1], [0.1, 0.2]]]


@pytest.mark.parametrize("bad", NON_NUMERIC, ids=lambda v: type(v).__name__ + str(getattr(v, "dtype", "")))
@pytest.mark.parametrize("vector", [False, True])
def test_non_numeric_action_raises_type_error_and_keeps_state(bad, vector):
    env = gym.make_vec("SeatEnv/TruckSeatRandom-v2", num_envs=1) if vector else \
        gym.make("SeatEnv/TruckSeatRandom-v2").unwrapped
    env.reset(seed=1)
    env.step(np.full((1, 1) if vector else 1, 0.3, np.float32))
    sim = env.sim
    before = [a.copy() for a in (sim.W, sim.params, sim._noise, sim._E, sim._Z, sim.last_obs)]
    with pytest.raises(TypeError, match=r"action.*shape \(1") as exc:
        env.step(bad)
    assert type(bad).__name__ in str(exc.value)
    for b, a in zip(before, (sim.W, sim.params, sim._noise, sim._E, sim._Z, sim.last_obs)):
        np.testing.assert_array_equal(a, b)


# ---------------------------------------------------------------------------- vector seeds
@pytest.mark.parametrize("bad", [-1, 1.5, np.array(3), True, np.bool_(False), "3", [1, -2, 3], [1.0, 2, 3],
                                 [1, 2], [True, 1, 2], np.array([[1, 2, 3]]), {0: 1}, (None, 1, 2)],
                         ids=repr)
def test_vector_reset_seed_must_be_a_non_negative_int_or_a_sequence_of_them(bad):
    env = gym.make_vec("SeatEnv/TruckSeat-v2", num_envs=3)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=bad)


def test_vector_reset_accepts_numpy_ints_and_arrays():
    env = gym.make_vec("SeatEnv/TruckSeatRoad-v2", num_envs=3, episode_duration=0.01)
    runs = []
    for seed in (4, np.int64(4), [4, 5, 6], (4, 5, 6), np.array([4, 5, 6])):
        runs.append(env.reset(seed=seed)[0])
    for obs in runs[1:]:
        np.testing.assert_array_equal(obs, runs[0])


# ---------------------------------------------------------------------------- fuzz
_POOL = [None, True, False, np.bool_(True), 0, 1, 3, -1, 2 ** 70, 0.0, 5e-4, 0.02, 0.5, -0.5, 1e308, -1e308,
         math.nan, math.inf, -math.inf, np.float32(0.25), np.int64(2), 1 + 2j, "", "no", "False", "truck", "bump",
         "linear", "full_state", b"x", [], [0.1, 0.2], (0.1, -0.2), np.array([1.0, 2.0]), np.array(0.5), {},
         {"amplitude": 0.01}, {"tracking": 2.0}, {"position": 1e-3}, {"road_class": "A"}, {"speed": -1},
         {"height": "x"}, {"t_start": math.nan}, {"dtype": "int8"}, {"duration": 0.5}, {"bogus": 1},
         object(), ModelParams(), seat_env.envs.SensorNoise(), seat_env.envs.RewardWeights(tracking=3.0)]
_FIELDS = [f.name for f in dataclasses.fields(TaskConfig)]


def _value_named(exc: BaseException, fields) -> bool:
    return any(f in str(exc) for f in fields)


def test_fuzz_options_give_clean_errors_or_a_working_env():
    rng = np.random.default_rng(12)
    built = 0
    for trial in range(600):
        task = TASKS[rng.integers(len(TASKS))]
        fields = list(rng.choice(_FIELDS, size=int(rng.integers(1, 3)), replace=False))
        kwargs = {f: _POOL[rng.integers(len(_POOL))] for f in fields}
        kwargs.setdefault("episode_duration", 0.02)
        try:
            env = gym.make(parse_env_id(task)[0], **kwargs)
        except (TypeError, ValueError) as exc:
            assert _value_named(exc, kwargs), (task, kwargs, exc)
            continue
        built += 1
        env.reset(seed=trial)
        for _ in range(5):
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            assert np.all(np.isfinite(obs)) and math.isfinite(r), (task, kwargs)
            assert np.all(np.isfinite(env.unwrapped.sim.state)), (task, kwargs)
            if term or trunc:
                env.reset()
    assert built >= 15  # the pool also holds valid values: the env is exercised, not only refused


def test_fuzz_actions_give_clean_errors_and_never_corrupt_the_state():
    rng = np.random.default_rng(5)
    pool = NON_NUMERIC + [np.nan, [np.inf], np.zeros(3), 0.5, np.zeros((1, 1)), [0.2], np.array([7.0]),
                          np.array([-3], dtype=np.int8), np.float32(0.1), (0.4,), np.array([1e308])]
    for task in TASKS:
        env = gym.make(parse_env_id(task)[0], episode_duration=0.05).unwrapped
        env.reset(seed=0)
        for _ in range(60):
            a = pool[rng.integers(len(pool))]
            w = env.sim.W.copy()
            try:
                obs, r, term, trunc, _ = env.step(a)
            except (TypeError, ValueError) as exc:
                assert "action" in str(exc), (a, exc)
                np.testing.assert_array_equal(env.sim.W, w)
                continue
            assert np.all(np.isfinite(obs)) and math.isfinite(r) and np.all(np.isfinite(env.sim.state))
            if term or trunc:
                env.reset()


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_vector_actions_out_of_range_are_clipped_and_non_finite_refused(dtype):
    import copy

    env = gym.make_vec("SeatEnv/TruckSeat-v2", num_envs=4)
    env.reset(seed=2)
    twin = copy.deepcopy(env)
    big = np.array([[0.2], [5.0], [-7.0], [1.0]], dtype)
    obs, r, _, _, info = env.step(big)
    obs2, r2, _, _, info2 = twin.step(np.array([[0.2], [1.0], [-1.0], [1.0]], dtype))
    assert info["action_clipped"].tolist() == [False, True, True, False]
    assert not info2["action_clipped"].any()
    assert np.array_equal(obs, obs2) and np.array_equal(r, r2)
    assert np.array_equal(big, np.array([[0.2], [5.0], [-7.0], [1.0]], dtype))  # the caller's array is not written
    for bad in (np.nan, np.inf, -np.inf):
        w = env.unwrapped.sim.W.copy()
        a = np.array([[0.2], [bad], [0.0], [0.5]], dtype)  # nothing else out of range
        with pytest.raises(ValueError, match=r"action must be finite.*env\(s\) \[1\]"):
            env.step(a)
        np.testing.assert_array_equal(env.unwrapped.sim.W, w)
