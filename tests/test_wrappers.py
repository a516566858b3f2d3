"""Learner action interfaces (seat_env.wrappers): the force command through the nominal inner loop
and action repeat — the references' episodes reproduced, held decisions, summed rewards, refusals."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import baselines
import seat_env  # noqa: F401  (registers the ids)
from baselines.base import BaselinePolicy
from seat_env.wrappers import DECISION_PERIODS_KEY, ActionRepeat, ForceCommand, ForceToAction, Signals
from tests.bitwise import assert_same_bits

DURATION = 0.3  # s: 300 control periods, enough for the loop to build pressure and move the seat
KP, KD = 0.4, 0.05  # normalised force per (m of error), per (m/s of error): a law that pushes hard


def make(task="TruckSeat", duration=DURATION):
    return gym.make(f"SeatEnv/{task}-v2", episode_duration=duration)


def pd_command(x_h, xdot_h, x_hd, xdot_hd) -> np.ndarray:
    """A PD tracking law as the normalised float32 force command a learner would emit."""
    return np.clip(KP / 0.01 * (x_hd - x_h) + KD / 0.01 * (xdot_hd - xdot_h), -1, 1).astype(np.float32)


class PDForce(BaselinePolicy):
    """The same law as a reference controller: force ``a·force_range`` through baselines' inner loop."""

    def __init__(self, force_range: float):
        super().__init__()
        self.force_range = force_range

    def _setup(self, nominal):
        self.to_action = baselines.force_loop.ForceToAction(nominal)

    def _action(self, sig):
        a = pd_command(sig.x_h, sig.xdot_h, sig.x_hd, sig.xdot_hd).astype(np.float64)
        return self.to_action(a * self.force_range, sig)


def run_reference(policy, task, seed):
    env = make(task)
    obs, info = env.reset(seed=seed)
    policy.reset(info["nominal_params"])
    out, done = [], False
    while not done:
        action, _ = policy.predict(obs)
        obs, r, term, trunc, info = env.step(action)
        out.append((obs, r, term, trunc, info["action_applied"]))
        done = term or trunc
    return out


def run_wrapped(task, seed, command):
    env = ForceCommand(make(task), decision_interval=1)
    obs, info = env.reset(seed=seed)
    sig_of = _decoder(info["nominal_params"])
    out, done = [], False
    while not done:
        obs, r, term, trunc, info = env.step(command(sig_of(obs)))
        assert info[DECISION_PERIODS_KEY] == 1
        out.append((obs, r, term, trunc, info["action_applied"]))
        done = term or trunc
    return out


def _decoder(nominal):
    index = {n: k for k, n in enumerate(nominal["observation_names"])}
    scales = np.asarray(nominal["observation_scales"], dtype=np.float64)
    return lambda obs: Signals(np.asarray(obs, dtype=np.float64)[None, :], index, scales)


def test_baselines_use_the_seat_env_force_loop():
    # one implementation: the references' loop is seat_env's
    assert baselines.force_loop.ForceToAction is ForceToAction
    assert baselines.base.Signals is Signals


@pytest.mark.parametrize("task", ["TruckSeat", "PaperSeat"])
def test_passive_reference_episode_reproduced_bit_for_bit(task):
    ref = run_reference(baselines.make("passive"), task, seed=3)
    got = run_wrapped(task, 3, lambda sig: np.zeros(1, np.float32))
    assert len(got) == len(ref) == round(DURATION / 1e-3)
    assert_same_bits(got, ref)


@pytest.mark.parametrize("task", ["TruckSeat", "PaperSeat"])
def test_pd_force_law_episode_reproduced_bit_for_bit(task):
    force_range = make(task).unwrapped.nominal_params()["max_force"]
    ref = run_reference(PDForce(force_range), task, seed=5)
    commands = []

    def law(s):
        commands.append(pd_command(s.x_h, s.xdot_h, s.x_hd, s.xdot_hd))
        return commands[-1]

    got = run_wrapped(task, 5, law)
    assert_same_bits(got, ref)
    # the law acted (commands over a good part of the range, a seat path unlike the passive one),
    # so the comparison could have told two different force paths apart
    assert np.ptp(commands) > 0.2
    passive = run_reference(baselines.make("passive"), task, seed=5)
    assert max(abs(float(a[0][0]) - float(b[0][0])) for a, b in zip(got, passive)) > 1e-3


class Recorder(gym.Wrapper):
    """Records every control period under the wrapper: (observation before, action, reward)."""

    def __init__(self, env):
        super().__init__(env)
        self.periods: list[tuple[np.ndarray, np.ndarray, float]] = []

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def step(self, action):
        before = self._obs
        obs, r, term, trunc, info = self.env.step(action)
        self.periods.append((before, np.array(action), r))
        self._obs = obs
        return obs, r, term, trunc, info


def test_held_force_command_runs_the_inner_loop_every_period():
    k = 10
    rec = Recorder(make(duration=0.105))  # 105 periods: the last decision is cut short by the time limit
    env = ForceCommand(rec, decision_interval=k)
    obs, info = env.reset(seed=1)
    nominal = info["nominal_params"]
    loop = ForceToAction(nominal)
    sig_of = _decoder(nominal)
    rng = np.random.default_rng(0)
    done, decisions, varied = False, [], 0
    while not done:
        a = rng.uniform(-0.2, 0.2, 1).astype(np.float32)  # small forces: the spool is not pinned at its travel
        start = len(rec.periods)
        obs, reward, term, trunc, info = env.step(a)
        periods = rec.periods[start:]
        assert info[DECISION_PERIODS_KEY] == len(periods)
        assert info["force_command"] == float(a[0]) * nominal["max_force"]
        # the spool command of every period is the inner loop's on that period's observation
        force = np.array([info["force_command"]])
        for before, applied, _ in periods:
            expected = np.clip(loop(force, sig_of(before)), -1, 1).astype(np.float32)
            assert_same_bits(applied, expected)
        varied += len({float(p[1][0]) for p in periods}) > 1  # the loop moved the spool within the decision
        total = 0.0
        for _, _, r in periods:
            total += r
        assert reward == total
        decisions.append(len(periods))
        done = term or trunc
    assert trunc and not term
    assert decisions[:-1] == [k] * (len(decisions) - 1) and 1 <= decisions[-1] < k
    assert sum(decisions) == len(rec.periods)
    assert varied > len(decisions) // 2


def test_action_repeat_equals_stepping_the_task_k_times():
    k = 3
    env = ActionRepeat(make(duration=0.05), decision_interval=k)
    plain = make(duration=0.05)
    obs, _ = env.reset(seed=2)
    plain.reset(seed=2)
    rng = np.random.default_rng(1)
    done = False
    while not done:
        a = rng.uniform(-1, 1, 1).astype(np.float32)
        obs, reward, term, trunc, info = env.step(a)
        total, n = 0.0, 0
        for _ in range(k):
            p_obs, r, p_term, p_trunc, p_info = plain.step(a)
            total += r
            n += 1
            if p_term or p_trunc:
                break
        assert info[DECISION_PERIODS_KEY] == n
        assert_same_bits((obs, reward, term, trunc), (p_obs, total, p_term, p_trunc))
        assert info["t"] == p_info["t"]
        done = term or trunc
    assert "episode_metrics" in info


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2", None])
def test_bad_decision_interval_refused(bad):
    for wrapper in (ForceCommand, ActionRepeat):
        with pytest.raises(ValueError, match="decision_interval"):
            wrapper(make(), decision_interval=bad)


@pytest.mark.parametrize("bad", [0.0, -100.0, float("nan"), float("inf"), "1000", True])
def test_bad_force_range_refused(bad):
    with pytest.raises(ValueError, match="force_range"):
        ForceCommand(make(), force_range=bad)


def test_non_seat_env_refused():
    with pytest.raises(TypeError, match="ForceCommand wraps a seat task"):
        ForceCommand(gym.make("Pendulum-v1"))


@pytest.mark.parametrize("bad, error", [([np.nan], ValueError), ([0.1, 0.2], ValueError), (np.inf, ValueError),
                                        ("push", TypeError)])
def test_bad_force_command_refused_and_state_kept(bad, error):
    env = ForceCommand(make(), decision_interval=4)
    env.reset(seed=0)
    with pytest.raises(error, match="ForceCommand action"):
        env.step(bad)
    fresh = ForceCommand(make(), decision_interval=4)
    fresh.reset(seed=0)
    assert_same_bits(env.step([0.5])[:4], fresh.step([0.5])[:4])


def test_out_of_range_force_command_clipped_and_reported():
    env = ForceCommand(make(), force_range=500.0)
    env.reset(seed=0)
    info = env.step([3.0])[4]
    assert info["force_command_clipped"] and info["force_command"] == 500.0
    assert not env.step([-0.5])[4]["force_command_clipped"]


@pytest.mark.parametrize("task", ["TruckSeat", "PaperSeat"])
@pytest.mark.parametrize("wrap", [lambda e: ForceCommand(e, decision_interval=10),
                                  lambda e: ActionRepeat(e, decision_interval=10)], ids=["force", "repeat"])
def test_wrapped_envs_pass_the_env_checkers(task, wrap):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = wrap(make(task, duration=0.05))
    with pytest.warns(UserWarning, match="different from the unwrapped"):  # checking a wrapper on purpose
        check_env(env, skip_render_check=True)
    sb3_check_env(wrap(make(task, duration=0.05)), warn=True)
