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
from train.sweep import line_cells

ROOT = Path(__file__).resolve().parents[1]


def test_imports_without_the_training_stack():
    code = ("import sys, seat_env.benchmark as b\n"
            "print(sorted(m for m in ('torch', 'stable_baselines3', 'ray', 'train', 'numba') if m in sys.modules))\n"
            "print(b.score('PaperSeat', b.reference_metrics('PaperSeat'))['score'])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split("\n")
    assert out[0] == "[]" and out[1] == "1.0"


@pytest.mark.parametrize("version", benchmark.VERSIONS)
def test_the_reference_scores_one_and_a_uniformly_better_policy_more(version):
    """Under either version the reference scores 1 and a policy 1.5× better everywhere has ratios
    of 1.5; v1 scores it 1.5 (its geometric mean), v2 above 1 with ``G = l + s·tanh(l/s)``,
    ``l = ln 1.5``; a failed run scores 0."""
    for task in benchmark.PROTOCOL_TASKS[version]:
        ref = benchmark.reference_metrics(task, version)
        assert benchmark.score(task, ref, version=version)["score"] == 1.0
        better = {c: {k: v / 1.5 for k, v in m.items()} for c, m in ref.items()}
        out = benchmark.score(task, better, version=version)
        if version == 1:
            assert out["score"] == pytest.approx(1.5, rel=1e-12)
        else:
            lr, s = math.log(1.5), benchmark.GAIN_SCALE  # G: the worst gain plus the mean softened gain
            assert out["goodness"] == pytest.approx(lr + s * math.tanh(lr / s), rel=1e-12) and out["score"] > 1.0
        assert out["ratios"] == pytest.approx({k: 1.5 for k in benchmark.SCORE_METRICS}, rel=1e-12)
        assert benchmark.score(task, better, failed=True, version=version)["score"] == 0.0


def test_the_score_of_user_metrics_is_the_shipped_results_score():
    """Every test-split line of the standard sweep: its cells' metrics scored by
    ``benchmark.score`` give the score and ratios the sweep recorded (same reference file)."""
    lines = [json.loads(x) for x in (ROOT / "docs/results/standard/results.jsonl").read_text().splitlines() if x]
    checked = 0
    for line in lines:
        if line.get("status") != "ok" or line["failed"]:
            continue
        assert benchmark.protocol_version_of(line) == 1
        out = benchmark.score(line["task"], line_cells(line), version=1)
        assert out["score"] == pytest.approx(line["score"], rel=1e-9), line["trial"]
        for k, r in line["ratios"].items():  # None: inf in JSON (a metric of 0 somewhere)
            assert (out["ratios"][k] == math.inf) if r is None else out["ratios"][k] == pytest.approx(r, rel=1e-9)
        checked += 1
    assert checked >= 100


def test_the_shipped_anchors_are_the_standard_sweep_s():
    """smc_qft's cells are the standard sweep's reference.json, passive's its passive lines."""
    shipped = json.loads((ROOT / "docs/results/standard/reference.json").read_text())
    lines = [json.loads(x) for x in (ROOT / "docs/results/standard/results.jsonl").read_text().splitlines() if x]
    passive = {x["task"]: x for x in lines if x.get("algorithm") == benchmark.NO_CONTROL and x.get("status") == "ok"}
    for task in benchmark.PROTOCOL_TASKS[1]:
        ref = benchmark.reference_metrics(task, 1)
        assert {("null" if k is None else str(k)): m for k, m in ref.items()} == \
            {k: c["metrics"] for k, c in shipped[task].items()}, task
        none = {c: {k: m[k] for k in benchmark.SCORE_METRICS} for c, m in line_cells(passive[task]).items()}
        assert benchmark.no_control_metrics(task, 1) == none, task


@pytest.mark.parametrize("anchor", ["reference", "no_control"])
@pytest.mark.parametrize("task", ["PaperSeat", "TruckSeat"])
def test_the_shipped_anchors_are_what_their_policies_give_now(task, anchor):
    """The deterministic tasks' anchor cells (smc_qft's, passive's), evaluated again (one episode
    per cell)."""
    from train.protocol import cell_means, evaluate_task

    policy, shipped = {"reference": (benchmark.REFERENCE, benchmark.reference_metrics),
                       "no_control": (benchmark.NO_CONTROL, benchmark.no_control_metrics)}[anchor]
    now = cell_means(evaluate_task(task, policy, "test"))
    for cell, metrics in shipped(task).items():
        assert now[cell]["metrics"] == pytest.approx(metrics, rel=1e-9, abs=1e-12), (task, cell)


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


def test_budgets_are_simulated_seconds_alike_for_every_method():
    """Protocol 2's tiers are simulated seconds; a method acting at 200 Hz (decimation 5) gets a
    fifth of the decisions of one at 1 kHz for the same tier, and the standard tier gives every
    method more than the tuning's short tier."""
    period = benchmark.decision_period("TruckSeat")
    for tier, seconds in benchmark.BUDGETS.items():
        fast = benchmark.budget_decisions(seconds, "TruckSeat")
        slow = benchmark.budget_decisions(seconds, "TruckSeat", decimation=5)
        assert fast == round(seconds / period) and slow == round(seconds / (5 * period)), tier
        assert benchmark.budget_decisions(seconds, "TruckSeat", env_kwargs={"control_period": 2 * period}) \
            == round(fast / 2)
    assert benchmark.BUDGETS["standard"] > benchmark.BUDGETS["short"] > benchmark.BUDGETS["smoke"]
    assert benchmark.budget_seconds("short") == benchmark.BUDGETS["short"]
    assert list(benchmark.PROTOCOL_BUDGETS[1]) == list(benchmark.BUDGETS)  # the same tiers


@pytest.mark.parametrize("call, error", [
    (lambda: benchmark.budget_decisions(0.0004, "TruckSeat"), r"0.0004 simulated seconds is no decision at one per "
                                                             r"0.001 s .* on TruckSeat"),
    (lambda: benchmark.budget_decisions(0, "TruckSeat"), "positive finite number, got 0"),
    (lambda: benchmark.budget_decisions(math.inf, "TruckSeat"), "got inf"),
    (lambda: benchmark.budget_decisions("2", "TruckSeat"), "got '2'"),
    (lambda: benchmark.budget_decisions(2.0, "TruckSeat", decimation=0), "decimation must be a positive int, got 0"),
    (lambda: benchmark.budget_decisions(2.0, "TruckSeatMoon"), "unknown env 'TruckSeatMoon'"),
    (lambda: benchmark.budget_seconds("huge"), r"unknown budget tier 'huge'; tiers of protocol 2: \['smoke'"),
    (lambda: benchmark.budget_seconds("short", version=1), "protocol 1's budgets count decisions"),
])
def test_bad_budgets_are_refused_naming_them(call, error):
    with pytest.raises(ValueError, match=error):
        call()


def test_the_seed_table_is_disjoint_and_the_splits_start_it():
    ranges = sorted(benchmark.SEED_RANGES.values(), key=lambda r: r.start)
    assert all(a.stop <= b.start for a, b in zip(ranges, ranges[1:]))
    assert benchmark.SEED_BASE == {s: benchmark.SEED_RANGES[s].start for s in benchmark.ALL_SPLITS}
    top_training_seed = benchmark.TRAIN_SEED_STRIDE * max(benchmark.TRAINING_SEEDS) + 99
    assert top_training_seed in benchmark.SEED_RANGES["training"]


def test_a_report_refuses_lines_of_two_protocol_versions(tmp_path):
    from train import report

    line = json.loads((ROOT / "docs/results/short/results.jsonl").read_text().splitlines()[-1])
    lines = [line, {**line, "trial": "x", "protocol_version": 2}]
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


# ---------------------------------------------------------------------------- the v2 score's properties
V2_TASKS = list(benchmark.OFFICIAL_TASKS)


def _scaled(metrics: dict, factors: dict) -> dict:
    """``metrics`` with each cell's metric ``k`` divided by ``factors.get((cell, k), 1)`` (> 1: better)."""
    return {c: {k: v / factors.get((c, k), 1.0) for k, v in m.items()} for c, m in metrics.items()}


def _counted(task: str):
    """The (cell, metric) pairs the v2 score counts on ``task`` (the saturated peak forces left out)."""
    ref = benchmark.reference_metrics(task)
    out = {(d["cell"], d["metric"]) for d in benchmark.task_score_v2(task, ref)["left_out"]}
    return [(c, k) for c in ref for k in benchmark.SCORE_METRICS if (c, k) not in out]


@pytest.mark.parametrize("task", V2_TASKS)
def test_v2_anchors_the_reference_at_one_and_no_control_at_zero(task):
    assert benchmark.task_score_v2(task, benchmark.reference_metrics(task))["score"] == 1.0
    assert benchmark.task_score_v2(task, benchmark.no_control_metrics(task))["score"] == 0.0


@pytest.mark.parametrize("task", V2_TASKS)
def test_v2_a_loss_of_2x_anywhere_scores_below_one_whatever_the_gains(task):
    """Worse than the reference by 2× on one counted metric of one cell, 1000× better on every
    other: below 1 (v1's capped mean gave such a policy up to its cap)."""
    ref = benchmark.reference_metrics(task)
    for cell, k in _counted(task):
        factors = {(c, m): 1000.0 for c in ref for m in benchmark.SCORE_METRICS}
        factors[cell, k] = 0.5
        assert benchmark.task_score_v2(task, _scaled(ref, factors))["score"] < 1.0, (cell, k)


def test_v1_hid_a_loss_that_v2_shows():
    """The loss v1's compensatory score hid: tracking 8× worse, 2× better on the other three
    metrics, in every cell, scored exactly 1 under v1."""
    ref = benchmark.reference_metrics("TruckSeat")
    factors = {(c, k): (0.125 if k == "tracking_rms" else 2.0) for c in ref for k in benchmark.SCORE_METRICS}
    pol = _scaled(ref, factors)
    v1 = benchmark.task_score({c: {"metrics": m, "failed": False} for c, m in pol.items()},
                              {c: {"metrics": m, "failed": False} for c, m in ref.items()})
    assert v1["score"] == pytest.approx(1.0, rel=1e-12)
    assert benchmark.task_score_v2("TruckSeat", pol)["score"] < 0.5


@pytest.mark.parametrize("task", V2_TASKS)
def test_v2_as_good_everywhere_and_better_somewhere_scores_above_one(task):
    ref = benchmark.reference_metrics(task)
    for cell, k in _counted(task):
        assert benchmark.task_score_v2(task, _scaled(ref, {(cell, k): 1.01}))["score"] > 1.0, (cell, k)


@pytest.mark.parametrize("task", V2_TASKS)
def test_v2_policies_10_percent_apart_everywhere_get_different_scores(task):
    """No cap ties two policies one of which is 10 % better on every metric of every cell: random
    metric sets from far worse than no control to far better than the reference, the better one
    scores strictly higher (the PPO and SAC road runs that v1 tied at its cap included)."""
    import numpy as np

    ref = benchmark.reference_metrics(task)
    rng = np.random.default_rng(7)
    for _ in range(200):
        factors = {(c, k): float(np.exp(rng.uniform(-8.0, 4.0))) for c in ref for k in benchmark.SCORE_METRICS}
        base = _scaled(ref, factors)
        better = _scaled(base, {(c, k): 1.1 for c in ref for k in benchmark.SCORE_METRICS})
        assert benchmark.task_score_v2(task, better)["score"] > benchmark.task_score_v2(task, base)["score"]


def test_v2_leaves_out_a_peak_force_the_reference_saturates():
    """On the bump the reference's peak force sits at the actuator's limit at 70 and 100 kg: the
    policy's peak force there does not move the score; elsewhere it does."""
    task = "TruckSeatBump"
    ref = benchmark.reference_metrics(task)
    out = benchmark.task_score_v2(task, ref)["left_out"]
    saturated = [c for c, m in ref.items() if m["peak_force"] >= benchmark.SATURATION * benchmark.force_limit(task)]
    assert saturated and out == [{"cell": c, "metric": "peak_force"} for c in saturated]
    for c in saturated:
        assert benchmark.task_score_v2(task, _scaled(ref, {(c, "peak_force"): 1.5}))["score"] == 1.0
    free = next(c for c in ref if c not in saturated)
    assert benchmark.task_score_v2(task, _scaled(ref, {(free, "peak_force"): 1.5}))["score"] > 1.0


def test_v2_reports_the_ratios_beside_the_score_and_a_failure_never_above_no_control():
    ref = benchmark.reference_metrics("TruckSeat")
    out = benchmark.task_score_v2("TruckSeat", _scaled(ref, {(c, "awk_rms"): 3.0 for c in ref}))
    assert out["ratios"] == pytest.approx({"tracking_rms": 1, "chattering_energy": 1, "peak_force": 1, "awk_rms": 3})
    assert benchmark.task_score_v2("TruckSeat", ref, failed=True)["score"] == 0.0
    worse = _scaled(ref, {(c, "tracking_rms"): 1e-3 for c in ref})
    assert benchmark.task_score_v2("TruckSeat", worse, failed=True)["score"] < 0.0
