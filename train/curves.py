"""``python -m train.curves RUN_DIR... --task TASK``: validation learning curves of training runs.

The training-time evaluations (``learning_curve`` of a result line) are returns on the
training-eval seeds. What the protocol judges is the score, so a run's **validation curve**
scores each of its checkpoints (``checkpoints/model_<steps>_steps.zip``) on the task's
validation cells against the anchors (``smc_qft`` and ``passive``) evaluated on the same
episodes — :data:`CURVE_EPISODES` per cell, the protocol's minimum, unless ``--episodes`` says
otherwise — and puts it against the simulated seconds of experience at that checkpoint. Sizing a
budget tier from such curves (where the best from-scratch method's curve flattens) sees the
validation split only. Each scored checkpoint is kept in ``RUN_DIR/validation_curve.json``, so a
rerun scores only the new ones (a run still training, an interrupted call).

    python -m train.curves runs/curves/ppo_s0 runs/curves/sac_s0 --task TruckSeat --out curves.png
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from . import protocol

__all__ = ["CURVE_EPISODES", "CURVE_FILE", "validation_curve", "curve_anchors", "every_for", "plot_curves", "main"]

#: Validation episodes per cell of each checkpoint's score (the protocol's minimum per cell).
CURVE_EPISODES = protocol.MIN_EPISODES
#: Where a run keeps its scored checkpoints.
CURVE_FILE = "validation_curve.json"


def _curve_key(task: str, episodes: int, env_kwargs: Mapping[str, Any]) -> str:
    """Which cells a curve's scores and anchors are on: the task's validation cells, their
    episodes, any ``env_kwargs``."""
    kw = f"/{json.dumps(dict(env_kwargs), sort_keys=True)}" if env_kwargs else ""
    return f"{protocol.task_name(task)}/validation/x{int(episodes)}{kw}"


def validation_curve(run_dir: str | Path, task: str, episodes: int = CURVE_EPISODES, every: int = 1,
                     progress: bool = True, env_kwargs: Mapping[str, Any] | None = None,
                     anchors: Mapping[str, Any] | None = None) -> dict[str, list[float]]:
    """``{"simulated_seconds", "decisions", "score", "ratios", "failed"}`` of ``run_dir``'s checkpoints
    (every ``every``-th counted back from the last, which is always one) scored on ``task``'s validation cells, oldest first. A
    folder that is not a ``seat-env train --out``, or holds no checkpoint yet, is refused with a
    ``ValueError``. ``env_kwargs`` are added to every cell (smoke runs only: not the protocol's numbers).
    ``anchors``: the anchors on the same cells (:func:`curve_anchors`), evaluated here otherwise."""
    from seat_env import benchmark

    from .atomic import atomic_write_text
    from .loading import load_sb3, read_sidecar
    from .sweep import cell_means_of
    from .training import checkpoint_normalizer_path, checkpoints

    run = Path(run_dir)
    meta = read_sidecar(run / "best_model.zip")  # best_model.json, else (a run still training) config.yaml
    if not meta.get("env_id"):
        raise ValueError(f"{run}: neither best_model.json nor config.yaml (not a seat-env train --out)")
    found = sorted(checkpoints(run), key=lambda x: x[1])
    if not found:
        raise ValueError(f"{run}: no checkpoints/model_<steps>_steps.zip to score")
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ValueError(f"every must be an int >= 1, got {every!r}")
    name = protocol.task_name(task)
    period = float(meta.get("decision_period_s") or benchmark.decision_period(meta["env_id"], int(meta["decimation"])))
    store = run / CURVE_FILE
    have = json.loads(store.read_text(encoding="utf-8")) if store.is_file() else {}
    kw = dict(env_kwargs or {})
    entry = have.setdefault(_curve_key(name, episodes, kw), {})
    if "anchors" not in entry and anchors is not None:
        entry["anchors"] = dict(anchors)
    if "anchors" not in entry:
        if progress:
            print(f"[curves] {name}: anchors on {episodes} validation episodes per cell", file=sys.stderr, flush=True)
        entry["anchors"] = protocol.anchor_cells(name, "validation", kw, episodes=int(episodes))
        atomic_write_text(store, json.dumps(have, default=float))
    ref, none = (cell_means_of(entry["anchors"][w]) for w in ("reference", "no_control"))
    points = entry.setdefault("points", {})
    chosen = found[::-1][::every][::-1]  # evenly spaced back from the last, which is always scored
    for path, steps in chosen:
        if str(steps) in points:
            continue
        norm = checkpoint_normalizer_path(path, steps)
        policy = load_sb3(path, meta=meta, vecnormalize=norm if norm.is_file() else None, name=f"{run.name}@{steps}")
        recs = protocol.evaluate_task(name, policy, "validation", episodes=int(episodes), env_kwargs=kw)
        sc = protocol.score_cells(name, recs, ref, none)
        points[str(steps)] = {"score": float(sc["score"]), "ratios": sc["ratios"], "failed": bool(sc["failed"])}
        atomic_write_text(store, json.dumps(have, default=float))
        if progress:
            print(f"[curves] {run.name}: {steps} decisions ({steps * period:.0f} s simulated): score "
                  f"{sc['score']:.3f}", file=sys.stderr, flush=True)
    steps = sorted(int(s) for s in points)
    return {"decisions": steps, "simulated_seconds": [s * period for s in steps],
            "score": [points[str(s)]["score"] for s in steps], "ratios": [points[str(s)]["ratios"] for s in steps],
            "failed": [points[str(s)]["failed"] for s in steps]}


def curve_anchors(out: str | Path, task: str, episodes: int = CURVE_EPISODES,
                  env_kwargs: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The anchors of :func:`validation_curve` on ``task``'s validation cells, kept in
    ``OUT/curve_anchors.json`` for every run of a sweep: evaluated by the first that needs them,
    while the others wait for them (``OUT/.curve_anchors.lock``) rather than evaluate them again."""
    from .atomic import atomic_write_text, locked
    from .evaluate import to_jsonable

    path = Path(out) / "curve_anchors.json"
    kw = dict(env_kwargs or {})
    key = _curve_key(task, episodes, kw)
    with locked(Path(out) / ".curve_anchors.lock"):
        have = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}
        if key not in have:
            cells = protocol.anchor_cells(protocol.task_name(task), "validation", kw, episodes=int(episodes))
            have[key] = json.loads(json.dumps(to_jsonable(cells)))  # as read back: cell keys as strings
            atomic_write_text(path, json.dumps(have))
    return have[key]


def every_for(run_dir: str | Path, points: int) -> int:
    """The ``every`` of :func:`validation_curve` that scores about ``points`` of ``run_dir``'s
    checkpoints, evenly spaced (the last always)."""
    from .training import checkpoints

    if isinstance(points, bool) or not isinstance(points, int) or points < 1:
        raise ValueError(f"points must be an int >= 1, got {points!r}")
    return max(1, math.ceil(len(checkpoints(run_dir)) / points))


def plot_curves(curves: Mapping[str, Sequence[Mapping[str, Sequence[float]]]], path: str | Path, title: str) -> Path:
    """Validation score against simulated seconds, one line per run, one colour per method
    (``curves[method]``: its runs' :func:`validation_curve`), with the anchors' 1 and 0."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for k, (method, runs) in enumerate(curves.items()):
        for j, c in enumerate(runs):
            ax.plot(c["simulated_seconds"], c["score"], color=f"C{k}", alpha=0.8, marker=".",
                    label=method if j == 0 else None)
            bad = [i for i, f in enumerate(c.get("failed") or []) if f]
            ax.plot([c["simulated_seconds"][i] for i in bad], [c["score"][i] for i in bad], "x", color="C3",
                    label="an episode ended early (score at most 0)" if bad and k == j == 0 else None)
    ax.axhline(1.0, color="k", lw=0.8, ls="--", label=f"{protocol.REFERENCE} (= 1)")
    ax.axhline(0.0, color="grey", lw=0.8, ls=":", label=f"{protocol.NO_CONTROL} (= 0)")
    ax.set_xlabel("simulated seconds of experience (summed over training envs)")
    ax.set_ylabel("validation score")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m train.curves", description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", metavar="RUN_DIR", help="seat-env train --out folders")
    ap.add_argument("--task", required=True)
    ap.add_argument("--episodes", type=int, default=CURVE_EPISODES, help="validation episodes per cell")
    ap.add_argument("--every", type=int, default=1, help="score every N-th checkpoint (and the last)")
    ap.add_argument("--out", default=None, metavar="PNG", help="plot the curves there")
    args = ap.parse_args(argv)
    from .loading import read_sidecar

    curves: dict[str, list[dict]] = {}
    try:
        for run in args.runs:
            algo = str(read_sidecar(Path(run) / "best_model.zip").get("algo", run)).lower()
            curves.setdefault(algo, []).append(validation_curve(run, args.task, args.episodes, args.every))
    except ValueError as exc:
        print(f"python -m train.curves: error: {exc}", file=sys.stderr)
        return 2
    for algo, runs in curves.items():
        for c in runs:
            best = int(np.argmax(c["score"]))
            print(f"{algo}: {len(c['score'])} checkpoints; last {c['score'][-1]:.3f} at {c['simulated_seconds'][-1]:.0f} s; "
                  f"best {c['score'][best]:.3f} at {c['simulated_seconds'][best]:.0f} s")
    if args.out:
        print(f"wrote {plot_curves(curves, args.out, f'{protocol.task_name(args.task)}: validation learning curves')}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
