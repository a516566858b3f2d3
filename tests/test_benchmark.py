"""``seat_env.benchmark``: the one owner of the protocol's declarations, importable with the envs
alone, with a score a user can compute from metrics of their own (D4RL style)."""

from __future__ import annotations

import ast
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from seat_env import benchmark

ROOT = Path(__file__).resolve().parents[1]


def test_imports_without_the_training_stack():
    code = ("import sys, seat_env.benchmark as b\n"
            "print(sorted(m for m in ('torch', 'stable_baselines3', 'ray', 'train', 'numba') if m in sys.modules))\n"
            "print(b.score('PaperSeat', b.reference_metrics('PaperSeat'))['score'])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split("\n")
    assert out[0] == "[]" and out[1] == "1.0"


def test_the_reference_scores_one_and_a_uniformly_better_policy_its_factor():
    for task in benchmark.OFFICIAL_TASKS:
        ref = benchmark.reference_metrics(task)
        assert benchmark.score(task, ref)["score"] == 1.0
        better = {c: {k: v / 1.5 for k, v in m.items()} for c, m in ref.items()}
        out = benchmark.score(task, better)
        assert out["score"] == pytest.approx(1.5, rel=1e-12)
        assert out["ratios"] == pytest.approx({k: 1.5 for k in benchmark.SCORE_METRICS}, rel=1e-12)
        assert benchmark.score(task, better, failed=True)["score"] == 0.0


def _cells_of_line(line: dict) -> dict:
    """A shipped result line's per-cell metric means, keyed as the benchmark's cells are."""
    return {(float(label.split()[0]) if label.endswith(" kg") else None): metrics
            for label, metrics in line["metrics"].items()}


def test_the_score_of_user_metrics_is_the_shipped_results_score():
    """Every test-split line of the standard sweep: its cells' metrics scored by
    ``benchmark.score`` give the score and ratios the sweep recorded (same reference file)."""
    lines = [json.loads(x) for x in (ROOT / "docs/results/standard/results.jsonl").read_text().splitlines() if x]
    checked = 0
    for line in lines:
        if line.get("status") != "ok" or line["failed"]:
            continue
        out = benchmark.score(line["task"], _cells_of_line(line))
        assert out["score"] == pytest.approx(line["score"], rel=1e-9), line["trial"]
        for k, r in line["ratios"].items():  # None: inf in JSON (a metric of 0 somewhere)
            assert (out["ratios"][k] == math.inf) if r is None else out["ratios"][k] == pytest.approx(r, rel=1e-9)
        checked += 1
    assert checked >= 100


def test_the_shipped_reference_is_the_standard_sweep_s():
    shipped = json.loads((ROOT / "docs/results/standard/reference.json").read_text())
    for task in benchmark.OFFICIAL_TASKS:
        ref = benchmark.reference_metrics(task)
        assert {("null" if k is None else str(k)): m for k, m in ref.items()} == \
            {k: c["metrics"] for k, c in shipped[task].items()}, task


@pytest.mark.parametrize("task", ["PaperSeat", "TruckSeat"])
def test_the_shipped_reference_is_what_smc_qft_gives_now(task):
    """The deterministic tasks' reference cells, evaluated again (one episode per cell)."""
    from train.protocol import cell_means, evaluate_task

    now = cell_means(evaluate_task(task, benchmark.REFERENCE, "test"))
    for cell, metrics in benchmark.reference_metrics(task).items():
        assert now[cell]["metrics"] == pytest.approx(metrics, rel=1e-9), (task, cell)


@pytest.mark.parametrize("call, error", [
    (lambda: benchmark.score("NoSuchTask", {}), "unknown task 'NoSuchTask'"),
    (lambda: benchmark.score("TruckSeat", {50.0: {}, 70.0: {}, 100.0: {}}), r"cell 50.0: missing metric\(s\) \['tracking_rms'"),
    (lambda: benchmark.score("TruckSeat", {55.0: {}, 70.0: {}, 100.0: {}}), "55.0 is a validation cell"),
    (lambda: benchmark.score("TruckSeat", {70.0: {}}), r"lacks the test cell\(s\) \[100.0, 50.0\]"),
    (lambda: benchmark.score("TruckSeat", {}, split="validation"), "covers the test cells only"),
    (lambda: benchmark.score("TruckSeat", {}, split="train"), "unknown split 'train'"),
    (lambda: benchmark.cells("TruckSeat", "nope"), "unknown split 'nope'"),
])
def test_bad_input_is_refused_naming_it(call, error):
    with pytest.raises(ValueError, match=error):
        call()


def test_the_seed_table_is_disjoint_and_the_splits_start_it():
    ranges = sorted(benchmark.SEED_RANGES.values(), key=lambda r: r.start)
    assert all(a.stop <= b.start for a, b in zip(ranges, ranges[1:]))
    assert benchmark.SEED_BASE == {s: benchmark.SEED_RANGES[s].start for s in benchmark.SPLITS}
    top_training_seed = benchmark.TRAIN_SEED_STRIDE * max(benchmark.TRAINING_SEEDS) + 99
    assert top_training_seed in benchmark.SEED_RANGES["training"]


def test_a_report_refuses_lines_of_two_protocol_versions(tmp_path):
    from train import report

    line = json.loads((ROOT / "docs/results/short/results.jsonl").read_text().splitlines()[-1])
    lines = [line, {**line, "trial": "x", "protocol_version": benchmark.PROTOCOL_VERSION + 1}]
    (tmp_path / "results.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))
    with pytest.raises(ValueError, match=r"protocol versions 1 \(1 lines\), 2 \(1 lines\)"):
        report.build_report(tmp_path, n_resamples=10, plots=False)


# ---------------------------------------------------------------------------- one owner
_SEED_STARTS = {r.start for r in benchmark.SEED_RANGES.values() if r.start} | {r.stop for r in benchmark.SEED_RANGES.values()}
#: Where tasks are defined (the envs' own defaults and versions) and where the protocol is.
_OWNERS = {"seat_env/benchmark.py", "seat_env/envs/config.py"}


def _module_level_literals(path: Path):
    """``(line, assigned names, value)`` of every module-level assignment."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, (ast.Assign, ast.AnnAssign)) and node.value is not None:
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names = [n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)]
            yield node.lineno, names, node.value


def test_no_other_module_declares_a_task_list_or_a_seed_range():
    tasks = set(benchmark.OFFICIAL_TASKS)
    found = []
    for path in sorted([*(ROOT / "seat_env").rglob("*.py"), *(ROOT / "train").rglob("*.py"), *(ROOT / "baselines").rglob("*.py")]):
        rel = path.relative_to(ROOT).as_posix()
        if rel in _OWNERS:
            continue
        for line, names, value in _module_level_literals(path):
            strings = [n.value for n in ast.walk(value) if isinstance(n, ast.Constant) and isinstance(n.value, str)]
            ints = [n.value for n in ast.walk(value) if isinstance(n, ast.Constant) and type(n.value) is int]
            if len(tasks & set(strings)) >= 3:
                found.append(f"{rel}:{line}: a list of tasks")
            if any("SEED" in n.upper() for n in names) and set(ints) & _SEED_STARTS:
                found.append(f"{rel}:{line}: a seed range's bound {sorted(set(ints) & _SEED_STARTS)}")
    assert not found, found
