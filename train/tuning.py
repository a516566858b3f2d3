"""``python -m train.tuning``: tune a reference controller or a learner on the validation split.

A benchmark that tunes its learners must tune its references too, with the same budget: each
method has a declared search space (:data:`SEARCH_SPACES` for the references, log-uniform
ranges around the chapter's values; :data:`LEARNER_SPACES` for the learners) and the same
number of trials (:data:`TUNING_TRIALS`) of the same search (:data:`TUNING_SEARCH`: Optuna's TPE
through Ray Tune, RL Baselines3 Zoo's default) on the protocol's **validation** cells only (the
test split is never an objective: :func:`tune_policy` refuses it). The objective of a trial is
the protocol's score (``seat_env.benchmark.score_cells``) of the method with the trial's
parameters against the anchors evaluated on the same validation episodes, so the untuned
reference scores exactly 1; a learner's trial trains it first (:func:`learner_validation_score`).

    python -m train.tuning --policy smc_qft --tasks TruckSeat --trials 24 --out runs/tuning
    python -m train.tuning --out runs/tuning --ship      # into the shipped files

writes ``OUT/tuned.json`` (``{task: {policy: {"config", "validation_score", "trials", "space",
"rows", ...}}}``), merging into what is there, one task at a time, atomically; run again, it
keeps the tasks already tuned with the same budget, space and search and tunes the rest
(resume), replaying a learner's finished trials from ``OUT/trial_results.jsonl``
(:data:`TRIAL_RESULTS`): those two small files carry a tuning to another machine. ``--ship``
copies a reference's entries into the file the ``<name>_tuned`` references read
(``baselines.make("smc_qft_tuned", env)``) and a learner's into :data:`LEARNERS_TUNED_PATH`,
which a sweep entry's ``tuned:`` names.
"""

from __future__ import annotations

import argparse
import inspect
import json
import math
import os
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

from seat_env import benchmark
from seat_env.benchmark import rank_key
from seat_env.wrappers import PRESSURE_BANDWIDTH

from . import protocol
from .overrides import lookup
from .training import RUN_EXPERIENCE, source_revision

__all__ = ["SEARCH_SPACES", "PLANT_EDGES", "TRIAL_COST", "TRIAL_FACTS", "EDGE_FRACTION", "at_edge", "LEARNER_SPACES", "ACTION_INTERFACES", "LEARNER_TIER", "TUNING_SEED", "learner_validation_score", "TRIAL_RESULTS", "recorded_trials", "TUNING_TRIALS", "TUNING_SPLIT", "TUNING_SEARCH", "TPE_STARTUP_TRIALS", "TUNING_RANKING", "search_objective", "ranked_alike", "TUNED", "LEARNERS_TUNED_PATH", "check_space", "recorded_space", "load_space", "done_entries", "compare_spaces", "validation_score",
           "tune_policy", "ship", "main"]

#: Log-uniform ``(low, high)`` ranges of each method's constructor options: each spans the
#: chapter's value (``smc_qft``: λ 20 1/s, η 0.1 m/s², α 2 = 0.2 of its limit λ/β_d², searched as
#: that fraction so that no trial leaves the stable range; ``smc_sat``: φ 0.1 m/s; skyhook 2 Hz,
#: ζ 1; ``baselines``) by a factor of four or more either way (α's fraction to 0.95 of its
#: limit). Where a search chose a value at the edge of its range (:func:`at_edge`), the range was
#: widened and the method searched again: λ (both SMC laws) and skyhook's frequency up to the
#: bandwidth of the force loop they command, α's fraction from 0.8 to 0.95, η from 0.5 to
#: 2 m/s² (``smc_sat``: 200 m/s², its boundary layer divides it), skyhook's ζ from 3 to 12
#: (docs/protocol.md). Skyhook's frequency stays from 0.5 Hz, though TruckSeatRoad's choice sits
#: there: widened to 0.1 Hz (ζ to 60), its 24 trials scored lower on every truck task.
SEARCH_SPACES: dict[str, dict[str, tuple[float, float]]] = {
    "smc_qft": {"lam": (5.0, PRESSURE_BANDWIDTH), "eta": (0.02, 2.0), "alpha_fraction": (0.02, 0.95)},
    "smc_sat": {"lam": (5.0, PRESSURE_BANDWIDTH), "eta": (0.02, 200.0), "boundary_layer": (0.01, 1.0)},
    "skyhook": {"natural_frequency_hz": (0.5, PRESSURE_BANDWIDTH / (2 * math.pi)), "damping_ratio": (0.2, 12.0)},
}
#: Ends a search may sit on, set by the plant rather than by the range: α's fraction of its
#: stability limit stops short of 1 by design; neither a sliding surface (λ, 1/s) nor a
#: skyhook-PD loop can close faster than the nominal force loop it commands (ω_p =
#: ``seat_env.wrappers.PRESSURE_BANDWIDTH`` = 300 rad/s, 47.7 Hz): a cascade's outer loop is
#: slower than its inner one; and ``smc_sat``'s reaching gain η tops its range (200 m/s²) above
#: the actuator's authority at the lightest seat (the truck's A·P_s / m_min = 3.46 kN / 50 kg =
#: 69 m/s², PaperSeat's 3 kN / 50 kg = 60 m/s²), where the command saturates outside the boundary
#: layer, so η acts only through η/φ, which the layer's range reaches at a smaller η (halving
#: both leaves the episodes' metrics as they were: tests/test_tuning.py).
PLANT_EDGES = {("smc_qft", "alpha_fraction"): "high", ("smc_qft", "lam"): "high", ("smc_sat", "lam"): "high",
               ("smc_sat", "eta"): "high", ("skyhook", "natural_frequency_hz"): "high"}
#: A chosen value within this fraction of its log-uniform range from an edge is at the edge.
EDGE_FRACTION = 0.05
#: The learners' spaces: dotted training-config keys (``docs/training.md``) -> a log-uniform
#: ``(low, high)`` or a list of choices, around each shipped config's values (RL Zoo's, with the
#: seat's edits: ``train/configs``). The decision interval (``decimation``, control periods per
#: decision) is a declared hyperparameter of every learner, searched the same way for each.
LEARNER_SPACES: dict[str, dict[str, Any]] = {
    "ppo": {"algo_kwargs.learning_rate": (1e-5, 3e-3), "algo_kwargs.gamma": [0.98, 0.99, 0.995, 0.999, 0.9995],
            "decimation": [1, 2, 5, 10, 20], "policy_kwargs.log_std_init": [-4.0, -3.0, -2.0, -1.0]},
    "sac": {"algo_kwargs.learning_rate": (1e-5, 3e-3), "algo_kwargs.gamma": [0.95, 0.98, 0.99, 0.995, 0.999, 0.9995, 0.9998],
            "decimation": [1, 2, 5, 10, 20], "algo_kwargs.tau": (0.001, 0.05)},
    "td3": {"algo_kwargs.learning_rate": (1e-5, 3e-3), "algo_kwargs.gamma": [0.95, 0.98, 0.99, 0.995, 0.999, 0.9995, 0.9998],
            "decimation": [1, 2, 5, 10, 20], "algo_kwargs.tau": (0.001, 0.05)},
}
# SAC's rounds (docs/results/tuning/sbx_sac_r1, sbx_sac_r2: kept to compare): its first search (discount up
# to 0.995) chose 0.995 on PaperSeat, hence the discount up to PPO's 0.9995; the second chose 0.9995 on
# PaperSeat and TruckSeat and, on TruckSeat, a learning rate at 1e-4, hence the discount up to 0.9998 and
# the learning rate down to PPO's 1e-5, kept by the range rule. TD3 searches SAC's space.
# SBX's SAC and TD3 take SB3's arguments with SB3's defaults (train/configs/sbx_*): the same spaces
LEARNER_SPACES.update({f"sbx_{name}": LEARNER_SPACES[name] for name in ("sac", "td3")})
# A residual learner on smc_qft (its config: train/configs/ppo_residual_*, or its algorithm's with the
# residual on): its algorithm's space, the correction's size (a fraction of the valve range around
# the default 0.2) and the two choices protocol 1's residual rounds turned on, which were scored on
# test and so are searched here rather than assumed: a zero-initialised actor (the agent starts at
# smc_qft) and the baseline's command observed
LEARNER_SPACES.update({f"{name}_residual": {**LEARNER_SPACES[name], "residual.scale": (0.02, 0.8),
                                            "zero_init": [False, True], "residual.obs_baseline_action": [False, True]}
                       for name in ("ppo", "sbx_sac")})
#: The action interfaces on offer to a from-scratch learner, searched as a choice of each: its
#: task's own spool command, or the force command the references give (training config
#: ``interface.type: force``: ``baselines/force_loop.py``'s nominal inner loop turning it into a
#: spool command every 1 ms within the held decision). A residual corrects its baseline's spool
#: command, so it has no such choice.
ACTION_INTERFACES = ["native", "force"]
for _name in ("ppo", "sac", "td3", "sbx_sac", "sbx_td3"):
    LEARNER_SPACES[_name] = {**LEARNER_SPACES[_name], "interface.type": ACTION_INTERFACES}
#: The budget of every learner's tuning trial (``seat_env.benchmark.BUDGETS``: simulated seconds).
LEARNER_TIER = "short"
#: The training seed of every tuning trial (the protocol's results train on seeds 0-9 afresh).
TUNING_SEED = 0
#: Trials per (method, task): the same tuning budget for every method.
TUNING_TRIALS = 24
#: The only split a tuning objective may see.
TUNING_SPLIT = "validation"
#: The search of every method: Optuna's tree-structured Parzen estimator through Ray Tune's
#: ``OptunaSearch``, as RL Baselines3 Zoo tunes (its default sampler: ``TPESampler(n_startup_trials=10,
#: multivariate=True)``, rl_zoo3/exp_manager.py): the first 10 trials random, the rest drawn
#: where the earlier ones scored well.
TUNING_SEARCH = "tpe"
TPE_STARTUP_TRIALS = 10
#: How the search and the choice rank trials (``seat_env.benchmark.rank_key``): every finished
#: trial above every failed one, then by validation score. The search maximises
#: :func:`search_objective`, which is that order.
TUNING_RANKING = "finished first, then score"
#: The file ``OUT/tuned.json``.
TUNED = "tuned.json"
#: The shipped learners' choices (``--ship``; the format of ``baselines/data/tuned.json``): a
#: sweep entry ``tuned: train/configs/tuned_learners.json`` trains each task's.
LEARNERS_TUNED_PATH = Path(__file__).resolve().parent / "configs" / "tuned_learners.json"


def at_edge(policy: str, key: str, value: Any, space: Mapping[str, Any] | None = None) -> str | None:
    """``"low"`` or ``"high"`` where ``value`` lies within :data:`EDGE_FRACTION` of that end of
    ``policy``'s log-uniform range for ``key`` (its declared space, or ``space``; a range is a
    tuple), or is the first or last of an ordered list of numbers (a discount, a decision
    interval): a choice the range may have cut short. ``None`` otherwise, for a list of
    unordered choices (yes/no) and for a declared :data:`PLANT_EDGES` end."""
    spec = (space if space is not None else {**SEARCH_SPACES, **LEARNER_SPACES}[policy])[key]
    if isinstance(spec, tuple):
        lo, hi = (float(x) for x in spec)
        pos = math.log(float(value) / lo) / math.log(hi / lo)
        edge = "low" if pos < EDGE_FRACTION else "high" if pos > 1.0 - EDGE_FRACTION else None
    elif all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in spec) and list(spec) == sorted(spec):
        edge = "low" if value == spec[0] else "high" if value == spec[-1] else None
    else:
        return None
    return None if PLANT_EDGES.get((policy, key)) == edge else edge


def _options(policy: str) -> set[str]:
    """The keyword options a baseline's constructor (and its bases') takes."""
    import baselines

    names: set[str] = set()
    for cls in type(baselines.make(policy)).__mro__:
        init = cls.__dict__.get("__init__")
        if init is not None:
            names |= {p.name for p in inspect.signature(init).parameters.values()
                      if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and p.name != "self"}
    return names


_MISSING = object()


def _learner_keys_ok(policy: str, space: Mapping[str, Any], task: str = "TruckSeat") -> None:
    """Every key of a learner's space is a key of its training config (or an argument of its SB3
    algorithm), and each end of a range and each choice passes the training config's checks
    (``ValueError`` naming the key otherwise)."""
    from .sweep import _training_config
    from .training import _algo_class, _run_config

    algo, cfg, overrides = _training_config({"name": policy}, task, {})
    env_id = protocol.task_id(task)
    merged = _run_config(algo, env_id, cfg, TUNING_SEED, None, overrides)[3]
    algo_args = set(inspect.signature(_algo_class(algo).__init__).parameters)
    for key, spec in space.items():
        head, _, arg = key.partition(".")
        if lookup(merged, key, _MISSING) is _MISSING and not (head == "algo_kwargs" and arg in algo_args):  # an SB3 default counts
            raise ValueError(f"search space of {policy!r}: {key!r} is not a key of its training config")
        for value in (spec if isinstance(spec, list) else list(spec)):
            try:
                _run_config(algo, env_id, cfg, TUNING_SEED, None, {**overrides, key: value})
            except (ValueError, TypeError) as exc:
                raise ValueError(f"search space of {policy!r}: {key} = {value!r}: {exc}") from None


def check_space(policy: str, space: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``policy``'s search space (default :data:`SEARCH_SPACES`, or :data:`LEARNER_SPACES` for a
    learner), checked before any trial starts: a method without one, a key its constructor (or
    training config) does not take, a range that is not ``0 < low < high`` or an empty choice is
    refused with a ``ValueError`` naming it."""
    learner = policy in LEARNER_SPACES
    if space is None:
        spaces = LEARNER_SPACES if learner else SEARCH_SPACES
        if policy not in spaces:
            raise ValueError(f"no search space for {policy!r}; spaces: {sorted(SEARCH_SPACES) + sorted(LEARNER_SPACES)}")
        space = spaces[policy]
    for key, rng in space.items():
        if isinstance(rng, list):
            if not rng:
                raise ValueError(f"search space of {policy!r}: {key} has no choices")
            continue
        lo, hi = rng
        if not 0.0 < lo < hi:
            raise ValueError(f"search space of {policy!r}: {key} range must be 0 < low < high, got {rng!r}")
    if learner:
        _learner_keys_ok(policy, space)
    else:
        unknown = sorted(set(space) - _options(policy))
        if unknown:
            raise ValueError(f"search space of {policy!r}: {unknown} are not options of its constructor "
                             f"(options: {sorted(_options(policy))})")
    return {k: list(v) if isinstance(v, list) else (float(v[0]), float(v[1])) for k, v in space.items()}


def recorded_space(space: Mapping[str, Any]) -> dict[str, list]:
    """A search space as ``tuned.json`` records it (a range's two ends and a list of choices, each
    a JSON list), to compare an entry's space with a declared one."""
    return {k: list(v) for k, v in space.items()}


def load_space(path: str | Path) -> dict[str, Any]:
    """A search space from a YAML (or JSON) file: each key a ``{low: a, high: b}`` log-uniform
    range or a list of choices, as :func:`check_space` then takes them (``ValueError`` naming the
    file and key otherwise)."""
    import yaml

    try:
        raw = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"--space {path}: {exc}") from None
    if not isinstance(raw, Mapping) or not raw:
        raise ValueError(f"--space {path}: expected a mapping of keys to ranges or choices, got {raw!r}")
    space: dict[str, Any] = {}
    for key, spec in raw.items():
        if isinstance(spec, Mapping) and set(spec) == {"low", "high"}:
            space[str(key)] = (spec["low"], spec["high"])
        elif isinstance(spec, list):
            space[str(key)] = spec
        else:
            raise ValueError(f"--space {path}: {key} must be {{low: a, high: b}} (log-uniform) or a list of "
                             f"choices, got {spec!r}")
    return space


def _searcher(seed: int, num_cpus: int | None = None) -> Any:
    """Ray Tune's search algorithm of :data:`TUNING_SEARCH` (seeded), asked for a trial only while
    fewer than ``num_cpus`` run (default: every core): each draw sees every result before it, so
    one trial at a time (``num_cpus`` 1) draws the same trials whenever it runs, a replay too."""
    import optuna
    from ray.tune.search import ConcurrencyLimiter
    from ray.tune.search.optuna import OptunaSearch

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    search = OptunaSearch(sampler=optuna.samplers.TPESampler(n_startup_trials=TPE_STARTUP_TRIALS, multivariate=True,
                                                             seed=seed))
    return ConcurrencyLimiter(search, max_concurrent=max(int(num_cpus or os.cpu_count() or 1), 1))


def _sampler(spec: Any) -> Any:
    from ray import tune

    return tune.choice(spec) if isinstance(spec, list) else tune.loguniform(*spec)


def validation_score(policy: str, task: str, config: Mapping[str, Any], anchors: tuple[Any, Any],
                     env_kwargs: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The protocol score of ``policy`` with ``config`` on ``task``'s validation cells, against
    ``anchors`` (``(reference cells, no-control cells)``, ``train.sweep.anchors_of``) evaluated on
    the same episodes."""
    recs = protocol.evaluate_task(task, policy, TUNING_SPLIT, policy_kwargs=dict(config), env_kwargs=env_kwargs)
    return protocol.score_cells(task, recs, *anchors)


def learner_validation_score(policy: str, task: str, config: Mapping[str, Any], anchors: tuple[Any, Any],
                             out: str | Path, env_kwargs: Mapping[str, Any] | None = None,
                             train_set: Mapping[str, Any] | None = None,
                             budget_seconds: float | None = None, source: str | None = None) -> dict[str, Any]:
    """Train learner ``policy`` (a sweep's learning name: ``ppo``, ``sac_residual``, …) with
    ``config`` over its shipped config for :data:`LEARNER_TIER`'s simulated seconds (or
    ``budget_seconds``) at :data:`TUNING_SEED`, in ``OUT/trials/<task>/<policy>/<digest>`` (a rerun
    resumes it), and score its best model on ``task``'s validation cells against ``anchors``: the
    score's keys and what the trial cost (:data:`TRIAL_COST`), recorded in ``OUT``'s
    :data:`TRIAL_RESULTS` (a trial recorded there is not run again) with ``source``, the commit of
    the code that runs it (default: the checkout's when the trial starts). ``train_set``: fixed
    overrides under the trial's (smoke runs: short episodes, few envs)."""
    from .choices import config_hash
    from .sweep import _training_config, protocol_run
    from .training import prune_finished, run_record, train

    seconds = benchmark.budget_seconds(LEARNER_TIER) if budget_seconds is None else float(budget_seconds)
    algo, cfg, overrides = _training_config({"name": policy}, task, {**dict(train_set or {}), **dict(config)})
    _, overrides = protocol_run(algo, task, cfg, overrides, seconds)  # evaluated as every protocol run is
    digest = config_hash(overrides)
    run_dir = Path(out) / "trials" / task / policy / digest  # one configuration, one run
    key = {"task": task, "policy": policy, "digest": digest, "budget_seconds": seconds,
           "protocol_version": protocol.PROTOCOL_VERSION, "env_kwargs": dict(env_kwargs or {})}
    done = recorded_trials(out).get(_trial_key(key))
    if done is not None:  # scored before, on this or another machine: not trained again
        return done
    source = source_revision() if source is None else source
    best = train(algo, protocol.task_id(task), cfg, seed=TUNING_SEED, simulated_seconds=seconds, out_dir=run_dir,
                 overrides=overrides, progress=False, verbose=0)
    prune_finished(run_dir, keep_checkpoints=False)  # a trial is never trained further
    recs = protocol.evaluate_task(task, f"sb3:{best}", TUNING_SPLIT, algo=algo.upper(), policy_name=str(run_dir),
                                  env_kwargs=env_kwargs)
    result = {**protocol.score_cells(task, recs, *anchors), **_facts(run_record(best)), "source": source}
    _record_trial(out, key, overrides, result)
    return result


#: ``OUT/trial_results.jsonl``: every finished learner trial's score and cost, a JSON line each,
#: keyed by task, method, its overrides' digest, budget, protocol version and episodes. A rerun
#: replays a recorded trial from it instead of training again (the seeded search, shown the same
#: results, draws the same trials), so this small file and ``OUT/tuned.json`` are all a tuning needs
#: to resume on another machine: the trained models under ``OUT/trials`` are not.
TRIAL_RESULTS = "trial_results.jsonl"


def _trial_key(key: Mapping[str, Any]) -> str:
    return json.dumps(key, sort_keys=True, default=float)


def recorded_trials(out: str | Path) -> dict[str, dict[str, Any]]:
    """The results of :data:`TRIAL_RESULTS` in ``out`` by their key (the last of a key's lines;
    a line left unfinished by a crash is skipped: its trial runs again)."""
    path = Path(out) / TRIAL_RESULTS
    found: dict[str, dict[str, Any]] = {}
    for line in path.read_text(encoding="utf-8").splitlines() if path.is_file() else ():
        try:
            row = json.loads(line)
            found[_trial_key(row["key"])] = row["result"]
        except (ValueError, KeyError, TypeError):
            continue
    return found


def _record_trial(out: str | Path, key: Mapping[str, Any], overrides: Mapping[str, Any],
                  result: Mapping[str, Any]) -> None:
    """Append one trial's line to ``OUT/trial_results.jsonl`` (one write, under the file's lock)."""
    from .atomic import locked

    path = Path(out) / TRIAL_RESULTS
    row = {"key": dict(key), "overrides": dict(overrides), "result": json.loads(json.dumps(result, default=_plain))}
    with locked(path.with_name(f".{TRIAL_RESULTS}.lock")):
        with open(path, "a+", encoding="utf-8") as fh:
            cut = fh.tell() > 0 and (fh.seek(fh.tell() - 1), fh.read(1))[1] != "\n"  # a crash's unfinished line
            fh.write(("\n" if cut else "") + json.dumps(row, sort_keys=True) + "\n")
            fh.flush()
            os.fsync(fh.fileno())


def _plain(value: Any) -> Any:
    """A numpy scalar as the Python number (or bool) it holds, for JSON."""
    return value.item() if hasattr(value, "item") else float(value)


def search_objective(result: Mapping[str, Any]) -> float:
    """What the search maximises for a trial's result: its validation score, or ``-inf`` if it
    failed (an episode ended early), so that TPE ranks trials as :data:`TUNING_RANKING` does
    (it uses only their order): a failure scores at most 0, which a finished run worse than no
    control would otherwise rank below."""
    return -math.inf if result["failed"] else float(result["score"])


def ranked_alike(entry: Mapping[str, Any]) -> bool:
    """Whether ``entry`` (a ``tuned.json`` entry) was searched and chosen as :data:`TUNING_RANKING`
    ranks: it says so, or, searched on the score alone before, every trial and its defaults
    finished, or some finished and every failed one scored below every finished one (TPE then
    saw the same order of trials, so drew the same, and the choice is the same). An entry of
    failures alone is searched again: the old search told them apart by score, the new one does not."""
    if entry.get("ranking") == TUNING_RANKING:
        return True
    if "ranking" in entry:
        return False
    cands = [*entry.get("rows", ()), *([entry["default"]] if "default" in entry else [])]
    failed = [c["score"] for c in cands if c["failed"]]
    finished = [c["score"] for c in cands if not c["failed"]]
    return not failed or (bool(finished) and max(failed) < min(finished))


def _finished(out: str | Path | None, task: str, policy: str, trials: int,
              space: Mapping[str, tuple[float, float]]) -> dict[str, Any] | None:
    """The entry of ``OUT/tuned.json`` for (task, policy) if it was tuned with this budget, space
    and protocol version: a rerun of an interrupted tuning resumes at the first task not done."""
    path = None if out is None else Path(out) / TUNED
    if path is None or not path.is_file():
        return None
    entry = json.loads(path.read_text(encoding="utf-8")).get(task, {}).get(policy)
    same = (entry is not None and entry.get("trials") == trials and entry.get("protocol_version") == protocol.PROTOCOL_VERSION
            and entry.get("space") == recorded_space(space) and entry.get("search") == TUNING_SEARCH
            and ranked_alike(entry))
    return entry if same else None


def tune_policy(policy: str, task: str, trials: int = TUNING_TRIALS, *, split: str = TUNING_SPLIT, seed: int = 0,
                space: Mapping[str, Any] | None = None, num_cpus: int | None = None,
                env_kwargs: Mapping[str, Any] | None = None, out: str | Path | None = None,
                progress: bool = True, train_set: Mapping[str, Any] | None = None,
                budget_seconds: float | None = None) -> dict[str, Any]:
    """:data:`TUNING_SEARCH` over ``policy``'s space on ``task``'s validation cells with Ray Tune; returns
    ``{"config", "validation_score", "trials", "space", "rows", "default", "chosen"}`` (and merges
    it into ``OUT/tuned.json``): the best trial, or the method's defaults (``config`` ``{}``,
    ``chosen`` ``"default"``, the search's best kept as ``search_best``) when no trial beats them
    on validation. A reference's trial evaluates it; a learner's (:data:`LEARNER_SPACES`)
    trains it first (:func:`learner_validation_score`; ``train_set``, ``budget_seconds`` as
    there), which needs ``out``. A split other than validation, a bad space or trial count is
    refused before anything runs."""
    if split != TUNING_SPLIT:
        raise ValueError(f"split {split!r}: tuning chooses a configuration, so it may only see the "
                         f"{TUNING_SPLIT!r} split (the test split is evaluated once, after every choice)")
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ValueError(f"trials must be an int >= 1, got {trials!r}")
    name = protocol.task_name(task)
    checked = check_space(policy, space)
    learner = policy in LEARNER_SPACES
    if learner and out is None:
        raise ValueError(f"tuning learner {policy!r} trains a model per trial: give out=")
    from .sweep import anchors_of, reference_cells

    memo: dict[str, Any] = {}

    def anchors() -> tuple[Any, Any]:  # evaluated once, when first needed
        if "anchors" not in memo:
            if progress:
                print(f"[tune] {policy} on {name}: anchors on the validation cells", file=sys.stderr, flush=True)
            memo["anchors"] = anchors_of(reference_cells(name, TUNING_SPLIT, dict(env_kwargs or {})))
        return memo["anchors"]

    root = None if out is None else str(Path(out).resolve())
    # the commit of the code this tuning loaded (a later edit of the checkout does not change what runs)
    source = source_revision() if learner else None

    def objective(config: Mapping[str, Any]) -> dict[str, Any]:
        if learner:
            import torch

            torch.set_num_threads(1)
            return learner_validation_score(policy, name, config, anchors(), root, env_kwargs, train_set, budget_seconds,
                                            source)
        return validation_score(policy, name, config, anchors(), env_kwargs)

    best = _finished(out, name, policy, trials, checked)
    if best is not None:
        if progress:
            print(f"[tune] {policy} on {name}: searched already in {Path(out) / TUNED} (kept)", file=sys.stderr, flush=True)
    else:
        import ray
        from ray import tune

        anchors()  # on the driver, before the trainable (which carries them) is shipped to the workers
        started = not ray.is_initialized()
        if started:
            ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
        try:
            def trainable(config: dict) -> None:
                sc = objective(config)
                tune.report({"objective": search_objective(sc), "score": float(sc["score"]),
                             "failed": bool(sc["failed"]), **_facts(sc)})

            tuner = tune.Tuner(
                tune.with_resources(trainable, {"cpu": 1}),
                param_space={k: _sampler(v) for k, v in checked.items()},
                tune_config=tune.TuneConfig(num_samples=trials, metric="objective", mode="max",
                                            search_alg=_searcher(seed, num_cpus)),
                run_config=tune.RunConfig(verbose=0, storage_path=str(Path(out or ".").resolve() / "ray_results"),
                                          callbacks=[_progress(f"{policy} on {name}", trials)] if progress else None))
            grid = tuner.fit()
        finally:
            if started:
                ray.shutdown()
        rows = sorted(({"config": r.config, "score": r.metrics["score"], "failed": r.metrics["failed"], **_facts(r.metrics)}
                       for r in grid if r.metrics and "score" in r.metrics), key=rank_key, reverse=True)
        if not rows:
            raise RuntimeError(f"{policy} on {name}: no tuning trial reported a score")
        best = {"config": rows[0]["config"], "validation_score": rows[0]["score"], "trials": trials,
                "space": recorded_space(checked), "rows": rows, "split": TUNING_SPLIT,
                "protocol_version": protocol.PROTOCOL_VERSION, "search": TUNING_SEARCH, "search_seed": seed,
                "ranking": TUNING_RANKING}
        _store(out, name, policy, best)
    if "default" not in best:
        # the method as shipped is a candidate beside the trials: a search that finds nothing
        # better on validation keeps it (every method alike: a reference's defaults, a learner's config)
        sc = objective({})
        best["default"] = {"score": float(sc["score"]), "failed": bool(sc["failed"]), **_facts(sc)}
        search = {"config": best["config"], "validation_score": best["validation_score"]}
        if rank_key(best["default"]) >= rank_key(best["rows"][0]):
            best.update(config={}, validation_score=best["default"]["score"], chosen="default", search_best=search)
        else:
            best["chosen"] = "search"
        _store(out, name, policy, best)
    if progress:
        print(f"[tune] {policy} on {name}: validation score {best['validation_score']:.4g} with "
              f"{best['config'] or 'its defaults'} ({trials} trials; defaults {best['default']['score']:.4g})",
              file=sys.stderr, flush=True)
    return best


#: What a learner's trial cost, recorded beside its score: its run's experience and training wall
#: time (s); a reference's trial trains nothing and records none of it.
TRIAL_COST = (*RUN_EXPERIENCE, "wall_time_s")
#: What ``tuned.json``'s rows record of a learner's trial beside its score: its cost and the git
#: commit it trained on (``source``, ``train.training.source_revision``), as a sweep's lines do: a
#: tuning resumed across stops replays trials of earlier commits.
TRIAL_FACTS = (*TRIAL_COST, "source")


def _facts(result: Mapping[str, Any]) -> dict[str, Any]:
    return {k: result[k] for k in TRIAL_FACTS if k in result}


def _progress(what: str, total: int) -> Any:
    """A Ray Tune callback that prints each trial's result as it ends (a learner's trial takes
    seconds to minutes): ``[tune] WHAT: trial k/N score s (best b), t s``."""
    import time

    from ray import tune

    class Progress(tune.Callback):
        def __init__(self) -> None:
            self.done, self.best, self.t0 = 0, None, time.monotonic()

        def on_trial_result(self, iteration, trials, trial, result, **info):  # noqa: ANN001
            self.done += 1
            key = rank_key(result)
            self.best = key if self.best is None or key > self.best else self.best
            fail = " (failed)" if result["failed"] else ""
            print(f"[tune] {what}: trial {self.done}/{total} score {result['score']:.4g}{fail}, best "
                  f"{self.best[1]:.4g}{'' if self.best[0] else ' (failed)'}, {time.monotonic() - self.t0:.0f} s",
                  file=sys.stderr, flush=True)

    return Progress()


def _store(out: str | Path | None, task: str, policy: str, entry: Mapping[str, Any]) -> None:
    """Merge ``entry`` into ``OUT/tuned.json`` (atomically); nothing without ``out``."""
    if out is None:
        return
    from .atomic import atomic_write_text

    path = Path(out) / TUNED
    path.parent.mkdir(parents=True, exist_ok=True)
    have = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}
    have.setdefault(task, {})[policy] = dict(entry)
    atomic_write_text(path, json.dumps(have, indent=1, default=float) + "\n")


def _shipped(dest: Path, entries: Mapping[str, Mapping[str, Any]]) -> None:
    """Merge ``{task: {policy: entry}}`` into the shipped file ``dest`` (atomically)."""
    from .atomic import atomic_write_text

    have = json.loads(dest.read_text(encoding="utf-8")) if dest.is_file() else {}
    have.setdefault("tasks", {})
    have.update({"protocol_version": protocol.PROTOCOL_VERSION, "split": TUNING_SPLIT,
                 "note": "written by python -m train.tuning --ship; each entry the best of its trials on the "
                         "validation cells, or the method's defaults where no trial beat them (docs/protocol.md, "
                         "'Tuning')"})
    for task, per in entries.items():
        have["tasks"].setdefault(task, {}).update(per)
    dest.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(dest, json.dumps(have, indent=1, sort_keys=True, default=float) + "\n")


def done_entries(out: str | Path) -> dict[str, dict[str, dict[str, Any]]]:
    """``OUT/tuned.json``'s finished entries, ``{task: {policy: entry}}``: those whose search and
    defaults are both done (a task whose defaults are still training has no ``chosen`` yet)."""
    path = Path(out) / TUNED
    have = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}
    done = {t: {p: e for p, e in per.items() if "chosen" in e} for t, per in have.items()}
    return {t: per for t, per in done.items() if per}


def _contains(wide: Mapping[str, list], narrow: Mapping[str, list]) -> list[str]:
    """The keys of recorded space ``narrow`` that recorded space ``wide`` does not contain (the same
    keys, each range within the wider one, each list of choices a subset)."""
    def within(key: str) -> bool:
        w, n = wide.get(key), narrow[key]
        if w is None:
            return False
        # the record keeps a range as its two ends: two numbers on both sides are read as ranges
        ranges = len(w) == len(n) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (*w, *n))
        return w[0] <= n[0] and n[1] <= w[1] if ranges else set(n) <= set(w)
    return sorted(k for k in narrow if not within(k)) + sorted(set(wide) - set(narrow))


def compare_spaces(wide: str | Path, narrow: str | Path, policy: str) -> dict[str, Any]:
    """docs/protocol.md's range rule on two tunings of ``policy``: ``wide`` searched a space that
    contains ``narrow``'s (refused otherwise, naming the keys). Over the tasks both finished, each
    one's validation score (the chosen configuration's: the better of its search and its
    defaults) and their means; the wider space is kept (``keep: "wide"``) where its mean is at
    least the narrower's, since the same trials spread over a larger space may sample the good
    region more thinly. ``{"tasks": {task: {"wide", "narrow"}}, "mean": {...}, "keep", "only"}``,
    ``only`` the tasks one of them has not finished."""
    def entries(out: str | Path) -> dict[str, dict[str, Any]]:
        if not (Path(out) / TUNED).is_file():
            raise ValueError(f"{Path(out) / TUNED}: no tuning results")
        got = {t: per[policy] for t, per in done_entries(out).items() if policy in per}
        if not got:
            raise ValueError(f"{Path(out) / TUNED}: no finished tuning of {policy!r}")
        return got

    w, n = entries(wide), entries(narrow)
    for task in sorted(set(w) & set(n)):
        outside = _contains(w[task]["space"], n[task]["space"])
        if outside:
            raise ValueError(f"{policy} on {task}: {wide}'s space does not contain {narrow}'s at {outside}")
    common = [t for t in protocol.OFFICIAL_TASKS if t in w and t in n]
    if not common:
        raise ValueError(f"{wide} and {narrow} have no task of {policy!r} both finished")
    tasks = {t: {"wide": float(w[t]["validation_score"]), "narrow": float(n[t]["validation_score"])} for t in common}
    mean = {side: math.fsum(v[side] for v in tasks.values()) / len(tasks) for side in ("wide", "narrow")}
    return {"tasks": tasks, "mean": mean, "keep": "wide" if mean["wide"] >= mean["narrow"] else "narrow",
            "only": sorted(set(w) ^ set(n))}


def ship(out: str | Path, dest: str | Path | None = None, learner_dest: str | Path | None = None) -> list[Path]:
    """Copy ``OUT/tuned.json``'s entries (every task and method tuned there) into the shipped
    files, merging into what they hold: a reference's into the file the ``<name>_tuned``
    references read (``baselines.TUNED_PATH``, or ``dest``), a learner's into
    :data:`LEARNERS_TUNED_PATH` (or ``learner_dest``), which a sweep entry's ``tuned:`` names.
    An entry not tuned on the validation split of this protocol, or written by an older
    train.tuning (without its defaults' score or its search), is refused before anything is
    written. Returns the files written."""
    import baselines

    src = Path(out) / TUNED
    if not src.is_file():
        raise ValueError(f"{src}: no tuning results (run python -m train.tuning --out {out} first)")
    keys = ("config", "validation_score", "trials", "space", "rows", "default", "chosen", "split", "protocol_version",
            "search")
    refs: dict[str, dict[str, Any]] = {}
    learners: dict[str, dict[str, Any]] = {}
    for task, per in json.loads(src.read_text(encoding="utf-8")).items():
        for policy, entry in per.items():
            if entry.get("split") != TUNING_SPLIT or entry.get("protocol_version") != protocol.PROTOCOL_VERSION:
                raise ValueError(f"{src}: {policy} on {task} was not tuned on protocol "
                                 f"{protocol.PROTOCOL_VERSION}'s {TUNING_SPLIT} split")
            missing = [k for k in keys if k not in entry]
            if missing or not ranked_alike(entry):
                why = f"lacks {missing}" if missing else f"was not searched as {TUNING_RANKING!r} ranks (a failed trial " \
                                                         f"outscored a finished one)"
                raise ValueError(f"{src}: {policy} on {task} {why} (tuned by an older train.tuning: run "
                                 f"python -m train.tuning --policy {policy} --out {out} again)")
            declared = {**SEARCH_SPACES, **LEARNER_SPACES}.get(policy, {})
            if entry["space"] != recorded_space(declared):
                raise ValueError(f"{src}: {policy} on {task} was searched in another space than its declared one "
                                 f"(train.tuning's SEARCH_SPACES / LEARNER_SPACES, {dict(declared)}): a comparison "
                                 f"of ranges, not shipped")
            into = learners if policy in LEARNER_SPACES else refs
            into.setdefault(task, {})[policy] = {k: entry[k] for k in (*keys, "search_seed", "ranking") if k in entry}
    written = []
    for path, entries in ((Path(dest or baselines.TUNED_PATH), refs),
                          (Path(learner_dest or LEARNERS_TUNED_PATH), learners)):
        if entries:
            _shipped(path, entries)
            written.append(path)
    baselines._tuned.cache_clear()
    return written


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m train.tuning", description=__doc__.split("\n\n")[0])
    ap.add_argument("--policy", choices=sorted(SEARCH_SPACES) + sorted(LEARNER_SPACES),
                    help="the reference or learner to tune (omit with --ship alone)")
    ap.add_argument("--ship", action="store_true",
                    help="then copy OUT/tuned.json into the shipped files: baselines/data/tuned.json (the "
                         "<name>_tuned references), train/configs/tuned_learners.json (the learners)")
    ap.add_argument("--tasks", nargs="+", default=list(protocol.OFFICIAL_TASKS), metavar="TASK")
    ap.add_argument("--trials", type=int, default=TUNING_TRIALS)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--num-cpus", type=int, default=None)
    ap.add_argument("--space", metavar="FILE",
                    help="search this space instead of the declared one (YAML/JSON: key -> {low, high} for a "
                         "log-uniform range or a list of choices), to compare ranges; not shipped")
    ap.add_argument("--against", metavar="DIR",
                    help="compare OUT's tuning of --policy with DIR's, searched in a narrower space: docs/protocol.md's "
                         "range rule (the wider space is kept where its mean validation score is at least the other's)")
    ap.add_argument("--out", required=True, metavar="DIR")
    args = ap.parse_args(argv)
    if args.policy is None and not args.ship:
        ap.error("give --policy (and/or --ship)")
    if args.against is not None and args.policy is None:
        ap.error("--against compares two tunings of one method: give --policy")
    if args.against is not None:
        try:
            cmp = compare_spaces(args.out, args.against, args.policy)
        except ValueError as exc:
            print(f"python -m train.tuning: error: {exc}", file=sys.stderr)
            return 2
        print(f"| task | {args.out} | {args.against} |\n| --- | --- | --- |")
        for task, v in [*cmp["tasks"].items(), ("mean", cmp["mean"])]:
            print(f"| {task} | {v['wide']:.4g} | {v['narrow']:.4g} |")
        kept = args.out if cmp["keep"] == "wide" else args.against
        print(f"range rule: keep {kept}'s space" + (f" (not finished by both: {', '.join(cmp['only'])})" if cmp["only"] else ""))
        return 0
    try:
        space = None if args.space is None else load_space(args.space)
        for task in args.tasks if args.policy else ():
            tune_policy(args.policy, task, args.trials, seed=args.seed, num_cpus=args.num_cpus, out=args.out,
                        space=space)
        if args.ship:
            for path in ship(args.out):
                print(f"[tune] shipped {path}", file=sys.stderr)
    except ValueError as exc:
        print(f"python -m train.tuning: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
