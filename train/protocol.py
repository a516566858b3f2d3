"""The benchmark protocol: official tasks, budgets, seeds, episode counts, the score and its statistics.

Everything ``docs/protocol.md`` states is a constant or a function here, so the sweep
(:mod:`train.sweep`), the report (:mod:`train.report`) and the reward-alignment check use one
definition.

>>> from train.protocol import evaluate_task, task_score
>>> ref = evaluate_task("TruckSeat", "smc_qft", split="test")          # doctest: +SKIP
>>> task_score(evaluate_task("TruckSeat", "smc", split="test"), ref)   # doctest: +SKIP
{'score': 0.41, 'ratios': {...}, 'failed': False, ...}

**Score of a policy on a task** (reference :data:`REFERENCE` = ``smc_qft``). For every
evaluation cell ``c`` (a seat mass; ``TruckSeatRandom`` has one cell, its masses are drawn) and
every target metric ``k`` of :data:`SCORE_METRICS` (all "lower is better"), the ratio
``r_ck = mean_ref_ck / mean_pol_ck`` of the episode means. The score is the geometric mean

    S = exp( mean_{c,k} clip(ln r_ck, -ln DEGRADATION_FLOOR, +ln IMPROVEMENT_CAP) ),

so ``smc_qft`` scores exactly 1 and a policy ``x`` times better on every metric scores ``x``
(up to the cap). The cap keeps a policy from buying back a wrecked metric with another pushed
to zero (the passive seat has zero force and zero chattering); the floor keeps ``S > 0``.
A policy with an episode that ends early *fails* (``S = 0``), whatever its metrics: on the truck
tasks an end-stop contact (``|stroke| > stroke_limit``) ends the episode, on every task a
non-physical state does. (PaperSeat's ideal force actuator has no stroke limit, sec. 4.3.) Beside the score the per-metric ratios ``R_k = exp(mean_c ln r_ck)`` (unclipped) are
reported.

**Aggregates** over tasks and training runs follow rliable (Agarwal et al., "Deep RL at the
Edge of the Statistical Precipice", NeurIPS 2021): the interquartile mean (IQM) and the mean of
the ``runs x tasks`` score matrix, with 95 % percentile intervals of the stratified bootstrap
(runs resampled with replacement within each task); the probability of improvement
``P(X > Y)`` averaged over tasks (Mann-Whitney, ties count 1/2); the performance profile
``tau -> fraction of (run, task) scores > tau``. They run on :func:`scipy.stats.bootstrap` with one
sample per task (``paired=False`` resamples each independently: the stratified bootstrap).
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping, Sequence

import numpy as np

__all__ = ["OFFICIAL_TASKS", "TASK_IDS", "REFERENCE", "SCORE_METRICS", "IMPROVEMENT_CAP", "DEGRADATION_FLOOR",
           "SEAT_MASSES", "VALIDATION_SEAT_MASSES", "SPLIT_SEAT_MASSES", "EPISODES", "SPLITS", "SEED_BASE",
           "TRAINING_SEEDS", "BUDGETS", "N_BOOTSTRAP",
           "task_id", "cells", "seeds", "evaluate_task", "cell_means", "task_score", "iqm", "interval_estimates",
           "probability_of_improvement", "performance_profile", "spearman", "ALIGNMENT_POLICIES",
           "reward_alignment", "main"]

#: The official tasks and the version of each that the protocol scores (``docs/protocol.md``): the
#: version whose return orders the reference policies most like the score.
OFFICIAL_TASKS: dict[str, str] = {
    "PaperSeat": "SeatEnv/PaperSeat-v1",
    "TruckSeat": "SeatEnv/TruckSeat-v1",
    "TruckSeatRandom": "SeatEnv/TruckSeatRandom-v1",
    "TruckSeatRoad": "SeatEnv/TruckSeatRoad-v0",
    "TruckSeatBump": "SeatEnv/TruckSeatBump-v1",
}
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
#: Seat masses of each split's cells.
SPLIT_SEAT_MASSES: dict[str, tuple[float, ...]] = {"validation": VALIDATION_SEAT_MASSES, "test": SEAT_MASSES}
#: Episodes per cell: 1 on the deterministic tasks; on the randomised ones the number that puts the
#: 95 % CI of each target metric of smc_qft within +-5 % of its mean (measured, docs/protocol.md).
EPISODES: dict[str, int] = {"PaperSeat": 1, "TruckSeat": 1, "TruckSeatBump": 1, "TruckSeatRoad": 16,
                            "TruckSeatRandom": 160}
#: Held-out evaluation splits: episode ``j`` of a cell uses seed ``SEED_BASE[split] + j``. Disjoint from
#: training (< 5000), training-time evaluation ([5000, 10000)) and ``seat-env evaluate/compare`` (10000+).
SEED_BASE: dict[str, int] = {"validation": 100_000, "test": 200_000}
SPLITS = tuple(SEED_BASE)
#: Training seeds of every (algorithm, task) (``train.training.train(seed=...)``).
TRAINING_SEEDS = (0, 1, 2, 3, 4)
#: Training budgets in agent decisions (SB3 ``num_timesteps``), by tier.
BUDGETS: dict[str, int] = {"smoke": 2_000, "short": 50_000, "standard": 300_000}
#: Bootstrap resamples of the interval estimates.
N_BOOTSTRAP = 2000
#: Policies of the reward-alignment check: the reference policies and perturbed versions of them
#: (label, baseline, constructor options); smc_qft's defaults are lam 20 1/s, eta 0.1 m/s, alpha 2,
#: smc_sat's boundary layer 0.1 m/s, skyhook's natural frequency 2 Hz.
ALIGNMENT_POLICIES: tuple[tuple[str, str, dict], ...] = (
    ("passive", "passive", {}), ("locked", "locked", {}), ("skyhook", "skyhook", {}), ("smc", "smc", {}),
    ("smc_sat", "smc_sat", {}), ("smc_qft", "smc_qft", {}),
    ("smc_qft[lam*0.5]", "smc_qft", {"lam": 10.0}), ("smc_qft[lam*2]", "smc_qft", {"lam": 40.0}),
    ("smc_qft[eta*0.5]", "smc_qft", {"eta": 0.05}), ("smc_qft[eta*2]", "smc_qft", {"eta": 0.2}),
    ("smc_qft[alpha*0.5]", "smc_qft", {"alpha": 1.0}), ("smc_qft[alpha*2]", "smc_qft", {"alpha": 4.0}),
    ("smc_sat[phi*0.5]", "smc_sat", {"boundary_layer": 0.05}), ("smc_sat[phi*2]", "smc_sat", {"boundary_layer": 0.2}),
    ("skyhook[f*2]", "skyhook", {"natural_frequency_hz": 4.0}),
)


def task_id(task: str) -> str:
    """The official id of a task given by name (``TruckSeat``) or id; ``ValueError`` naming it otherwise."""
    if task in OFFICIAL_TASKS:
        return OFFICIAL_TASKS[task]
    if task in TASK_IDS:
        return task
    raise ValueError(f"unknown task {task!r}; official tasks: {list(OFFICIAL_TASKS)}")


def _task_name(task: str) -> str:
    """The task name of an official task given by name or by any registered version's id
    (``SeatEnv/PaperSeat-v0``, ``seat_env:`` ids too: :func:`seat_env.envs.parse_env_id`)."""
    from seat_env.envs import parse_env_id

    try:
        name = parse_env_id(task)[1]
    except ValueError:
        name = None
    if name not in OFFICIAL_TASKS:
        raise ValueError(f"unknown task {task!r}; official tasks: {list(OFFICIAL_TASKS)}")
    return name


def cells(task: str, split: str = "test") -> list[dict[str, Any]]:
    """The evaluation cells of a task on a split: ``[{"env_kwargs": {...}, "episodes": n}, ...]``
    (one per seat mass of :data:`SPLIT_SEAT_MASSES`, or one drawn-mass cell on TruckSeatRandom)."""
    name = _task_name(task)
    seeds(split)  # names an unknown split
    n = EPISODES[name]
    if name == "TruckSeatRandom":  # the mass is drawn per episode from the randomisation box
        return [{"env_kwargs": {}, "episodes": n}]
    return [{"env_kwargs": {"seat_mass": m}, "episodes": n} for m in SPLIT_SEAT_MASSES[split]]


def seeds(split: str) -> int:
    """Seed of episode 0 of every cell of ``split`` (``"validation"`` or ``"test"``)."""
    if split not in SEED_BASE:
        raise ValueError(f"unknown split {split!r}; splits: {list(SPLITS)}")
    return SEED_BASE[split]


def evaluate_task(task: str, policy: Any, split: str = "test", *, policy_kwargs: Mapping[str, Any] | None = None,
                  policy_name: str | None = None, progress: bool = False, algo: str | None = None,
                  env_id: str | None = None, env_kwargs: Mapping[str, Any] | None = None) -> list[dict]:
    """Every protocol episode of ``policy`` on ``task`` (records of :func:`train.evaluate.evaluate`).

    ``env_id`` replaces the official id (another version of the task); ``env_kwargs`` are added to
    every cell's (e.g. a short ``episode_duration`` for smoke runs: no longer the protocol's numbers).
    """
    from .evaluate import evaluate

    tid = env_id or task_id(task)
    name = _task_name(task)
    recs: list[dict] = []
    for cell in cells(name, split):
        recs += evaluate(tid, policy, cell["episodes"], seeds(split), env_kwargs={**cell["env_kwargs"],
                         **dict(env_kwargs or {})}, progress=progress, algo=algo, policy_kwargs=policy_kwargs,
                         policy_name=policy_name, extra={"task": name, "split": split})
    return recs


def _cell_key(rec: Mapping[str, Any]) -> Any:
    return (rec.get("env_kwargs") or {}).get("seat_mass")


def cell_means(records: Sequence[Mapping[str, Any]]) -> dict[Any, dict[str, Any]]:
    """Per cell (seat mass, ``None`` when drawn): episode means of the score metrics and the return,
    the episode count and whether any episode failed (ended early: an end-stop contact on the truck
    tasks, a non-physical state on any task)."""
    groups: dict[Any, list[Mapping[str, Any]]] = {}
    for r in records:
        groups.setdefault(_cell_key(r), []).append(r)
    out = {}
    for key, recs in groups.items():
        means = {}
        for k in SCORE_METRICS:
            v = np.array([np.nan if r["metrics"].get(k) is None else r["metrics"][k] for r in recs], dtype=float)
            means[k] = float(v.mean())
        # truck tasks terminate on an end-stop contact; every task on a non-physical state
        failed = any(bool(r.get("terminated")) for r in recs)
        ret = [r.get("return") for r in recs]
        out[key] = {"metrics": means, "n": len(recs), "failed": failed,
                    "return": float(np.mean(ret)) if all(x is not None for x in ret) else math.nan}
    return out


def task_score(records: Sequence[Mapping[str, Any]], reference: Sequence[Mapping[str, Any]]
               | Mapping[Any, Mapping[str, Any]]) -> dict[str, Any]:
    """The score of a policy's protocol episodes on one task against the reference's (module docstring).

    ``reference``: the reference policy's records on the same task and split, or their
    :func:`cell_means`. Returns ``{"score", "log_score", "ratios": {metric: R_k}, "failed",
    "return"}``; ``score`` is 0 and ``log_score`` ``-inf`` for a failed policy.
    """
    pol = cell_means(records)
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
    rets = [c["return"] for c in pol.values()]
    return {"score": math.exp(log_score), "log_score": log_score, "ratios": ratios, "failed": failed,
            "return": float(np.mean(rets))}


# --------------------------------------------------------------------------- rliable estimators
def iqm(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """Interquartile mean: the mean of the middle 50 % (``scipy.stats.trim_mean(x, 0.25)``), as rliable."""
    from scipy import stats

    return stats.trim_mean(x, 0.25, axis=axis)


def _matrix(scores: Any) -> list[np.ndarray]:
    """``(runs, tasks)`` array or per-task sequences → one 1-D array of run scores per task."""
    if isinstance(scores, np.ndarray) and scores.ndim == 2:
        return [scores[:, j].astype(float) for j in range(scores.shape[1])]
    cols = [np.asarray(c, dtype=float).ravel() for c in scores]
    if not cols or any(c.size == 0 for c in cols):
        raise ValueError("scores: need at least one run on every task")
    return cols


def _stratified_ci(samples: list[np.ndarray], stat: Callable[..., np.ndarray], n_resamples: int,
                   seed: int) -> tuple[np.ndarray, np.ndarray]:
    """95 % percentile interval of ``stat(*samples)`` under the stratified bootstrap.

    Each sample (task, or task of one algorithm) is resampled with replacement on its own; a sample
    of a single run, or of equal runs, is kept fixed (its bootstrap distribution is a point).
    """
    from scipy import stats

    free = [i for i, s in enumerate(samples) if s.size >= 2 and np.ptp(s) > 0]
    point = np.asarray(stat(*[s[None, :] for s in samples], axis=-1))[..., 0] if samples else np.nan
    if not free:
        return np.asarray(point), np.asarray(point)

    def boot(*resampled: np.ndarray, axis: int = -1) -> np.ndarray:
        shape = resampled[0].shape[:-1]
        full = []
        it = iter(resampled)
        for i, s in enumerate(samples):
            full.append(next(it) if i in free else np.broadcast_to(s, shape + s.shape))
        return stat(*full, axis=-1)

    res = stats.bootstrap([samples[i] for i in free], boot, paired=False, vectorized=True, method="percentile",
                          n_resamples=n_resamples, rng=np.random.default_rng(seed), confidence_level=0.95)
    return np.asarray(res.confidence_interval.low), np.asarray(res.confidence_interval.high)


def _pooled(fn: Callable[..., np.ndarray]) -> Callable[..., np.ndarray]:
    return lambda *cols, axis=-1: fn(np.concatenate(cols, axis=-1), axis=-1)


def interval_estimates(scores: Mapping[str, Any], n_resamples: int = N_BOOTSTRAP, seed: int = 0
                       ) -> dict[str, dict[str, tuple[float, float, float]]]:
    """``{algo: {"IQM": (point, lo, hi), "mean": (...), "median": (...)}}`` over the runs x tasks scores.

    ``scores[algo]``: a ``(runs, tasks)`` array, or one sequence of run scores per task (the same
    task order for every algorithm); failed runs enter with their score 0.
    """
    estimators = {"IQM": iqm, "mean": lambda x, axis=-1: np.mean(x, axis=axis),
                  "median": lambda x, axis=-1: np.median(x, axis=axis)}
    out = {}
    for algo, sc in scores.items():
        cols = _matrix(sc)
        out[algo] = {}
        for name, fn in estimators.items():
            stat = _pooled(fn)
            point = float(stat(*[c[None, :] for c in cols])[..., 0])
            lo, hi = _stratified_ci(cols, stat, n_resamples, seed)
            out[algo][name] = (point, float(lo), float(hi))
    return out


def _poi(x_cols: Sequence[np.ndarray], y_cols: Sequence[np.ndarray]) -> np.ndarray:
    """Mean over tasks of P(X > Y) + P(X = Y)/2 (arrays with a leading batch shape)."""
    per_task = []
    for x, y in zip(x_cols, y_cols):
        gt = (x[..., :, None] > y[..., None, :]).mean(axis=(-2, -1))
        eq = (x[..., :, None] == y[..., None, :]).mean(axis=(-2, -1))
        per_task.append(gt + 0.5 * eq)
    return np.mean(per_task, axis=0)


def probability_of_improvement(x: Any, y: Any, n_resamples: int = N_BOOTSTRAP, seed: int = 0
                               ) -> tuple[float, float, float]:
    """``P(X > Y)`` of algorithm X over Y (rliable's ``probability_of_improvement``) and its 95 % CI.

    Per task ``m``: ``P(X_m > Y_m) = 1/(N K) sum_i sum_j S(x_mi, y_mj)`` with ``S = 1`` if
    ``x > y``, 1/2 if equal, 0 else; averaged over tasks. The runs of X and of Y are resampled
    independently within each task.
    """
    xc, yc = _matrix(x), _matrix(y)
    if len(xc) != len(yc):
        raise ValueError(f"x and y cover different numbers of tasks ({len(xc)} and {len(yc)})")
    m = len(xc)

    def stat(*cols: np.ndarray, axis: int = -1) -> np.ndarray:
        return _poi(cols[:m], cols[m:])

    samples = list(xc) + list(yc)
    point = float(stat(*[s[None, :] for s in samples])[..., 0])
    lo, hi = _stratified_ci(samples, stat, n_resamples, seed)
    return point, float(lo), float(hi)


def performance_profile(scores: Any, taus: Sequence[float], n_resamples: int = N_BOOTSTRAP, seed: int = 0
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Score distribution ``tau -> fraction of (run, task) scores > tau`` with its 95 % CI band.

    As rliable's ``create_performance_profile``: the fraction is taken per task and averaged over
    tasks (so every task weighs the same whatever its run count).
    """
    cols = _matrix(scores)
    t = np.asarray(taus, dtype=float)

    def stat(*c: np.ndarray, axis: int = -1) -> np.ndarray:
        frac = np.mean([np.mean(ci[..., None, :] > t[:, None], axis=-1) for ci in c], axis=0)
        return np.moveaxis(frac, -1, 0)  # (taus, resamples): scipy wants the resamples last

    point = stat(*[c[None, :] for c in cols])[..., 0]
    lo, hi = _stratified_ci(cols, stat, n_resamples, seed)
    lo = np.broadcast_to(lo, t.shape)
    hi = np.broadcast_to(hi, t.shape)
    return point, np.array(lo), np.array(hi)


def spearman(x: Sequence[float], y: Sequence[float]) -> float:
    """Spearman's rank correlation (``scipy.stats.spearmanr``; ties get their mean rank)."""
    from scipy import stats

    return float(stats.spearmanr(np.asarray(x, float), np.asarray(y, float)).statistic)


# --------------------------------------------------------------------------- reward alignment
def reward_alignment(task: str, split: str = "validation", policies: Sequence[tuple[str, str, dict]]
                     = ALIGNMENT_POLICIES, env_id: str | None = None,
                     records: Sequence[Mapping[str, Any]] | None = None,
                     reward_weights: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Spearman's rank correlation between the mean episode return and the score over ``policies``.

    Every policy runs the protocol's episodes of ``task`` (``env_id`` overrides the official
    version, e.g. to check a ``-v0`` reward) on the ``split`` seeds; ``records`` (optional) are
    earlier records of the same runs, looked up by policy label. ``reward_weights`` (a dict of
    :class:`~seat_env.envs.RewardWeights` fields, merged over the version's) tries a candidate
    reward without registering it; the dynamics, and so the score, do not depend on it. Returns
    ``{"task", "env_id", "reward_weights", "spearman", "rows": [{"policy", "return", "score",
    "ratios", "failed"}]}``.
    """
    tid = env_id or task_id(task)
    name = _task_name(task)
    have: dict[str, list] = {}
    for r in records or ():
        if r.get("env_id") == tid:
            have.setdefault(r["policy"], []).append(r)
    runs = {}
    for label, base, kw in policies:
        if label not in have:
            have[label] = evaluate_task(name, base, split, policy_kwargs=kw, policy_name=label, env_id=tid,
                                        env_kwargs=None if reward_weights is None
                                        else {"reward_weights": dict(reward_weights)})
        runs[label] = have[label]
    ref = cell_means(runs[REFERENCE])
    rows = []
    for label in runs:
        sc = task_score(runs[label], ref)
        rows.append({"policy": label, "return": sc["return"], "score": sc["score"], "ratios": sc["ratios"],
                     "failed": sc["failed"]})
    rho = spearman([r["return"] for r in rows], [r["score"] for r in rows])
    return {"task": name, "env_id": tid, "split": split, "reward_weights": None if reward_weights is None
            else dict(reward_weights), "spearman": rho, "rows": rows,
            "records": [r for label in runs for r in runs[label]]}


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m train.protocol alignment [--tasks ...] [--version N] [--reward-weights JSON]
    [--out FILE.json]``: the check's table."""
    import argparse
    import json

    from .evaluate import to_jsonable

    ap = argparse.ArgumentParser(prog="python -m train.protocol")
    ap.add_argument("what", choices=["alignment"])
    ap.add_argument("--tasks", nargs="+", default=list(OFFICIAL_TASKS), metavar="TASK")
    ap.add_argument("--version", type=int, default=None, help="check SeatEnv/<task>-v<N> instead of the official id")
    ap.add_argument("--split", choices=list(SPLITS), default="validation")
    ap.add_argument("--reward-weights", default=None, metavar="JSON",
                    help='a candidate reward, RewardWeights fields over the version\'s, e.g. '
                         '\'{"chattering_signal": "force", "chattering_floor": 0.01}\'')
    ap.add_argument("--out", default=None, metavar="FILE.json")
    args = ap.parse_args(argv)
    weights = None
    if args.reward_weights is not None:
        try:
            weights = json.loads(args.reward_weights)
        except json.JSONDecodeError as exc:
            ap.error(f"--reward-weights: not JSON ({exc}): {args.reward_weights!r}")
        if not isinstance(weights, dict):
            ap.error(f"--reward-weights: must be a JSON object of RewardWeights fields, got {args.reward_weights!r}")
    results = []
    for task in args.tasks:
        tid = None if args.version is None else f"SeatEnv/{_task_name(task)}-v{args.version}"
        res = reward_alignment(task, split=args.split, env_id=tid, reward_weights=weights)
        results.append(res)
        extra = "" if weights is None else f" with reward_weights {weights}"
        print(f"{res['env_id']}{extra}: Spearman(return, score) = {res['spearman']:.3f} over "
              f"{len(res['rows'])} policies", flush=True)
        if args.out:
            with open(args.out, "w", encoding="utf-8") as fh:
                json.dump(to_jsonable(results), fh)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
