"""``python -m train.select DIR``: pick a sweep's model per task on the validation cells, and ship it.

The protocol (docs/protocol.md) keeps two held-out splits: choices are made on ``validation``,
results are reported on ``test``. A sweep (``seat-env sweep``) scores every trial on its file's
split (``test`` for the published sweeps); this picks, among the training seeds of one algorithm
on one task, the run whose model scores best on the **validation** cells (other seat masses
and seeds than the test cells), and with ``--ship``
copies it into ``train/agents/<task>.*`` (a ``learned:<task>`` policy) with a sidecar that states
the across-seed distribution it was drawn from: every seed's validation and test score, the
test scores' IQM with its 95 % stratified-bootstrap CI, and the chosen run's test score and
per-metric ratios. The test scores are read from the sweep's own results; nothing is chosen on them.

    python -m train.select runs/short --algorithm ppo_residual --ship
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from seat_env.benchmark import protocol_version_of, rank_key

from . import protocol
from .agents import AGENT_DIR
from .atomic import atomic_write_text
from .sweep import algorithm_label, anchors_of, read_results, reference_cells, trial_dir

__all__ = ["validation_tag", "validation_scores", "select", "ship", "main"]

SELECTION = "selection.json"


def _runs(out: Path, algorithm: str, task: str, variant: str = "default") -> list[dict[str, Any]]:
    runs = [r for r in read_results(out) if r.get("status") == "ok" and r["algorithm"] == algorithm
            and r["task"] == task and (r.get("variant") or "default") == variant and r.get("seed") is not None]
    return sorted(runs, key=lambda r: r["seed"])


def validation_tag(task: str, version: int = protocol.PROTOCOL_VERSION) -> str:
    """``[v<N>:]validation[<seat mass>x<episodes>,...]``: the validation cells of ``task`` under a
    protocol version (no prefix for version 1), part of every key of ``selection.json``, so scores
    of another protocol's validation cells are never reused."""
    tag = "validation[" + ",".join(f"{c['env_kwargs'].get('seat_mass', 'drawn')}x{c['episodes']}"
                                   for c in protocol.cells(task, "validation", version)) + "]"
    return tag if version == 1 else f"v{version}:{tag}"


def _version_of(lines: Sequence[Mapping[str, Any]]) -> int:
    """The one protocol version of a sweep's result lines (``ValueError`` naming them when mixed)."""
    versions = sorted({protocol_version_of(r) for r in lines})
    if len(versions) != 1:
        raise ValueError(f"the runs were written under protocol versions {versions}; select within one version")
    return versions[0]


def validation_scores(out: str | Path, algorithm: str, task: str, progress: bool = True,
                      variant: str = "default") -> list[dict[str, Any]]:
    """Every training seed's run of ``algorithm`` (its ``variant`` of the sweep file) on ``task`` in
    sweep ``out``, scored on the validation cells.

    Returns ``[{"trial", "seed", "model", "validation_score", "validation_failed", "validation_ratios",
    "test_score", "test_ratios"}]`` by seed. The scores of a finished call are kept in ``out/selection.json`` and
    reused (a re-run evaluates only what is new).
    """
    out = Path(out)
    runs = _runs(out, algorithm, task, variant)
    if not runs:
        label = algorithm_label({"algorithm": algorithm, "variant": variant})
        raise ValueError(f"{out}: no finished {label!r} runs on {task!r} in {out / 'results.jsonl'}")
    store = out / SELECTION
    cache = json.loads(store.read_text(encoding="utf-8")) if store.is_file() else {}
    version = _version_of(runs)
    cells = validation_tag(task, version)
    ref_key = f"reference/{task}/{cells}"
    if ref_key not in cache:
        if progress:
            print(f"[select] {task}: {protocol.REFERENCE} on the validation cells", file=sys.stderr, flush=True)
        cache[ref_key] = reference_cells(task, "validation", {}, version)
        atomic_write_text(store, json.dumps(cache, indent=1, default=float))
    anchors = anchors_of(cache[ref_key])
    rows = []
    for r in runs:
        model = trial_dir(out, r["trial"]) / "best_model.zip"
        key = f"{r['trial']}/{cells}"
        if key not in cache:
            if progress:
                print(f"[select] {r['trial']}: validation cells", file=sys.stderr, flush=True)
            algo = str(json.loads(model.with_suffix(".json").read_text(encoding="utf-8"))["algo"])
            recs = protocol.evaluate_task(task, f"sb3:{model}", "validation", algo=algo, policy_name=r["trial"],
                                          version=version)
            sc = protocol.score_cells(task, recs, *anchors, version=version)
            cache[key] = {"score": sc["score"], "ratios": sc["ratios"], "failed": sc["failed"]}
            atomic_write_text(store, json.dumps(cache, indent=1, default=float))
        v = cache[key]
        rows.append({"trial": r["trial"], "seed": r["seed"], "model": str(model), "validation_score": v["score"],
                     "validation_failed": bool(v["failed"]), "validation_ratios": v["ratios"], "test_score": r["score"],
                     "test_ratios": r["ratios"],
                     "test_failed": r["failed"]})
    return rows


def select(rows: Sequence[Mapping[str, Any]]) -> Mapping[str, Any]:
    """The best row on the validation cells as the protocol ranks runs
    (``seat_env.benchmark.rank_key``: finished runs above failed ones, then by score), the lowest
    seed among equals."""
    return max(rows, key=lambda r: (*rank_key({"score": r["validation_score"], "failed": r.get("validation_failed", False)}),
                                    -r["seed"]))


def ship(out: str | Path, task: str, algorithm: str, rows: Sequence[Mapping[str, Any]],
         agent_dir: str | Path = AGENT_DIR, command: str | None = None) -> Path:
    """Copy the selected run's model into ``agent_dir/<task>.*`` with the selection in its sidecar."""
    out, agent_dir = Path(out), Path(agent_dir)
    best = select(rows)
    src = Path(best["model"])
    test = np.array([r["test_score"] for r in rows], dtype=float)
    est = protocol.interval_estimates({algorithm: [test]})[algorithm]
    meta = json.loads(src.with_suffix(".json").read_text(encoding="utf-8"))
    sweep_rec = next(r for r in read_results(out) if r["trial"] == best["trial"])
    meta.update({
        "name": task,
        "wall_time_s": sweep_rec.get("wall_time_s"),
        "wall_time_note": "the sweep trial's wall time: training, its evaluations and the protocol evaluation",
        "machine": f"{platform.machine()} ({os.cpu_count()} cores), {platform.platform()}, one torch thread per trial",
        "command": command or f"python -m train.select {out} --algorithm {algorithm} --tasks {task} --ship",
        "sweep": {"dir": str(out), "trial": best["trial"], "algorithm": algorithm, "budget": sweep_rec["budget"],
                  "config": sweep_rec.get("config"), "versions": sweep_rec.get("versions"),
                  "wall_time_s": sweep_rec.get("wall_time_s")},
        "selection": {
            "rule": "best protocol score on the validation cells (seat masses train.protocol.VALIDATION_SEAT_MASSES, "
                    "seeds train.protocol.SEED_BASE['validation'] + j) among the training seeds; "
                    "the test cells never used for the choice",
            "validation_cells": validation_tag(task, _version_of([sweep_rec])),
            "chosen_seed": best["seed"],
            "per_seed": [{k: r[k] for k in ("seed", "validation_score", "validation_failed", "test_score", "test_failed")} for r in rows],
            "test_score_of_chosen": best["test_score"], "test_ratios_of_chosen": best["test_ratios"],
            "test_score_across_seeds": {name: list(v) for name, v in est.items()},
            "note": "the across-seed test distribution is what this method gives; the chosen run is one draw of it",
        },
    })
    agent_dir.mkdir(parents=True, exist_ok=True)
    dst = agent_dir / f"{task}.zip"
    shutil.copyfile(src, dst)
    norm = src.with_name(src.stem + "_vecnormalize.npz")
    dst_norm = agent_dir / f"{task}_vecnormalize.npz"
    if norm.is_file():
        shutil.copyfile(norm, dst_norm)
    elif dst_norm.exists():
        dst_norm.unlink()
    atomic_write_text(agent_dir / f"{task}.json", json.dumps(meta, indent=1, default=float) + "\n")
    return dst


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m train.select", description=__doc__.splitlines()[0])
    ap.add_argument("dir", metavar="DIR", help="a sweep's --out")
    ap.add_argument("--algorithm", default="ppo_residual")
    ap.add_argument("--variant", default="default", help="the algorithm's variant in the sweep file")
    ap.add_argument("--tasks", nargs="+", default=None, metavar="TASK")
    ap.add_argument("--ship", action="store_true", help="copy each task's pick into train/agents/<task>.*")
    args = ap.parse_args(argv)
    out = Path(args.dir)
    tasks = args.tasks or sorted({r["task"] for r in read_results(out) if r.get("algorithm") == args.algorithm},
                                 key=list(protocol.OFFICIAL_TASKS).index)
    for task in tasks:
        try:
            rows = validation_scores(out, args.algorithm, task, variant=args.variant)
        except ValueError as exc:
            print(f"train.select: error: {exc}", file=sys.stderr)
            return 2
        best = select(rows)
        print(f"{task}: " + ", ".join(f"s{r['seed']} val {r['validation_score']:.3f} / test {r['test_score']:.3f}"
                                      for r in rows) + f"  -> seed {best['seed']}")
        if args.ship:
            opt = "" if args.variant == "default" else f" --variant {args.variant}"
            command = f"python -m train.select {out} --algorithm {args.algorithm}{opt} --tasks {task} --ship"
            label = algorithm_label({"algorithm": args.algorithm, "variant": args.variant})
            print(f"  shipped {ship(out, task, label, rows, command=command)}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
