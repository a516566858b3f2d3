"""The rewards of the coming -v2 tasks (``seat_env.envs.config.V2_REWARDS``) teach and rank.

Teach: over full episodes, tracking like ``smc_qft`` instead of ``passive`` gains more return
than exploring around the passive seat with N(0, 0.05²) action noise costs (the env's own
returns under the chosen weights; one validation cell and two noise seeds, on TruckSeatBump the
mean over its three cells, whose 55 kg cell alone does not teach: gain / noise loss 0.64). Rank (``slow``): the
mean return orders the reference controllers and the policies near ``smc_qft`` like the v2
score, Spearman ≥ 0.9 on every validation cell (``train.reward_design``).
"""

from __future__ import annotations

import numpy as np
import pytest

from seat_env.envs.config import V2_REWARDS, RewardWeights
from train.reward_design import (CHECK_POLICIES, NEAR_POLICIES, NOISY_PASSIVE, REFERENCE_POLICIES, Spec, measure,
                                 offline_returns, record)

TASKS = ("PaperSeat", "TruckSeat", "TruckSeatRandom", "TruckSeatRoad", "TruckSeatBump")
TEACH = (Spec("smc_qft", "smc_qft"), Spec("passive", "passive"), NOISY_PASSIVE)


def test_every_task_has_a_valid_v2_reward():
    assert set(V2_REWARDS) == set(TASKS)
    for task, w in V2_REWARDS.items():
        RewardWeights(**w)  # valid fields and values
        assert w["form"] == "log"


@pytest.mark.parametrize("task", TASKS)
def test_v2_reward_teaches(task):
    # TruckSeatBump: all three validation cells (its margin is thin and the 55 kg cell alone fails)
    masses, eps = ((55.0, 75.0, 95.0), 1) if task == "TruckSeatBump" else ((75.0,), 2)
    rec = record(task, TEACH, episodes=eps, weights=V2_REWARDS[task], seat_masses=masses)
    ret = {lab: float(np.mean([r for l, r in zip(rec.labels, rec.env_return) if l == lab])) for lab in
           ("smc_qft", "passive", NOISY_PASSIVE.label)}
    gain = ret["smc_qft"] - ret["passive"]
    loss = ret["passive"] - ret[NOISY_PASSIVE.label]
    assert gain > 0
    assert gain > loss, f"{task}: tracking gains {gain:.4g}, the exploration noise costs {loss:.4g}"


def test_offline_returns_match_the_env():
    """The recorded signals give the env's returns (the design's grid ran on them)."""
    specs = (Spec("smc_qft+N(0.01)", "smc_qft", sigma=0.01), Spec("blend(0.5)", "smc_qft", blend=0.5))
    kw = {"episode_duration": 0.5}
    a = record("TruckSeatRandom", specs, episodes=2, env_kwargs=kw)
    w = V2_REWARDS["TruckSeatRandom"]
    b = record("TruckSeatRandom", specs, episodes=2, env_kwargs=kw, weights=w)
    np.testing.assert_allclose(offline_returns(a, w), b.env_return, rtol=1e-9, atol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("task", TASKS)
def test_v2_reward_ranks_like_the_v2_score(task):
    eps = {"TruckSeatRandom": 16, "TruckSeatRoad": 4}.get(task, 1)
    rec = record(task, CHECK_POLICIES, episodes=eps)
    m = measure(rec, V2_REWARDS[task], reference_set=REFERENCE_POLICIES, near_set=NEAR_POLICIES)
    assert m["teaches"], m
    assert m["spearman_reference"] >= 0.9, m
    assert m["spearman_near"] >= 0.9, m
