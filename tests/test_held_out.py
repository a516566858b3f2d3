"""Every test episode of every official task is held out: no training or selection episode has
its excitation and its reference (the ``-v2`` tasks draw both per episode from the seed,
``random_phase``; docs/protocol.md, "Held-out episodes")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seat_env import benchmark
from seat_env.envs.config import make_config
from seat_env.envs.core import SeatSimulation
from seat_env.road.sweep import sweep_frequency_hz

#: Training seeds covered (the protocol's ten), envs per training seed (the largest
#: ``num_envs`` of a shipped config is 16) and episodes per training env (the standard tier's
#: longest run, SAC's 4 envs at 225 s each, is 23 episodes of 10 s; PPO's sizing sweep, 16 envs
#: at 187.5 s each, 19).
TRAINING_SEEDS = benchmark.TRAINING_SEEDS
TRAINING_ENVS = 16
TRAINING_EPISODES = 40
#: Selection episodes covered: every training-time evaluation re-seeds its env at these seeds.
SELECTION_EPISODES = 64
#: Sample times of an episode's fingerprint (s): its excitation and reference on this grid; a fifth
#: of the 0.05 s the bump lasts on the bump task (a coarser grid would step over it).
GRID_STEP = 0.2
BUMP_GRID_STEP = 0.01


def _grid(task: str) -> np.ndarray:
    step = BUMP_GRID_STEP if task == "TruckSeatBump" else GRID_STEP
    return np.arange(0.0, make_config(task, version=2).episode_duration, step)


def _fingerprints(task: str, seeds: list[int], episodes: int = 1, **kwargs) -> np.ndarray:
    """The excitation (every track, displacement and rate) and the reference (x_hd and its rate) of
    episodes ``0 .. episodes-1`` of envs seeded with each seed, on the grid: one row per episode."""
    grid = _grid(task)
    sim = SeatSimulation(make_config(task, version=2, **kwargs), len(seeds))
    for i, s in enumerate(seeds):
        sim.seed_env(i, s)
    every = np.arange(sim.n)
    rows = []
    for _ in range(episodes):
        sim.reset_envs(every)  # what a reset (or an autoreset) of each env draws
        parts = []
        for tg in grid:
            z, zd = sim.excitation.sample(tg + sim.excitation_shift)
            x, xd, _ = sim.reference.sample(tg + sim.reference_shift)
            parts += [z, zd, x[None], xd[None]]
        rows.append(np.concatenate(parts, axis=0).T)  # (envs, features)
    return np.concatenate(rows, axis=0)


def _nearest(test: np.ndarray, seen: np.ndarray) -> float:
    """The smallest max-abs difference between a test row and a seen row."""
    best = math.inf
    for k in range(0, len(test), 16):
        d = np.abs(test[k:k + 16, None, :] - seen[None, :, :]).max(axis=-1)
        best = min(best, float(d.min()))
    return best


def _split_rows(task: str, split: str) -> list[np.ndarray]:
    """Per cell of the split, its episodes' fingerprints (the cells share their seeds: paired)."""
    base = benchmark.seeds(split)
    return [_fingerprints(task, [base + j for j in range(cell["episodes"])], **cell["env_kwargs"])
            for cell in benchmark.cells(task, split)]


@pytest.mark.parametrize("task", list(benchmark.OFFICIAL_TASKS))
def test_no_test_episode_is_a_training_or_selection_episode(task):
    assert benchmark.task_id(task).endswith("-v2") and make_config(task, version=2).random_phase
    cells = _split_rows(task, "test")
    test = np.concatenate(cells)
    training = _fingerprints(task, [benchmark.TRAIN_SEED_STRIDE * s + i for s in TRAINING_SEEDS
                                    for i in range(TRAINING_ENVS)], episodes=TRAINING_EPISODES)
    selection = _fingerprints(task, [benchmark.SEED_RANGES["training_eval"].start + j
                                     for j in range(SELECTION_EPISODES)])
    validation = np.concatenate(_split_rows(task, "validation"))
    # the seat mass sets neither the excitation nor the reference: the fingerprints compare episodes
    # across cells, the stronger claim
    for name, seen in (("training", training), ("selection", selection), ("validation", validation)):
        gap = _nearest(test, seen)  # exactly 0 for one draw: the same seed stream, the same code
        assert gap > 0.0, f"{task}: a test episode's excitation and reference are a {name} episode's"
    for cell in cells:
        assert len(np.unique(cell.round(12), axis=0)) == len(cell), f"{task}: two test episodes of a cell are one draw"


@pytest.mark.parametrize("task", ["TruckSeat", "PaperSeat", "TruckSeatBump"])
def test_the_v1_tasks_were_not_held_out(task):
    """What the v2 draw mends: on a deterministic v1 task every seed gives the same episode."""
    grid = _grid(task)
    sim = SeatSimulation(make_config(task, version=1), 2)
    sim.seed_env(0, benchmark.seeds("test"))
    sim.seed_env(1, 0)  # a training seed
    sim.reset_envs(np.arange(2))
    samples = [sim.excitation.sample(np.full(2, tg))[0] for tg in grid]
    assert all(np.array_equal(z[:, 0], z[:, 1]) for z in samples)


@pytest.mark.legacy_id
def test_the_drawn_shifts_lie_in_their_declared_ranges_and_reach_the_env():
    """The kernel evaluates the reference and the sweep at ``t + shift``: the info rows a v2 episode
    reports are the Python-side signals at the shifted time, for the drawn shifts."""
    import gymnasium as gym

    env = gym.make("SeatEnv/TruckSeat-v2")
    env.reset(seed=benchmark.seeds("test"))
    sim = env.unwrapped.sim
    (r_lo, r_hi), (e_lo, e_hi) = sim.reference.episode_shift_range(), sim.excitation.episode_shift_range()
    assert (r_lo, r_hi) == (0.0, 2.0) and (e_lo, e_hi) == (0.0, 0.5)  # one period of 0.05 sin(pi t); one sweep cycle
    tau_r, tau_e = float(sim.reference_shift[0]), float(sim.excitation_shift[0])
    assert r_lo <= tau_r < r_hi and e_lo <= tau_e < e_hi
    for _ in range(250):
        _, _, _, _, info = env.step(np.zeros(1, dtype=np.float32))
    t = info["t"]
    assert info["x_hd"] == pytest.approx(0.05 * math.sin(math.pi * (t + tau_r)), abs=1e-15)
    assert info["excitation_freq_hz"] == pytest.approx(float(sweep_frequency_hz(t + tau_e)), abs=1e-12)
    env.close()


def test_a_bump_arrives_within_its_spread():
    sim = SeatSimulation(make_config("TruckSeatBump", version=2), 64)
    for i in range(64):
        sim.seed_env(i, benchmark.seeds("validation") + i)
    sim.reset_envs(np.arange(64))
    lo, hi = sim.excitation.episode_shift_range()
    assert lo < 0.0 == hi and np.all((lo <= sim.excitation_shift) & (sim.excitation_shift < hi))
    arrival = sim.excitation.t_start - sim.excitation_shift  # the bump is evaluated at t + shift
    assert arrival.min() >= sim.excitation.t_start and arrival.max() - arrival.min() > 0.4


def test_random_phase_refuses_the_literal_sweep():
    with pytest.raises(ValueError, match="random_phase: the literal sweep"):
        make_config("TruckSeat", version=2, excitation_kwargs={"mode": "literal"})
