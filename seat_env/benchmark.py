"""The benchmark protocol, importable with the envs alone (no SB3, no torch): the official tasks,
the evaluation cells, the one seed table, the budgets, the reference and the score.

Everything ``docs/protocol.md`` declares is declared here, once; ``train.protocol`` (the
statistics and the evaluation runs), ``seat-env compare``, ``sweep``, ``report``, training-time
selection and the docs read it. As D4RL's ``get_normalized_score``, a user scores metrics they
computed themselves:

>>> from seat_env import benchmark
>>> ref = benchmark.reference_metrics("TruckSeat")           # smc_qft on the test cells
>>> benchmark.score("TruckSeat", ref)["score"]
1.0
>>> benchmark.score("TruckSeat", benchmark.no_control_metrics("TruckSeat"))["score"]  # passive
0.0
>>> twice_as_good = {cell: {k: v / 2 for k, v in m.items()} for cell, m in ref.items()}
>>> out = benchmark.score("TruckSeat", twice_as_good)
>>> round(out["score"], 3), {k: round(r, 6) for k, r in out["ratios"].items()}["tracking_rms"]
(1.343, 2.0)

**Versions.** This is protocol 2 (:data:`PROTOCOL_VERSION`): the ``-v2`` tasks, whose every
episode is a new draw (no test episode is a training or selection episode), and the anchored score
:func:`task_score_v2`. Protocol 1 (the ``-v1``/``-v0`` ids, deterministic on three tasks, the capped
score :func:`task_score`) is kept to read and report the results written under it
(:data:`PROTOCOL_TASKS`, :data:`PROTOCOL_EPISODES`; every function that depends on the version
takes ``version``). Every sweep result line records its ``protocol_version`` (lines written before
the field are version 1), and ``seat-env report`` refuses to pool lines of different versions.
Protocol 2's training budgets (:data:`BUDGETS`) are simulated seconds of experience summed over the
training envs, the same for every method; :func:`budget_decisions` converts one to a run's
decisions (protocol 1's counted decisions, :data:`PROTOCOL_BUDGETS`):

>>> benchmark.budget_decisions(benchmark.BUDGETS["smoke"], "PaperSeat")               # 1 kHz
2000
>>> benchmark.budget_decisions(benchmark.BUDGETS["smoke"], "PaperSeat", decimation=5)  # 200 Hz
400

**The v2 score** (:func:`task_score_v2`; docs/protocol.md): anchored at no control = 0 and
``smc_qft`` = 1, a 2× loss anywhere below 1 whatever the gains, strictly increasing in every metric
(no cap ties), a saturated peak force left out.

**The v1 score** (reference :data:`REFERENCE` = ``smc_qft``). For every
evaluation cell ``c`` (a seat mass; ``TruckSeatRandom`` has one cell, its masses are drawn) and
every target metric ``k`` of :data:`SCORE_METRICS` (all "lower is better"), the ratio
``r_ck = mean_ref_ck / mean_pol_ck`` of the episode means. The score is the geometric mean

    S = exp( mean_{c,k} clip(ln r_ck, -ln DEGRADATION_FLOOR, +ln IMPROVEMENT_CAP) ),

so ``smc_qft`` scores exactly 1 and a policy ``x`` times better on every metric scores ``x``
(up to the cap). A policy with an episode that ends early *fails* (``S = 0``), whatever its
metrics: on the truck tasks an end-stop contact ends the episode, on every task a non-physical
state does. Beside the score the per-metric ratios ``R_k = exp(mean_c ln r_ck)`` (unclipped) are
reported, so no one number hides a trade.
"""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

__all__ = ["PROTOCOL_VERSION", "OFFICIAL_TASKS", "TASK_IDS", "REFERENCE", "SCORE_METRICS", "IMPROVEMENT_CAP",
           "DEGRADATION_FLOOR", "SEAT_MASSES", "VALIDATION_SEAT_MASSES", "QUICK_SEAT_MASSES", "SPLIT_SEAT_MASSES",
           "EPISODES", "SEED_RANGES", "TRAIN_SEED_STRIDE", "SPLITS", "SEED_BASE", "TRAINING_SEEDS", "BUDGETS", "task_id", "task_name",
           "cells", "seeds", "cell_key", "cell_means", "task_score", "reference_metrics", "no_control_metrics",
           "score", "protocol_version_of", "NO_CONTROL", "GAIN_SCALE", "SATURATION", "force_limit",
           "task_score_v2", "score_cells", "VERSIONS", "PROTOCOL_TASKS", "PROTOCOL_EPISODES", "MIN_EPISODES",
           "QUICK_EPISODES", "QUICK_DEFAULT_MASSES", "ALL_SPLITS", "anchors_path", "PROTOCOL_BUDGETS",
           "BUDGET_UNITS", "budget_seconds", "decision_period", "budget_decisions", "score_replicates", "rank_key"]

#: The version of this protocol (its tasks, cells, seeds and score); recorded on every result line.
PROTOCOL_VERSION = 2
#: Every version's protocol this module can still read.
VERSIONS = (1, 2)

_TASKS = ("PaperSeat", "TruckSeat", "TruckSeatRandom", "TruckSeatRoad", "TruckSeatBump")
#: The official id of every task, per protocol version (``docs/protocol.md``). Version 2: the
#: ``-v2`` ids (episodes drawn per seed, the road task's tires unilateral, a reward that teaches).
#: Version 1: the version whose return ordered the reference policies most like its score.
PROTOCOL_TASKS: dict[int, dict[str, str]] = {
    1: {"PaperSeat": "SeatEnv/PaperSeat-v1", "TruckSeat": "SeatEnv/TruckSeat-v1",
        "TruckSeatRandom": "SeatEnv/TruckSeatRandom-v1", "TruckSeatRoad": "SeatEnv/TruckSeatRoad-v0",
        "TruckSeatBump": "SeatEnv/TruckSeatBump-v1"},
    2: {task: f"SeatEnv/{task}-v2" for task in _TASKS},
}
#: The official tasks of this protocol and their ids.
OFFICIAL_TASKS: dict[str, str] = PROTOCOL_TASKS[PROTOCOL_VERSION]
TASK_IDS = tuple(OFFICIAL_TASKS.values())
REFERENCE = "smc_qft"
#: Target metrics of the score (docs/metrics.md); lower is better for each.
SCORE_METRICS = ("tracking_rms", "chattering_energy", "peak_force", "awk_rms")
#: Largest credit one metric of one cell can give (ratio to the reference).
IMPROVEMENT_CAP = 2.0
#: Smallest ratio one metric of one cell can give (keeps the score finite and > 0).
DEGRADATION_FLOOR = 100.0

#: Seat (driver-plus-seat) masses of the test cells, kg: the chapter's m_hmin, simulated mass and m_hmax.
SEAT_MASSES = (50.0, 70.0, 100.0)
#: Seat masses of the validation cells, kg: inside the same design interval [m_hmin, m_hmax] and
#: none of the test masses, so a choice made on validation is made on other episodes even where
#: an episode does not depend on its seed (PaperSeat, TruckSeat, TruckSeatBump).
VALIDATION_SEAT_MASSES = (55.0, 75.0, 95.0)
#: Seat masses of the quick split (``seat-env compare``'s look: the test masses; 70 kg alone on
#: every task but TruckSeat unless ``--full``).
QUICK_SEAT_MASSES = SEAT_MASSES
#: The quick split's masses per task without ``--full`` (the others: 70 kg).
QUICK_DEFAULT_MASSES: dict[str, tuple[float, ...]] = {"TruckSeat": SEAT_MASSES}
#: Episodes per cell of the quick split.
QUICK_EPISODES = 10
#: Seat masses of each split's cells.
SPLIT_SEAT_MASSES: dict[str, tuple[float, ...]] = {"quick": QUICK_SEAT_MASSES, "validation": VALIDATION_SEAT_MASSES,
                                                   "test": SEAT_MASSES}
#: Smallest number of episodes of a v2 cell: every cell then carries an estimate of its episodes' spread.
MIN_EPISODES = 8
#: Episodes per cell of the held-out splits, per protocol version: the number that puts the 95 % CI
#: of each target metric of smc_qft within +-5 % of its mean (measured on the validation cells,
#: ``train.protocol.episodes_needed``; docs/protocol.md), at least :data:`MIN_EPISODES` in version 2.
#: Version 1: one episode on its three deterministic tasks.
PROTOCOL_EPISODES: dict[int, dict[str, int]] = {
    1: {"PaperSeat": 1, "TruckSeat": 1, "TruckSeatBump": 1, "TruckSeatRoad": 16, "TruckSeatRandom": 160},
    2: {"PaperSeat": 8, "TruckSeat": 8, "TruckSeatBump": 8, "TruckSeatRoad": 30, "TruckSeatRandom": 155},
}
EPISODES: dict[str, int] = PROTOCOL_EPISODES[PROTOCOL_VERSION]

#: The one seed table: which seeds each use may draw episodes from (disjoint ranges). Training env
#: ``i`` of training seed ``s`` starts from ``TRAIN_SEED_STRIDE·s + i``; training-time evaluation
#: (checkpoint selection) uses its own range; ``seat-env evaluate`` / ``compare`` start at the quick range; the
#: protocol's held-out splits, episode ``j`` of a cell at ``SEED_RANGES[split].start + j``.
SEED_RANGES: dict[str, range] = {
    "training": range(0, 5_000),
    "training_eval": range(5_000, 10_000),
    "quick": range(10_000, 100_000),
    "validation": range(100_000, 200_000),
    "test": range(200_000, 300_000),
}
#: Training env ``i`` of training seed ``s`` starts from ``TRAIN_SEED_STRIDE·s + i``.
TRAIN_SEED_STRIDE = 100
#: The held-out evaluation splits of the protocol.
SPLITS = ("validation", "test")
#: Every split a cell may belong to: the quick look (``seat-env compare``) and the held-out splits.
ALL_SPLITS = ("quick",) + SPLITS
SEED_BASE: dict[str, int] = {split: SEED_RANGES[split].start for split in ALL_SPLITS}
#: Training seeds of every (algorithm, task) in a published comparison (the standard sweep): the
#: protocol's minimum of ten, so that the IQM's stratified-bootstrap intervals (rliable) rest on
#: more than a handful of runs; quick looks (the short tier) may use fewer.
TRAINING_SEEDS = tuple(range(10))
#: Training budgets by tier, per protocol version. Version 2: simulated seconds of experience
#: summed over the training envs, the same for every method whatever its control rate and number of
#: envs (:func:`budget_decisions` turns them into a run's decisions). The standard tier is sized
#: from learning curves: the budget from which the tuned best from-scratch learner's validation
#: curve is flat (``train.sizing``; PPO's sizing sweep, docs/results/sizing_ppo: flat from its
#: checkpoint at 897 s, PPO ending on a whole rollout within the tier). The short tier, every
#: learner's tuning budget, gives SAC's experience at version 1's short tier (50 000 decisions at
#: 200 Hz: 250 s). Version 1: agent decisions (SB3 ``num_timesteps``), so PPO at 1 kHz saw a fifth
#: of the simulated time SAC and TD3 at 200 Hz did.
PROTOCOL_BUDGETS: dict[int, dict[str, float]] = {
    1: {"smoke": 2_000, "short": 50_000, "standard": 300_000},
    2: {"smoke": 2.0, "short": 250.0, "standard": 900.0},
}
#: The unit of each version's budgets.
BUDGET_UNITS: dict[int, str] = {1: "decisions", 2: "simulated seconds"}
#: This protocol's training budgets by tier (simulated seconds summed over the training envs).
BUDGETS: dict[str, float] = PROTOCOL_BUDGETS[PROTOCOL_VERSION]

_DATA = Path(__file__).resolve().parent / "data"


def anchors_path(version: int = PROTOCOL_VERSION) -> Path:
    """The shipped anchors (the reference's and no control's test-cell means) of a protocol version."""
    return _DATA / f"reference_v{_version(version)}_test.json"


def _version(version: Any) -> int:
    if isinstance(version, bool) or version not in VERSIONS:
        raise ValueError(f"unknown protocol version {version!r}; versions: {list(VERSIONS)}")
    return int(version)


def budget_seconds(tier: str, version: int = PROTOCOL_VERSION) -> float:
    """The simulated seconds of a budget tier of protocol ``version`` (2 or later; version 1's
    tiers count decisions, :data:`PROTOCOL_BUDGETS`); ``ValueError`` naming an unknown tier."""
    version = _version(version)
    if BUDGET_UNITS[version] != "simulated seconds":
        raise ValueError(f"protocol {version}'s budgets count {BUDGET_UNITS[version]}, not simulated seconds")
    tiers = PROTOCOL_BUDGETS[version]
    if tier not in tiers:
        raise ValueError(f"unknown budget tier {tier!r}; tiers of protocol {version}: {list(tiers)}")
    return float(tiers[tier])


def decision_period(env_id: str, decimation: int = 1, env_kwargs: Mapping[str, Any] | None = None) -> float:
    """Simulated seconds between two agent decisions of a training run on ``env_id`` (any form
    :func:`seat_env.envs.parse_env_id` takes; its registered version applies): the task's
    ``control_period`` (with ``env_kwargs`` over its defaults, as the run's training env is built)
    times ``decimation``, the physics steps each decision is held for (a config's ``decimation``)."""
    import gymnasium as gym

    from .envs import parse_env_id
    from .envs.config import make_config

    if isinstance(decimation, bool) or not isinstance(decimation, int) or decimation < 1:
        raise ValueError(f"decimation must be a positive int, got {decimation!r}")
    registered, _ = parse_env_id(env_id)
    cfg = make_config(**{**gym.spec(registered).kwargs, **dict(env_kwargs or {})})
    return float(cfg.control_period) * decimation


def budget_decisions(seconds: float, env_id: str, decimation: int = 1,
                     env_kwargs: Mapping[str, Any] | None = None) -> int:
    """The agent decisions, summed over the training envs (SB3's ``total_timesteps``), that make
    ``seconds`` of simulated experience on ``env_id``:
    ``round(seconds / (control_period · decimation))`` (:func:`decision_period`). A budget that is
    not a positive finite number, or that rounds to no decision, is refused with a ``ValueError``
    naming it."""
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not math.isfinite(seconds) \
            or seconds <= 0:
        raise ValueError(f"a budget of simulated seconds must be a positive finite number, got {seconds!r}")
    period = decision_period(env_id, decimation, env_kwargs)
    decisions = round(seconds / period)
    if decisions < 1:
        raise ValueError(f"a budget of {seconds!r} simulated seconds is no decision at one per {period:g} s "
                         f"(control_period x decimation {decimation}) on {env_id}")
    return int(decisions)


def task_id(task: str, version: int = PROTOCOL_VERSION) -> str:
    """The official id of a task given by name (``TruckSeat``) or id under a protocol version;
    ``ValueError`` naming it otherwise."""
    tasks = PROTOCOL_TASKS[_version(version)]
    if task in tasks:
        return tasks[task]
    if task in tasks.values():
        return task
    raise ValueError(f"unknown task {task!r}; official tasks of protocol {version}: {list(tasks)}")


def task_name(task: str) -> str:
    """The name of an official task given by name or by any registered version's id
    (``SeatEnv/PaperSeat-v0``, ``seat_env:`` ids too: :func:`seat_env.envs.parse_env_id`)."""
    from .envs import parse_env_id

    try:
        name = parse_env_id(task)[1] if isinstance(task, str) else None
    except ValueError:
        name = None
    if name not in OFFICIAL_TASKS:
        raise ValueError(f"unknown task {task!r}; official tasks: {list(OFFICIAL_TASKS)}")
    return name


def seeds(split: str) -> int:
    """Seed of episode 0 of every cell of ``split`` (``"quick"``, ``"validation"`` or ``"test"``)."""
    if split not in SEED_BASE:
        raise ValueError(f"unknown split {split!r}; splits: {list(ALL_SPLITS)}")
    return SEED_BASE[split]


def cells(task: str, split: str = "test", version: int = PROTOCOL_VERSION, *,
          full: bool = False) -> list[dict[str, Any]]:
    """The evaluation cells of a task on a split: ``[{"env_kwargs": {...}, "episodes": n}, ...]``
    (one per seat mass of :data:`SPLIT_SEAT_MASSES`, or one drawn-mass cell on TruckSeatRandom).

    The quick split (``seat-env compare``) has :data:`QUICK_EPISODES` episodes per cell and, unless
    ``full``, the masses of :data:`QUICK_DEFAULT_MASSES` (70 kg on the tasks it does not name)."""
    name = task_name(task)
    seeds(split)  # names an unknown split
    if split == "quick":
        n = QUICK_EPISODES
        masses = SPLIT_SEAT_MASSES["quick"] if full else QUICK_DEFAULT_MASSES.get(name, (70.0,))
    else:
        n = PROTOCOL_EPISODES[_version(version)][name]
        masses = SPLIT_SEAT_MASSES[split]
    if name == "TruckSeatRandom":  # the mass is drawn per episode from the randomisation box
        return [{"env_kwargs": {}, "episodes": n}]
    return [{"env_kwargs": {"seat_mass": m}, "episodes": n} for m in masses]


def cell_key(cell_or_record: Mapping[str, Any]) -> float | None:
    """The key of a cell, or of an episode record's cell: its seat mass, ``None`` when drawn."""
    return (cell_or_record.get("env_kwargs") or {}).get("seat_mass")


def cell_means(records: Sequence[Mapping[str, Any]], episodes: bool = False) -> dict[Any, dict[str, Any]]:
    """Per cell (seat mass, ``None`` when drawn): episode means of the score metrics and the return,
    the episode count and whether any episode failed (ended early: an end-stop contact on the truck
    tasks, a non-physical state on any task). ``episodes``: also each score metric's episode values
    in seed order (``"episodes"``), which pair a policy's episodes with the anchors' for
    :func:`score_replicates`."""
    groups: dict[Any, list[Mapping[str, Any]]] = {}
    for r in records:
        groups.setdefault(cell_key(r), []).append(r)
    out = {}
    for key, recs in groups.items():
        recs = sorted(recs, key=lambda r: r.get("seed", 0))
        values = {k: np.array([np.nan if r["metrics"].get(k) is None else r["metrics"][k] for r in recs], dtype=float)
                  for k in SCORE_METRICS}
        failed = any(bool(r.get("terminated")) for r in recs)
        ret = [r.get("return") for r in recs]
        out[key] = {"metrics": {k: float(v.mean()) for k, v in values.items()}, "n": len(recs), "failed": failed,
                    "return": float(np.mean(ret)) if all(x is not None for x in ret) else math.nan}
        if episodes:
            out[key]["episodes"] = {k: v.tolist() for k, v in values.items()}
    return out


def score_replicates(task: str, policy: Mapping[Any, Mapping[str, Any]], reference: Mapping[Any, Mapping[str, Any]],
                     no_control: Mapping[Any, Mapping[str, Any]] | None = None, n: int = 500, seed: int = 0, *,
                     version: int = PROTOCOL_VERSION) -> np.ndarray:
    """``n`` bootstrap replicates of a run's :func:`score_cells` over its test episodes: each
    replicate draws every cell's episodes with replacement, **the same draw** for the policy and
    the anchors (their episode ``j`` is the same seed, so the ratio stays paired), and scores the
    drawn cell means. The spread is what the finite test episodes leave uncertain, the reference's
    episode noise included. Every cell needs ``"episodes"`` (``cell_means(..., episodes=True)``)."""
    rng = np.random.default_rng(seed)
    anchors = {"policy": policy, "reference": reference, "no_control": no_control}
    for which, cm in anchors.items():
        if cm is None:
            continue
        missing = [k for k, c in cm.items() if "episodes" not in c]
        if missing:
            raise ValueError(f"{task}: score_replicates needs the episodes of every cell; {which} has none for {missing}")
        unpaired = [k for k, c in cm.items() if k in policy and c["n"] != policy[k]["n"]]
        if unpaired:
            raise ValueError(f"{task}: {which}'s cells {unpaired} hold another number of episodes than the policy's")
    out = np.empty(int(n))
    for b in range(int(n)):
        draw = {key: rng.integers(0, c["n"], size=c["n"]) for key, c in policy.items()}

        def drawn(cm: Mapping[Any, Mapping[str, Any]] | None) -> dict[Any, dict[str, Any]] | None:
            if cm is None:
                return None
            return {key: {**c, "metrics": {k: float(np.mean(np.asarray(v)[draw[key]])) for k, v in c["episodes"].items()}}
                    for key, c in cm.items()}

        out[b] = score_cells(task, drawn(policy), drawn(reference), drawn(no_control), version=version)["score"]
    return out


def task_score(records: Sequence[Mapping[str, Any]] | Mapping[Any, Mapping[str, Any]],
               reference: Sequence[Mapping[str, Any]] | Mapping[Any, Mapping[str, Any]]) -> dict[str, Any]:
    """The score of a policy's protocol episodes on one task against the reference's (module docstring).

    ``records`` and ``reference``: episode records on the same task and split, or their
    :func:`cell_means`. Returns ``{"score", "log_score", "ratios": {metric: R_k}, "failed",
    "return"}``; ``score`` is 0 and ``log_score`` ``-inf`` for a failed policy.
    """
    pol = records if isinstance(records, Mapping) else cell_means(records)
    ref = reference if isinstance(reference, Mapping) else cell_means(reference)
    missing = sorted(set(pol) ^ set(ref), key=str)
    if missing:
        raise ValueError(f"policy and reference cover different cells (seat masses {missing})")
    lo, hi = -math.log(DEGRADATION_FLOOR), math.log(IMPROVEMENT_CAP)
    failed = any(c["failed"] for c in pol.values())
    clipped, logs = [], {k: [] for k in SCORE_METRICS}
    for key in pol:
        for k in SCORE_METRICS:
            p, q = pol[key]["metrics"][k], ref[key]["metrics"][k]
            if not math.isfinite(q) or q <= 0:
                raise ValueError(f"metric {k!r} of cell {key!r}: the reference needs a finite positive value, got {q!r}")
            if not math.isfinite(p):
                if failed:  # an episode that ended before the metric's window has none; the score is 0 anyway
                    logs[k].append(math.nan)
                    continue
                raise ValueError(f"metric {k!r} of cell {key!r}: the policy's value is {p!r} in episodes that ran "
                                 f"to the end")
            lr = math.inf if p <= 0 else math.log(q / p)
            logs[k].append(lr)
            clipped.append(min(max(lr, lo), hi))
    log_score = -math.inf if failed else float(np.mean(clipped))
    # R_k: inf where the policy's metric is 0 in some cell, None where a failed episode left it undefined
    ratios = {k: None if any(math.isnan(x) for x in v) else
              (float(math.exp(np.mean(v))) if all(math.isfinite(x) for x in v) else math.inf)
              for k, v in logs.items()}
    rets = [c.get("return", math.nan) for c in pol.values()]
    return {"score": math.exp(log_score), "log_score": log_score, "ratios": ratios, "failed": failed,
            "return": float(np.mean(rets))}


@functools.lru_cache(maxsize=None)
def _anchor_file(version: int) -> dict[str, Any]:
    """The shipped anchors of a protocol version, read once per process."""
    return json.loads(anchors_path(version).read_text(encoding="utf-8"))["tasks"]


def _anchor(task: str, which: str, version: int) -> dict[float | None, dict[str, float]]:
    data = _anchor_file(_version(version))[task_name(task)][which]
    return {None if key == "null" else float(key): dict(cell["metrics"]) for key, cell in data.items()}


def reference_metrics(task: str, version: int = PROTOCOL_VERSION) -> dict[float | None, dict[str, float]]:
    """The reference's (``smc_qft``'s) episode means of the target metrics on ``task``'s test cells,
    ``{cell key: {metric: value}}``, as a protocol version's shipped file holds them (written by
    ``python -m train.protocol anchors``; a test recomputes them)."""
    return _anchor(task, "reference", version)


def no_control_metrics(task: str, version: int = PROTOCOL_VERSION) -> dict[float | None, dict[str, float]]:
    """The same for :data:`NO_CONTROL` (``passive``: the actuator does nothing), the lower anchor of
    the v2 score."""
    return _anchor(task, "no_control", version)


# --------------------------------------------------------------------------- the score of version 2
#: The policy that anchors the v2 score at 0: no control (the passive seat).
NO_CONTROL = "passive"
#: How far one metric of one cell can lift the v2 score: a gain ``l = ln(ref/pol)`` counts as
#: ``GAIN_SCALE·tanh(l/GAIN_SCALE)``, never more than ``ln 2`` (a 2× gain), while the worst loss counts in full.
GAIN_SCALE = math.log(2.0)
#: A cell's peak force is left out of the v2 score where the reference's reaches this fraction of
#: the actuator's force limit: there it measures the limit, not the controller.
SATURATION = 0.99


def force_limit(task: str) -> float:
    """The largest force the task's actuator can exert, N: on the truck tasks the relief pressure times
    the piston area (``seat_env.params.HydraulicParams``), on PaperSeat the ideal actuator's
    ``max_force`` (``TaskConfig``)."""
    from .envs.config import TASK_DEFAULTS, TaskConfig
    from .params import ModelParams

    name = task_name(task)
    if TASK_DEFAULTS[name].get("model", TaskConfig.model) == "seat_only":
        return float(TASK_DEFAULTS[name].get("max_force", TaskConfig.max_force))
    h = ModelParams().hydraulic
    return h.relief_pressure * h.piston_area


def _goodness(pol: Mapping[Any, Mapping[str, float]], ref: Mapping[Any, Mapping[str, float]],
              limit: float) -> tuple[float, dict[str, list[float]], list[tuple[Any, str]]]:
    """``G = min_ck l_ck + mean_ck GAIN_SCALE·tanh(l_ck/GAIN_SCALE)`` over the cells and metrics that
    count, the log ratios ``l_ck = ln(ref/pol)`` per metric, and the (cell, metric) pairs left out."""
    logs: dict[str, list[float]] = {k: [] for k in SCORE_METRICS}
    counted, left_out = [], []
    for key in ref:
        for k in SCORE_METRICS:
            p, q = pol[key][k], ref[key][k]
            lr = math.inf if p <= 0 else math.log(q / p) if q > 0 else -math.inf
            logs[k].append(lr)
            if k == "peak_force" and q >= SATURATION * limit:
                left_out.append((key, k))
                continue
            counted.append(lr)
    worst = min(counted)
    soft = [GAIN_SCALE * math.tanh(x / GAIN_SCALE) if math.isfinite(x) else math.copysign(GAIN_SCALE, x)
            for x in counted]
    return worst + math.fsum(soft) / len(soft), logs, left_out


def task_score_v2(task: str, policy: Mapping[Any, Mapping[str, float]], *, failed: bool = False,
                  reference: Mapping[Any, Mapping[str, float]] | None = None,
                  no_control: Mapping[Any, Mapping[str, float]] | None = None,
                  version: int = PROTOCOL_VERSION) -> dict[str, Any]:
    """The v2 score of a policy's cell means (``{cell key: {metric: value}}``) on ``task``:

        G(x) = min_ck l_ck + mean_ck s·tanh(l_ck / s),  l_ck = ln(ref_ck / x_ck),  s = ln 2,
        S = 1 − G(x) / G(no control),

    over the cells ``c`` and target metrics ``k``, the peak force left out of a cell where the
    reference's reaches :data:`SATURATION` of the actuator's limit. ``S`` is 1 for the reference
    (``G = 0``) and 0 for :data:`NO_CONTROL`; below 0 a policy is worse than no control. A run
    that fails (an episode ended early) scores at most 0: ``min(S, 0)``, or 0 where its metrics are
    undefined.
    Its properties (``docs/protocol.md``, each a test): a loss of 2× or more on any metric of any
    cell scores below 1 whatever the gains (the gains add at most ``ln 2``, the worst loss counts
    in full); a policy as good everywhere and better somewhere scores above 1; ``G`` grows strictly
    with every metric's gain (no cap ties two policies, one better than the other everywhere). The
    per-metric ratios ``R_k = exp(mean_c l_ck)`` come beside it. ``reference`` and ``no_control``
    default to the shipped test-cell anchors of protocol ``version`` (1 to re-score v1 results)."""
    ref = reference if reference is not None else reference_metrics(task, version)
    none = no_control if no_control is not None else no_control_metrics(task, version)
    missing = sorted((set(ref) | set(none)) ^ set(policy), key=str)
    if missing:
        raise ValueError(f"{task_name(task)}: policy and anchors cover different cells (seat masses {missing})")
    defined = all(v is not None and math.isfinite(v) for m in policy.values() for v in (m[k] for k in SCORE_METRICS))
    if failed and not defined:  # an episode that ended before the metrics' window: nothing to rank but the failure
        return {"score": 0.0, "goodness": None, "ratios": {k: None for k in SCORE_METRICS}, "failed": True,
                "left_out": []}
    limit = force_limit(task)
    g, logs, left_out = _goodness(policy, ref, limit)
    g_none = _goodness(none, ref, limit)[0]
    if not g_none < 0:
        raise ValueError(f"{task_name(task)}: the no-control anchor must score below the reference (G = {g_none})")
    ratios = {k: math.exp(math.fsum(v) / len(v)) if all(math.isfinite(x) for x in v) else
              (math.inf if any(x == math.inf for x in v) else 0.0) for k, v in logs.items()}
    score = 1.0 - g / g_none
    return {"score": min(score, 0.0) if failed else score, "goodness": g, "ratios": ratios, "failed": bool(failed),
            "left_out": [{"cell": c, "metric": k} for c, k in left_out]}


def rank_key(result: Mapping[str, Any]) -> tuple[bool, float]:
    """How a choice ranks scored runs (a tuning search's trials and its defaults, ``train.select``'s
    training seeds): every finished run above every failed one, then by ``score``. The score alone
    would rank a failure above a finished run worse than no control: a failed run scores at most
    0 (exactly 0 where its metrics are undefined), a finished one can score below 0."""
    return (not bool(result["failed"]), float(result["score"]))


def score_cells(task: str, policy: Sequence[Mapping[str, Any]] | Mapping[Any, Mapping[str, Any]],
                reference: Sequence[Mapping[str, Any]] | Mapping[Any, Mapping[str, Any]],
                no_control: Sequence[Mapping[str, Any]] | Mapping[Any, Mapping[str, Any]] | None = None, *,
                version: int = PROTOCOL_VERSION) -> dict[str, Any]:
    """The score of a policy's protocol episodes on one task, against the anchors' episodes on the
    same cells (each given as episode records or their :func:`cell_means`), under a protocol
    version: :func:`task_score` against ``reference`` (version 1) or :func:`task_score_v2` between
    ``no_control`` and ``reference`` (version 2, which needs both). What ``sweep``, ``select`` and
    the reward check score a run with. Returns the score's dict with the run's mean ``return``."""
    version = _version(version)
    pol = policy if isinstance(policy, Mapping) else cell_means(policy)
    ref = reference if isinstance(reference, Mapping) else cell_means(reference)
    if version == 1:
        return task_score(pol, ref)
    if no_control is None:
        raise ValueError(f"{task_name(task)}: the protocol {version} score needs the no-control anchor "
                         f"({NO_CONTROL}'s cells) beside the reference's")
    none = no_control if isinstance(no_control, Mapping) else cell_means(no_control)

    def metrics(cm: Mapping[Any, Mapping[str, Any]]) -> dict[Any, dict[str, float]]:
        return {key: dict(c["metrics"]) for key, c in cm.items()}

    out = task_score_v2(task, metrics(pol), failed=any(c["failed"] for c in pol.values()), reference=metrics(ref),
                        no_control=metrics(none), version=version)
    out["return"] = float(np.mean([c.get("return", math.nan) for c in pol.values()]))
    return out


def score(task: str, policy_metrics: Mapping[Any, Mapping[str, float]], *, failed: bool = False,
          split: str = "test", version: int = PROTOCOL_VERSION) -> dict[str, Any]:
    """The protocol score of metrics a user computed on ``task``'s test cells (D4RL's
    ``get_normalized_score``): ``policy_metrics`` maps each cell's key (its seat mass in kg, ``None``
    for TruckSeatRandom's drawn-mass cell) to the episode means of :data:`SCORE_METRICS`; ``failed``
    says whether any episode ended early. Returns the score's dict (:func:`task_score_v2`'s under
    protocol 2, :func:`task_score`'s under 1), the per-metric ratios beside the score. An unknown
    task, a cell of another split, a missing cell or metric, an unknown version is refused with a
    ``ValueError`` that names it."""
    version = _version(version)
    name = task_name(task)
    if split != "test":
        seeds(split)  # names an unknown split
        raise ValueError(f"split {split!r}: the shipped reference covers the test cells only")
    want = {cell_key(c) for c in cells(name, "test", version)}
    got = {None if k is None else float(k) for k in policy_metrics}
    other = sorted(got - want, key=str)
    if other:
        where = [s for s in SPLITS if other[0] in {cell_key(c) for c in cells(name, s, version)}]
        raise ValueError(f"{name}: cell(s) {other} are not test cells ({want})"
                         + (f"; {other[0]} is a {where[0]} cell" if where else ""))
    lacking = sorted(want - got, key=str)
    if lacking:
        raise ValueError(f"{name}: policy_metrics lacks the test cell(s) {lacking}")
    pol = {}
    for key, metrics in policy_metrics.items():
        absent = [k for k in SCORE_METRICS if k not in metrics]
        if absent:
            raise ValueError(f"{name}, cell {key!r}: missing metric(s) {absent}; the score needs {list(SCORE_METRICS)}")
        pol[None if key is None else float(key)] = {"metrics": {k: float(metrics[k]) for k in SCORE_METRICS},
                                                    "failed": bool(failed)}

    def anchor(which) -> dict[Any, dict[str, Any]]:
        return {key: {"metrics": m, "failed": False} for key, m in which(name, version).items()}

    out = score_cells(name, pol, anchor(reference_metrics), anchor(no_control_metrics), version=version)
    del out["return"]
    return out


def protocol_version_of(line: Mapping[str, Any]) -> int:
    """The protocol version a result line was written under (lines before the field: version 1)."""
    return int(line.get("protocol_version", 1))
