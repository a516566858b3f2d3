"""seat-env evaluate / compare / list end to end (short episodes: the whole file runs in well under a minute)."""

from __future__ import annotations

import importlib.util
import json
import math

import gymnasium as gym
import numpy as np
import pytest

import baselines
import seat_env
from seat_env.metrics import mean_ci95
from train import compare as cmp
from train.protocol import task_id
from train.cli import main, parse_set
from train.evaluate import evaluate, resolve_policy, to_jsonable
from train.formatting import below_rounding, format_half_width

REQUIRED = ("tracking_rms", "tracking_max", "peak_force", "chattering_energy", "awk_rms", "vdv", "max_stroke",
            "compute_mean_us", "compute_max_us")
SHORT = {"episode_duration": 0.3, "t_reach": 0.1}


def _lines(path):
    with open(path, encoding="utf-8") as fh:
        return [json.loads(line) for line in fh if line.strip()]


def test_cli_evaluate_writes_json_lines(tmp_path, capsys):
    out = tmp_path / "ev.jsonl"
    rc = main(["evaluate", "--env", "SeatEnv/TruckSeat-v2", "--policy", "smc_qft", "--episodes", "2", "--seed",
               "10000", "--out", str(out), "--set", "episode_duration=0.3", "--set", "t_reach=0.1",
               "--set", "seat_mass=100", "--no-progress"])
    assert rc == 0
    lines = _lines(out)
    assert len(lines) == 2
    for i, rec in enumerate(lines):
        assert rec["env_id"] == "SeatEnv/TruckSeat-v2"
        assert rec["env_kwargs"] == {"episode_duration": 0.3, "t_reach": 0.1, "seat_mass": 100}
        assert rec["policy"] == "smc_qft"
        assert rec["seed"] == 10000 + i and rec["episode"] == i
        assert rec["package_version"] == seat_env.__version__
        assert rec["steps"] == 300 and rec["terminated"] is False
        for k in REQUIRED:
            assert isinstance(rec["metrics"][k], float) and math.isfinite(rec["metrics"][k]), k
        assert rec["metrics"]["compute_mean_us"] > 0
    printed = capsys.readouterr().out
    assert "tracking_rms" in printed and "SeatEnv/TruckSeat-v2" in printed


def test_vector_episode_equals_single_env_with_its_seed():
    kwargs = dict(SHORT)
    recs = evaluate("SeatEnv/TruckSeatRandom-v2", "smc_qft", episodes=2, seed=10_000, env_kwargs=kwargs,
                    progress=False)
    env = gym.make("SeatEnv/TruckSeatRandom-v2", **kwargs)
    policy = baselines.make("smc_qft", env)
    obs, info = env.reset(seed=10_001)
    policy.reset(info["nominal_params"], 1)
    done = False
    while not done:
        action, _ = policy.predict(obs[None, :])
        obs, _, term, trunc, info = env.step(action[0])
        done = term or trunc
    single = info["episode_metrics"]
    for k in ("tracking_rms", "awk_rms", "chattering_energy", "peak_force"):
        assert recs[1]["metrics"][k] == pytest.approx(single[k], rel=1e-9), k
    # randomised task: the two seeds give different episodes
    assert recs[0]["metrics"]["tracking_rms"] != recs[1]["metrics"]["tracking_rms"]


class _InterruptAfter:
    """smc_qft that raises KeyboardInterrupt after ``calls`` predict calls (simulates Ctrl-C)."""

    name = "interrupting"

    def __init__(self, calls: int):
        self.inner = baselines.make("smc_qft")
        self.calls = calls
        self.n = 0

    def reset(self, nominal_params, n_envs=1):
        self.inner.reset(nominal_params, n_envs)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.n += 1
        if self.n > self.calls:
            raise KeyboardInterrupt
        return self.inner.predict(obs, state, episode_start, deterministic)


def test_interrupted_evaluate_keeps_finished_chunks(tmp_path):
    out = tmp_path / "ev.jsonl"
    n_steps = 300
    with pytest.raises(KeyboardInterrupt):
        evaluate("SeatEnv/PaperSeat-v2", _InterruptAfter(n_steps + 10), episodes=6, seed=10_000, env_kwargs=SHORT,
                 out=out, num_envs=2, progress=False)
    lines = _lines(out)
    assert [r["episode"] for r in lines] == [0, 1]
    assert [r["seed"] for r in lines] == [10_000, 10_001]
    assert all(r["policy"] == "interrupting" for r in lines)
    assert all(math.isfinite(r["metrics"]["tracking_rms"]) for r in lines)


def test_chunks_seed_like_one_batch():
    one = evaluate("SeatEnv/TruckSeatRandom-v2", "passive", episodes=3, seed=10_000, env_kwargs=SHORT, progress=False)
    chunked = evaluate("SeatEnv/TruckSeatRandom-v2", "passive", episodes=3, seed=10_000, env_kwargs=SHORT,
                       num_envs=2, progress=False)
    for a, b in zip(one, chunked):
        assert a["seed"] == b["seed"]
        assert a["metrics"]["awk_rms"] == pytest.approx(b["metrics"]["awk_rms"], rel=1e-12)


def test_record_trace():
    recs = evaluate("SeatEnv/TruckSeat-v2", "smc_qft", episodes=2, seed=10_000, env_kwargs=SHORT, progress=False,
                    record_trace=True)
    tr = recs[0]["trace"]
    for k in ("t", "x_h", "x_hd", "tracking_error", "actuator_force", "seat_accel", "x_s", "excitation_freq_hz"):
        assert tr[k].shape == (300,), k
    assert tr["t"][-1] == pytest.approx(0.3)
    assert np.sqrt(np.mean(tr["tracking_error"][tr["t"] >= 0.1 - 1e-12] ** 2)) == pytest.approx(
        recs[0]["metrics"]["tracking_rms"], rel=1e-6)
    assert "trace" not in recs[1]


def test_cli_compare_end_to_end(tmp_path, capsys):
    out = tmp_path / "cmp"
    rc = main(["compare", "--out", str(out), "--tasks", "PaperSeat", "TruckSeatRandom", "--policies", "smc_qft",
               "passive", "--episodes", "2", "--episode-duration", "0.3", "--masses", "70", "--format", "json",
               "--no-progress"])
    assert rc == 0
    printed = json.loads(capsys.readouterr().out)
    lines = _lines(out / "episodes.jsonl")
    assert len(lines) == 2 * 2 * 2
    for rec in lines:
        assert {"env_id", "env_kwargs", "policy", "seed", "episode", "package_version", "metrics"} <= set(rec)
        assert rec["seed"] in cmp.EVAL_SEEDS[:2]
        for k in REQUIRED:
            assert k in rec["metrics"], k
    # the mass sweep is skipped on TruckSeatRandom (mass drawn per episode)
    assert {r["env_id"] for r in lines} == {task_id("PaperSeat"), task_id("TruckSeatRandom")}  # the official ids
    assert all("seat_mass" not in r["env_kwargs"] for r in lines if r["env_id"] == task_id("TruckSeatRandom"))
    assert all(r["env_kwargs"]["seat_mass"] == 70 for r in lines if r["env_id"] == task_id("PaperSeat"))
    summary = json.loads((out / "summary.json").read_text())
    rows = summary["rows"]
    assert rows == printed
    assert {r["metric"] for r in rows} == set(cmp.HEADLINE_METRICS)
    n_checked = 0
    for r in rows:
        vals = [e["metrics"][r["metric"]] for e in lines
                if e["env_id"] == r["env_id"] and e["policy"] == r["policy"]
                and e["env_kwargs"].get("seat_mass") == r["seat_mass"]]
        vals = [v for v in vals if v is not None]
        if not vals:
            continue
        mean, half = mean_ci95(vals)
        assert r["mean"] == pytest.approx(mean, rel=1e-12, abs=0)
        assert r["ci95"] == pytest.approx(half, rel=1e-12, abs=1e-300)
        if r["policy"] == "smc_qft" and r["mean"] not in (0, None):
            assert r["ratio"] == 1.0
            n_checked += 1
    assert n_checked >= 10
    md = (out / "summary.md").read_text()
    assert "| smc_qft |" in md and "(1×)" in md and task_id("TruckSeatRandom") in md
    for png in ("bars_PaperSeat.png", "bars_TruckSeatRandom.png", "traces_PaperSeat.png"):
        assert (out / png).stat().st_size > 1000, png


def test_compare_markdown_ratio_and_ci():
    recs = [{"env_id": "SeatEnv/TruckSeat-v2", "env_kwargs": {"seat_mass": 70}, "policy": p,
             "metrics": {"tracking_rms": v, "vdv": None}}
            for p, vals in (("smc_qft", [1.0, 2.0, 3.0]), ("smc", [4.0, 5.0, 6.0])) for v in vals]
    rows = cmp.summarize_records(recs, ("tracking_rms", "vdv"))
    by = {(r["policy"], r["metric"]): r for r in rows}
    assert by[("smc_qft", "tracking_rms")]["ratio"] == 1.0
    assert by[("smc", "tracking_rms")]["ratio"] == pytest.approx(2.5)
    assert by[("smc", "tracking_rms")]["ci95"] == pytest.approx(mean_ci95([4, 5, 6])[1])
    assert math.isnan(by[("smc", "vdv")]["mean"]) and by[("smc", "vdv")]["n"] == 0
    md = cmp.markdown_tables(rows)
    assert "| smc | 5 ± 2.48 (2.5×) | — |" in md
    csv_text = cmp.rows_to_csv(rows)
    assert csv_text.splitlines()[0] == "task,env_id,seat_mass,policy,metric,unit,n,mean,ci95,ratio"


def test_compare_prints_no_floating_point_noise_as_an_interval():
    """A half width below the mean's last printed digit prints as ``± 0``; a block whose every
    cell is so (a deterministic task's episodes) says so once and prints no ±."""
    noise = [1e-19 * k for k in range(3)]
    recs = [{"env_id": env_id, "env_kwargs": {"seat_mass": 70}, "policy": p, "metrics": {"tracking_rms": v + d}}
            for env_id, vals in (("SeatEnv/PaperSeat-v2", {"smc_qft": 4.13e-05, "smc": 2.58e-05}),
                                 ("SeatEnv/TruckSeat-v2", {"smc_qft": 318.0, "smc": 2.0}))
            for p, v in vals.items() for d in (noise if env_id.endswith("PaperSeat-v2") or p == "smc_qft"
                                               else [0.0, 1.0, 2.0])]
    md = cmp.markdown_tables(cmp.summarize_records(recs, ("tracking_rms",)))
    paper, truck = md.split("### ")[1:3]
    assert "deterministic" in paper and "±" not in paper.split("\n", 1)[1]
    assert "| smc_qft | 4.13e-05 (1×) |" in paper and "e-19" not in md and "e-13" not in md
    assert "deterministic" not in truck
    assert "| smc_qft | 318 ± 0 (1×) |" in truck and f"| smc | 3 ± {mean_ci95([2.0, 3.0, 4.0])[1]:.3g} (" in truck
    assert format_half_width(3.0, float("nan")) == "—"  # n = 1: undefined, not zero
    assert below_rounding(999.6, 0.6) and not below_rounding(1.23, 0.006) and below_rounding(1.23, 0.004)


def test_plan_runs_and_seeds():
    runs = cmp.plan_runs(cmp.TASKS, ["smc_qft"], full=True)
    assert ("TruckSeatRandom", None, "smc_qft") in runs
    assert sum(1 for t, _, _ in runs if t == "TruckSeatRandom") == 1
    assert {m for t, m, _ in runs if t == "TruckSeat"} == set(cmp.MASSES)
    quick = cmp.plan_runs(cmp.TASKS, ["smc_qft"])
    assert {m for t, m, _ in quick if t == "TruckSeatRoad"} == {70.0}
    assert min(cmp.EVAL_SEEDS) == 10_000 and cmp.EVAL_SEEDS[:3] == (10_000, 10_001, 10_002)


def test_transmissibility_of_scaled_signal():
    t = np.arange(0, 5, 1e-3)
    f = 0.1 + 9.9 * np.abs(np.sin(2 * np.pi * t))
    floor = np.sin(2 * np.pi * np.cumsum(f) * 1e-3)
    T = cmp.transmissibility({"t": t, "excitation_freq_hz": f, "seat_accel": 0.5 * floor, "floor_accel": floor})
    ok = np.isfinite(T["ratio"])
    assert ok.sum() >= 8
    np.testing.assert_allclose(T["ratio"][ok], 0.5, rtol=1e-12)


def test_list_prints_tasks_policies_metrics(capsys):
    assert main(["list"]) == 0
    text = capsys.readouterr().out
    for env_id in seat_env.TASK_IDS:
        assert env_id in text
    assert len(seat_env.TASK_IDS) == 5
    for name in baselines.available():
        assert name in text
    assert "tracking_rms" in text and "m/s^1.75" in text


def test_unknown_policy_is_a_clear_error(capsys):
    rc = main(["evaluate", "--env", "SeatEnv/TruckSeat-v2", "--policy", "no_such_policy", "--episodes", "1",
               "--no-progress"])
    assert rc != 0
    err = capsys.readouterr().err
    assert "no_such_policy" in err and "smc_qft" in err
    with pytest.raises(ValueError, match="no_such_policy"):
        evaluate("SeatEnv/TruckSeat-v2", "no_such_policy", 1, 10_000, progress=False)
    with pytest.raises(ValueError, match="no_such_policy"):
        cmp.run_compare(None, policies=["no_such_policy"], tasks=["PaperSeat"])


def test_unknown_learned_agent_is_a_clear_error():
    # without train.agents: "no learned agents are shipped"; with it: its resolve() names the agent
    with pytest.raises(ValueError, match="foo"):
        resolve_policy("learned:no_such_agent_foo")


def test_parse_set_and_json_nan():
    assert parse_set(["seat_mass=100", "road_class=D", "sensor_noise=true", "excitation_kwargs={\"speed\": 5}"]) == {
        "seat_mass": 100, "road_class": "D", "sensor_noise": True, "excitation_kwargs": {"speed": 5}}
    with pytest.raises(ValueError, match="key=value"):
        parse_set(["oops"])
    assert to_jsonable({"a": float("nan"), "b": np.float64(2.0), "c": [np.inf]}) == {"a": None, "b": 2.0, "c": [None]}


def test_forwarding_subcommands(capsys):
    assert main(["qft", "--help"]) == 0
    assert "QFT" in capsys.readouterr().out
    for name, module in (("reproduce", "train.reproduce"), ("train", "train.training")):
        if importlib.util.find_spec(module) is None:
            assert main([name]) == 2
            assert module in capsys.readouterr().err


def test_sb3_model_file(tmp_path):
    sb3 = pytest.importorskip("stable_baselines3")
    env = gym.make("SeatEnv/PaperSeat-v2", **SHORT)
    model = sb3.PPO("MlpPolicy", env, n_steps=64, batch_size=32, seed=0, device="cpu")
    path = tmp_path / "agent.zip"
    model.save(path)
    for spec in (f"sb3:{path}", str(path)):
        recs = evaluate("SeatEnv/PaperSeat-v2", spec, episodes=2, seed=10_000, env_kwargs=SHORT, progress=False)
        assert recs[0]["policy"] == spec
        assert math.isfinite(recs[0]["metrics"]["tracking_rms"])
    from train.loading import sb3_algo_of

    assert sb3_algo_of(path) == "PPO"
    sac = sb3.SAC("MlpPolicy", env, buffer_size=100, learning_starts=10, seed=0, device="cpu")
    sac.save(tmp_path / "sac.zip")
    assert sb3_algo_of(tmp_path / "sac.zip") == "SAC"
    assert type(resolve_policy(f"sb3:{tmp_path / 'sac.zip'}").model).__name__ == "SAC"
    # a training run's sidecar (train.training writes <stem>.json): residual on smc_qft
    (tmp_path / "agent.json").write_text(json.dumps({"algo": "PPO", "decimation": 2,
                                                     "residual": {"baseline": "smc_qft", "scale": 0.1}}))
    pol = resolve_policy(str(path))
    assert type(pol).__name__ == "LearnedPolicy" and pol.decimation == 2
    recs = evaluate("SeatEnv/PaperSeat-v2", str(path), episodes=2, seed=10_000, env_kwargs=SHORT, progress=False)
    assert math.isfinite(recs[0]["metrics"]["tracking_rms"])
