"""train.select: the pick is made on the validation scores, and the sidecar states the distribution."""

import json

import numpy as np
import pytest

from seat_env import benchmark
from train import select as S
from train.sweep import trial_dir


def _sweep(tmp_path, test_scores):
    out = tmp_path / "sweep"
    lines = []
    for seed, score in enumerate(test_scores):
        trial = f"ppo_residual/TruckSeat/s{seed}"
        d = trial_dir(out, trial)
        d.mkdir(parents=True)
        (d / "best_model.zip").write_bytes(f"model {seed}".encode())
        (d / "best_model_vecnormalize.npz").write_bytes(f"norm {seed}".encode())
        (d / "best_model.json").write_text(json.dumps({"algo": "PPO", "seed": seed}))
        lines.append({"status": "ok", "trial": trial, "algorithm": "ppo_residual", "variant": "default",
                      "task": "TruckSeat", "seed": seed, "budget": 50000, "score": score, "failed": False,
                      "ratios": {"tracking_rms": score}, "config": {}, "versions": {}, "wall_time_s": 1.0,
                      "protocol_version": benchmark.PROTOCOL_VERSION})
    (out / "results.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))
    return out


def test_the_pick_is_the_best_validation_run_not_the_best_test_run(tmp_path):
    out = _sweep(tmp_path, [1.2, 0.9, 1.0])
    # validation scores (cached as validation_scores stores them): seed 1 is best on validation,
    # seed 0 on test; the pick must be seed 1
    tag = S.validation_tag("TruckSeat")
    # the validation cells' seat masses, not the test's, and the protocol version's episodes
    assert tag == "v2:validation[55.0x8,75.0x8,95.0x8]" and S.validation_tag("TruckSeat", 1) == \
        "validation[55.0x1,75.0x1,95.0x1]"
    cache = {f"reference/TruckSeat/{tag}": {"reference": {"75.0": {}}, "no_control": {"75.0": {}}}}
    for seed, v in enumerate([0.95, 1.05, 1.05]):
        cache[f"ppo_residual/TruckSeat/s{seed}/{tag}"] = {"score": v, "ratios": {}, "failed": False}
    (out / S.SELECTION).write_text(json.dumps(cache))
    rows = S.validation_scores(out, "ppo_residual", "TruckSeat", progress=False)
    assert [r["seed"] for r in rows] == [0, 1, 2]
    assert S.select(rows)["seed"] == 1  # ties go to the lower seed
    agents = tmp_path / "agents"
    S.ship(out, "TruckSeat", "ppo_residual", rows, agent_dir=agents)
    assert (agents / "TruckSeat.zip").read_bytes() == b"model 1"
    assert (agents / "TruckSeat_vecnormalize.npz").read_bytes() == b"norm 1"
    meta = json.loads((agents / "TruckSeat.json").read_text())
    sel = meta["selection"]
    assert sel["chosen_seed"] == 1 and sel["test_score_of_chosen"] == 0.9
    assert [r["test_score"] for r in sel["per_seed"]] == [1.2, 0.9, 1.0]
    iqm, lo, hi = sel["test_score_across_seeds"]["IQM"]
    assert lo <= iqm <= hi and iqm == pytest.approx(np.mean([1.2, 0.9, 1.0]), abs=0.15)
    assert meta["algo"] == "PPO" and meta["sweep"]["trial"] == "ppo_residual/TruckSeat/s1"
    assert {"command", "wall_time_s", "machine", "seed"} <= set(meta)  # what train.agents' readers expect


def test_a_seed_that_fails_on_validation_is_not_picked_over_one_that_finishes():
    rows = [{"seed": 0, "validation_score": 0.0, "validation_failed": True},
            {"seed": 1, "validation_score": -0.4, "validation_failed": False}]
    assert S.select(rows)["seed"] == 1  # a failure's 0 is not better than a finished run's -0.4


def test_no_runs_is_an_error_naming_them(tmp_path):
    out = _sweep(tmp_path, [1.0])
    with pytest.raises(ValueError, match="no finished 'sac' runs on 'TruckSeat'"):
        S.validation_scores(out, "sac", "TruckSeat", progress=False)
    assert S.main([str(out), "--algorithm", "sac", "--tasks", "TruckSeat"]) == 2


def test_a_variant_is_selected_apart_from_the_default_runs(tmp_path):
    out = _sweep(tmp_path, [1.0, 1.0])
    lines = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    extra = []
    for seed in (0, 1):
        trial = f"ppo_residual[small]/TruckSeat/s{seed}"
        d = trial_dir(out, trial)
        d.mkdir(parents=True)
        (d / "best_model.zip").write_bytes(f"small {seed}".encode())
        (d / "best_model.json").write_text(json.dumps({"algo": "PPO", "seed": seed}))
        extra.append({**lines[seed], "trial": trial, "variant": "small", "score": 0.5})
    (out / "results.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines + extra))
    tag = S.validation_tag("TruckSeat")
    cache = {f"reference/TruckSeat/{tag}": {"reference": {"75.0": {}}, "no_control": {"75.0": {}}}}
    for r in lines + extra:
        cache[f"{r['trial']}/{tag}"] = {"score": 1.0, "ratios": {}, "failed": False}
    (out / S.SELECTION).write_text(json.dumps(cache))
    small = S.validation_scores(out, "ppo_residual", "TruckSeat", progress=False, variant="small")
    assert [r["trial"] for r in small] == ["ppo_residual[small]/TruckSeat/s0", "ppo_residual[small]/TruckSeat/s1"]
    assert [r["test_score"] for r in small] == [0.5, 0.5]
    default = S.validation_scores(out, "ppo_residual", "TruckSeat", progress=False)
    assert [r["trial"] for r in default] == ["ppo_residual/TruckSeat/s0", "ppo_residual/TruckSeat/s1"]
    with pytest.raises(ValueError, match=r"ppo_residual\[big\]"):
        S.validation_scores(out, "ppo_residual", "TruckSeat", progress=False, variant="big")
