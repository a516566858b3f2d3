"""Reward design for the ``-v2`` tasks: does a reward both *teach* and *rank*?

Two checks of a candidate reward (``RewardWeights`` fields) on one task, on the validation cells:

* **teach**: tracking like the reference gains more return than exploring costs,
  ``return(smc_qft) − return(passive) > return(passive) − return(passive + N(0, 0.05²))`` (the
  passive seat's action plus zero-mean Gaussian noise per step, clipped to the action space): a
  learner that explores around the passive seat is not better off sitting still;
* **rank**: Spearman's rank correlation between the mean episode return and the v2 score
  (:func:`seat_env.benchmark.task_score_v2`, anchored at ``passive`` = 0 and ``smc_qft`` = 1 on
  the same cells) over the reference controllers (``train.protocol.ALIGNMENT_POLICIES``) and over
  policies near the reference (:data:`NEAR_POLICIES`: ``smc_qft`` with its gains scaled 0.5–2×,
  plus small action noise, blended with ``passive``).

Every policy is a :class:`Spec`: ``blend·base(obs) + (1 − blend)·passive(obs) + sigma·N(0, 1)``,
clipped to ``[−1, 1]``. :func:`record` runs a set of them once per task (all specs and episodes
of a cell in one vector env) and keeps each step's squared reward signals, so that
:func:`offline_returns` gives the return of any candidate reward without running the env again
(``check_offline`` compares it with the env's); :func:`measure` is the two checks from a
recording.

Example (minutes on two cores)::

    from seat_env.envs.config import V2_REWARDS
    from train.reward_design import CHECK_POLICIES, measure, record
    rec = record("TruckSeat", CHECK_POLICIES)        # the validation cells, signals kept
    measure(rec, V2_REWARDS["TruckSeat"])           # any candidate weights, from the signals
    # {'gain': ..., 'noise_loss': ..., 'ratio': ..., 'teaches': True, 'spearman_reference': ...,
    #  'spearman_near': ..., 'returns': {...}, 'scores': {...}}

``python -m train.reward_design [--tasks ...] [--episodes N]`` prints the table of the chosen
rewards (``seat_env.envs.config.V2_REWARDS``).
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from seat_env.benchmark import (NO_CONTROL, REFERENCE, SCORE_METRICS, cells, seeds, task_id, task_name,
                                task_score_v2)
from seat_env.envs import MAX_COST

from .evaluate import collect_episode_ends

__all__ = ["Spec", "TEACH_SIGMA", "REFERENCE_POLICIES", "NEAR_POLICIES", "CHECK_POLICIES",
           "Recording", "record", "offline_returns", "measure", "check_offline", "main"]

#: Standard deviation of the exploration noise of the teach check (fraction of the action range).
TEACH_SIGMA = 0.05
#: Recording weights: the exp form with unit weights makes the cost rows the squared signals
#: ``(e/0.01)², a_wk², (F_hp/F_max)², (F/F_max)²`` (the action increment is computed here).
_RECORD_WEIGHTS = {"form": "exp", "tracking": 1.0, "comfort": 1.0, "chattering": 1.0, "effort": 1.0,
                   "chattering_signal": "force"}


@dataclass(frozen=True)
class Spec:
    """A policy of the checks: ``blend·base + (1 − blend)·passive + sigma·N(0, 1)``, clipped to [−1, 1]."""

    label: str
    base: str
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    blend: float = 1.0
    sigma: float = 0.0

    @property
    def group(self) -> tuple:
        """Specs of one group share one controller instance (same base and options)."""
        return (self.base, tuple(sorted(self.kwargs.items())))


def _from_alignment() -> tuple[Spec, ...]:
    from .protocol import ALIGNMENT_POLICIES

    return tuple(Spec(label, base, dict(kw)) for label, base, kw in ALIGNMENT_POLICIES)


#: The reference controllers and their perturbations of the v1 alignment check.
REFERENCE_POLICIES: tuple[Spec, ...] = _from_alignment()
#: Policies near the reference: smc_qft with its gains (``lam``, ``eta``, ``alpha``) scaled 0.5–2×
#: (alone and together), with small action noise, and blended with the passive seat.
NEAR_POLICIES: tuple[Spec, ...] = (
    Spec("smc_qft", "smc_qft"),
    Spec("smc_qft[lam*0.5]", "smc_qft", {"lam": 10.0}), Spec("smc_qft[lam*0.7]", "smc_qft", {"lam": 14.0}),
    Spec("smc_qft[lam*1.4]", "smc_qft", {"lam": 28.0}), Spec("smc_qft[lam*2]", "smc_qft", {"lam": 40.0}),
    Spec("smc_qft[eta*0.5]", "smc_qft", {"eta": 0.05}), Spec("smc_qft[eta*2]", "smc_qft", {"eta": 0.2}),
    Spec("smc_qft[alpha*0.5]", "smc_qft", {"alpha": 1.0}), Spec("smc_qft[alpha*2]", "smc_qft", {"alpha": 4.0}),
    Spec("smc_qft[lam*0.7,eta*1.4]", "smc_qft", {"lam": 14.0, "eta": 0.14}),
    Spec("smc_qft[lam*1.4,alpha*0.7]", "smc_qft", {"lam": 28.0, "alpha": 1.4}),
    Spec("smc_qft+N(0.002)", "smc_qft", sigma=0.002), Spec("smc_qft+N(0.005)", "smc_qft", sigma=0.005),
    Spec("smc_qft+N(0.01)", "smc_qft", sigma=0.01), Spec("smc_qft+N(0.02)", "smc_qft", sigma=0.02),
    Spec("blend(0.9)", "smc_qft", blend=0.9), Spec("blend(0.75)", "smc_qft", blend=0.75),
    Spec("blend(0.5)", "smc_qft", blend=0.5), Spec("blend(0.25)", "smc_qft", blend=0.25),
)
#: The teach check's exploring policy.
NOISY_PASSIVE = Spec(f"passive+N({TEACH_SIGMA:g})", "passive", sigma=TEACH_SIGMA)
#: Everything the checks run: the references, the near-reference policies and the noisy passive seat.
CHECK_POLICIES: tuple[Spec, ...] = tuple({s.label: s for s in (*REFERENCE_POLICIES, *NEAR_POLICIES,
                                                               NOISY_PASSIVE)}.values())


@dataclass
class Recording:
    """Per-step squared reward signals of every episode of a set of specs on one task's cells.

    ``signals[name]``: ``(steps, episodes)`` float64 arrays (zero after an episode's end) of
    ``e2`` (tracking error², m²), ``a2`` (W_k-filtered seat acceleration², (m/s²)²), ``da2``
    (action increment²), ``hp2`` ((F_hp/F_max)²), ``f2`` ((F/F_max)²). Per episode (columns):
    ``labels``, ``cell`` (seat mass or None), ``steps`` (steps run), ``terminated``, ``metrics``
    (the episode metrics), ``env_return`` (the env's return under ``weights``, or None).
    """

    task: str
    n_steps: int
    labels: list[str]
    cell: list[Any]
    steps: np.ndarray
    terminated: np.ndarray
    metrics: list[dict]
    signals: dict[str, np.ndarray]
    env_return: np.ndarray | None = None
    weights: dict | None = None


def _noise(seed: int, label: str, n: int) -> np.ndarray:
    rng = np.random.default_rng([int(seed), zlib.crc32(label.encode())])
    return rng.standard_normal(n)


def _run_cell(env_id: str, specs: Sequence[Spec], episodes: int, seed0: int, env_kwargs: Mapping[str, Any],
              weights: Mapping[str, Any]) -> dict[str, Any]:
    import gymnasium as gym

    import baselines
    from seat_env.envs import unbatch_info

    cols = [(s, j) for s in specs for j in range(episodes)]
    n = len(cols)
    env = gym.make_vec(env_id, num_envs=n, reward_weights=dict(weights), **dict(env_kwargs))
    try:
        n_steps = env.unwrapped.config.n_steps if hasattr(env, "unwrapped") else env.config.n_steps
        obs, info = env.reset(seed=[seed0 + j for _, j in cols])
        nominal = unbatch_info(info, 0)["nominal_params"]
        groups: dict[tuple, list[int]] = {}
        for k, (s, _) in enumerate(cols):
            groups.setdefault(s.group, []).append(k)
        controllers = []
        for key, idx in groups.items():
            s = cols[idx[0]][0]
            pol = baselines.make(s.base, **dict(s.kwargs))
            pol.reset(nominal, len(idx))
            idx_a = np.asarray(idx)
            blend = np.array([cols[k][0].blend for k in idx])
            passive = None
            if np.any(blend != 1.0):
                passive = baselines.make("passive")
                passive.reset(nominal, len(idx))
            controllers.append((pol, passive, idx_a, blend))
        sigma = np.array([s.sigma for s, _ in cols])
        noisy = np.flatnonzero(sigma > 0)
        noise = {k: _noise(seed0 + cols[k][1], cols[k][0].label, n_steps) for k in noisy}
        sig = {k: np.zeros((n_steps, n)) for k in ("e2", "a2", "da2", "hp2", "f2")}
        finished = np.zeros(n, dtype=bool)
        steps = np.zeros(n, dtype=np.int64)
        term_first = np.zeros(n, dtype=bool)
        returns = np.zeros(n)
        metrics: list[dict | None] = [None] * n
        prev = np.zeros(n)
        action = np.zeros(n)
        t = 0
        while not finished.all():
            for pol, passive, idx, blend in controllers:
                a = pol.predict(obs[idx])[0][:, 0].astype(np.float64)
                if passive is not None:
                    a = blend * a + (1.0 - blend) * passive.predict(obs[idx])[0][:, 0]
                action[idx] = a
            if t < n_steps:
                for k in noisy:
                    action[k] += sigma[k] * noise[k][t]
            np.clip(action, -1.0, 1.0, out=action)
            obs, reward, term, trunc, info = env.step(action.astype(np.float32)[:, None])
            live = ~finished
            if t < n_steps:
                sig["e2"][t] = np.where(live, np.asarray(info["cost_tracking"]) * 1e-4, 0.0)
                sig["a2"][t] = np.where(live, info["cost_comfort"], 0.0)
                sig["hp2"][t] = np.where(live, info["cost_chattering"], 0.0)
                sig["f2"][t] = np.where(live, info["cost_effort"], 0.0)
                sig["da2"][t] = np.where(live, (action - prev) ** 2, 0.0)
            returns += np.where(live, reward, 0.0)
            prev = action.copy()
            t += 1
            if "episode_metrics" in info:
                collect_episode_ends(info, term, finished, t, metrics, steps, term_first)
    finally:
        env.close()
    return {"cols": cols, "n_steps": n_steps, "signals": sig, "steps": steps, "terminated": term_first,
            "metrics": metrics, "returns": returns}


def record(task: str, specs: Sequence[Spec] = CHECK_POLICIES, split: str = "validation", episodes: int | None = None,
           env_kwargs: Mapping[str, Any] | None = None, weights: Mapping[str, Any] | None = None,
           seat_masses: Sequence[float] | None = None) -> Recording:
    """Run ``specs`` on every cell of ``task``'s ``split`` (``episodes`` per cell, default the
    protocol's; episode ``j`` on seed ``seeds(split) + j``) and keep their reward signals.
    ``seat_masses`` (optional) keeps only the cells of these masses (a quick check).

    ``weights`` (optional, RewardWeights fields): run the env under this reward instead and keep
    its returns in ``env_return`` (then the signals are not recorded: ``check_offline`` runs both).
    """
    from seat_env.benchmark import EPISODES

    name = task_name(task)
    env_id = task_id(name)  # the official (-v2) id: its dynamics and episode draws; the reward is ``use``
    extra = dict(env_kwargs or {})
    eps = EPISODES[name] if episodes is None else int(episodes)
    use = dict(_RECORD_WEIGHTS) if weights is None else {**_full_weights(weights)}
    out = Recording(task=name, n_steps=0, labels=[], cell=[], steps=np.zeros(0, np.int64),
                    terminated=np.zeros(0, bool), metrics=[], signals={},
                    weights=None if weights is None else dict(weights))
    sigs, steps, terms, rets = [], [], [], []
    for c in cells(name, split):
        if seat_masses is not None and c["env_kwargs"].get("seat_mass") not in seat_masses and c["env_kwargs"]:
            continue
        res = _run_cell(env_id, specs, eps, seeds(split), {**c["env_kwargs"], **extra}, use)
        out.n_steps = res["n_steps"]
        key = c["env_kwargs"].get("seat_mass")
        for s, _ in res["cols"]:
            out.labels.append(s.label)
            out.cell.append(key)
        out.metrics += res["metrics"]
        sigs.append(res["signals"])
        steps.append(res["steps"])
        terms.append(res["terminated"])
        rets.append(res["returns"])
    out.steps = np.concatenate(steps)
    out.terminated = np.concatenate(terms)
    if weights is None:
        out.signals = {k: np.concatenate([s[k] for s in sigs], axis=1) for k in sigs[0]}
    else:
        out.env_return = np.concatenate(rets)
    return out


def _full_weights(weights: Mapping[str, Any]) -> dict:
    """RewardWeights fields over the class defaults (validated)."""
    from seat_env.envs.config import RewardWeights

    return dataclasses.asdict(RewardWeights(**dict(weights)))


def offline_returns(rec: Recording, weights: Mapping[str, Any]) -> np.ndarray:
    """Each episode's return under the reward ``weights`` (RewardWeights fields over the class
    defaults), from the recorded signals: the fused step's formula (``seat_env.envs._shell``),
    the per-step cap and the early-end rule of the log form included."""
    w = _full_weights(weights)
    s = rec.signals
    ch = s["hp2"] if w["chattering_signal"] == "force" else s["da2"]
    if w["form"] == "log":
        cost = (w["tracking"] * np.log1p(s["e2"] / w["tracking_floor"] ** 2)
                + w["comfort"] * np.log1p(s["a2"] / w["comfort_floor"] ** 2)
                + w["chattering"] * np.log1p(ch / w["chattering_floor"] ** 2)
                + w["effort"] * np.log1p(s["f2"] / w["effort_floor"] ** 2))
    else:
        cost = (w["tracking"] * s["e2"] / 1e-4 + w["comfort"] * s["a2"] + w["chattering"] * ch
                + w["effort"] * s["f2"])
    cost = np.minimum(cost, MAX_COST)
    steps = np.arange(1, rec.n_steps + 1)[:, None]
    live = steps <= rec.steps[None, :]
    if w["form"] == "log":
        r = np.where(live, -cost, 0.0)
        last = np.clip(rec.steps - 1, 0, rec.n_steps - 1)
        cols = np.arange(r.shape[1])
        pen = -MAX_COST * (rec.n_steps - rec.steps + 1.0)
        r[last, cols] = np.where(rec.terminated, pen, r[last, cols])
    else:
        from seat_env.envs.core import TERMINATION_PENALTY

        r = np.where(live, np.exp(-cost), 0.0)
        last = np.clip(rec.steps - 1, 0, rec.n_steps - 1)
        cols = np.arange(r.shape[1])
        r[last, cols] = np.where(rec.terminated, TERMINATION_PENALTY, r[last, cols])
    return r.sum(axis=0)


def _by_label(rec: Recording, values: np.ndarray) -> dict[str, float]:
    out: dict[str, list[float]] = {}
    for lab, v in zip(rec.labels, values):
        out.setdefault(lab, []).append(float(v))
    return {k: float(np.mean(v)) for k, v in out.items()}


def _cell_means(rec: Recording, label: str) -> tuple[dict, bool]:
    groups: dict[Any, list[dict]] = {}
    failed = False
    for lab, key, m, term in zip(rec.labels, rec.cell, rec.metrics, rec.terminated):
        if lab == label:
            groups.setdefault(key, []).append(m)
            failed |= bool(term)
    means = {key: {k: float(np.mean([m[k] for m in ms])) for k in SCORE_METRICS} for key, ms in groups.items()}
    return means, failed


def scores_v2(rec: Recording) -> dict[str, float]:
    """The v2 score of every label of ``rec`` against its own ``smc_qft`` and ``passive`` cell means."""
    ref, _ = _cell_means(rec, REFERENCE)
    none, _ = _cell_means(rec, NO_CONTROL)
    out = {}
    for lab in dict.fromkeys(rec.labels):
        pol, failed = _cell_means(rec, lab)
        out[lab] = task_score_v2(rec.task, pol, failed=failed, reference=ref, no_control=none)["score"]
    return out


def measure(rec: Recording, weights: Mapping[str, Any] | None = None, returns: Mapping[str, float] | None = None,
            reference_set: Sequence[Spec] = REFERENCE_POLICIES, near_set: Sequence[Spec] = NEAR_POLICIES,
            scores: Mapping[str, float] | None = None) -> dict[str, Any]:
    """The teach margin and the rank correlations of a reward on a recording.

    ``weights``: the candidate reward (returns from the recorded signals), or ``returns``: mean
    return per label (e.g. from the env). Returns ``{"gain", "noise_loss", "ratio" (gain / noise
    loss), "teaches" (gain > noise loss), "spearman_reference", "spearman_near", "returns",
    "scores"}``.
    """
    from .protocol import spearman

    if returns is None:
        if weights is None:
            raise ValueError("measure: give the reward weights or the returns")
        returns = _by_label(rec, offline_returns(rec, weights))
    sc = dict(scores) if scores is not None else scores_v2(rec)
    gain = returns[REFERENCE] - returns[NO_CONTROL]
    loss = returns[NO_CONTROL] - returns[NOISY_PASSIVE.label]

    def rho(specs: Sequence[Spec]) -> float:
        labs = [s.label for s in specs if s.label in returns]
        return spearman([returns[k] for k in labs], [sc[k] for k in labs])

    return {"gain": gain, "noise_loss": loss, "ratio": gain / loss if loss > 0 else math.inf,
            "teaches": bool(gain > loss), "spearman_reference": rho(reference_set), "spearman_near": rho(near_set),
            "returns": dict(returns), "scores": sc}


def check_offline(task: str, weights: Mapping[str, Any], specs: Sequence[Spec], episodes: int = 1,
                  **kw: Any) -> float:
    """Largest relative difference between the env's returns under ``weights`` and
    :func:`offline_returns` from a recording of the same episodes."""
    a = record(task, specs, episodes=episodes, **kw)
    b = record(task, specs, episodes=episodes, weights=weights, **kw)
    off = offline_returns(a, weights)
    return float(np.max(np.abs(off - b.env_return) / np.maximum(np.abs(b.env_return), 1.0)))


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m train.reward_design [--tasks ...] [--episodes N]``: the checks of ``V2_REWARDS``."""
    import argparse

    from seat_env.envs.config import V2_REWARDS

    ap = argparse.ArgumentParser(prog="python -m train.reward_design")
    ap.add_argument("--tasks", nargs="+", default=list(V2_REWARDS), metavar="TASK")
    ap.add_argument("--episodes", type=int, default=None, help="episodes per cell (default: the protocol's)")
    args = ap.parse_args(argv)
    print("| task | gain | noise loss | ratio | Spearman (references) | Spearman (near the reference) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for task in args.tasks:
        rec = record(task, CHECK_POLICIES, episodes=args.episodes)
        m = measure(rec, V2_REWARDS[task_name(task)])
        print(f"| {task} | {m['gain']:.4g} | {m['noise_loss']:.4g} | {m['ratio']:.2f} | "
              f"{m['spearman_reference']:.3f} | {m['spearman_near']:.3f} |", flush=True)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
