"""seat-env sweep / report: input checks (no Ray), and the smoke sweep with a resume (local Ray)."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from train import sweep
from train.cli import main

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "train" / "sweeps" / "smoke.yaml"


def _write(tmp_path, text):
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return p


BASE = "tasks: [TruckSeat]\nseeds: [0]\ntier: smoke\n"
#: A budget of two rollouts of PPO's shipped config at 1 kHz (16 envs x 256 steps = 4.096 s): the smoke
#: tier's 2 s is less than one, which a sweep refuses for it (PPO trains on whole rollouts)
ROLLOUTS = 8.192
FITS = BASE.replace("tier: smoke", f"budget: {ROLLOUTS}")


@pytest.mark.parametrize("body, needle", [
    ("algorithms: [ppo, dqn]\n", "'dqn'"),
    ("algorithms: [ppo]\nlearning_rate: 3\n", "learning_rate"),
    ("algorithms: [{name: ppo, sett: {}}]\n", "sett"),
    ("algorithms: [{name: smc_qft, budget: 10}]\n", "smc_qft"),
    ("algorithms: [ppo]\ntier: huge\n", "huge"),
    ("algorithms: [ppo]\nbudget: -1.0\n", r"budget must be a positive number \(simulated seconds\), got -1.0"),
    ("algorithms: [ppo]\nbudget: .nan\n", "got nan"),
    ("algorithms: [{name: ppo, budget: true}]\n", r"algorithms\[0\] \(ppo\): budget must be .* got True"),
    ("algorithms: [{name: ppo, set: {total_timesteps: 5000}}]\n", r"\(ppo\): set sets total_timesteps"),
    ("algorithms: [{name: ppo, variants: {long: {total_timesteps: 5000}}}]\n", "variant long sets total_timesteps"),
    ("algorithms: [ppo]\nsplit: train\n", "train"),
    ("algorithms: [ppo]\neval_env_kwargs: {episode_lenght: 1.0}\n", "episode_lenght"),
    ("algorithms: [ppo]\neval_env_kwargs: {episode_duration: -1.0}\n", "episode_duration"),
    ("algorithms: [ppo]\nvalidation_curve: -1\n", r"validation_curve must be an int >= 0 .*got -1"),
    ("algorithms: [ppo]\nvalidation_curve: yes\n", r"validation_curve must be an int >= 0 .*got True"),
])
def test_bad_sweep_files_are_refused_by_name(tmp_path, body, needle):
    with pytest.raises(sweep.SweepError, match=needle):
        sweep.load_sweep(_write(tmp_path, BASE + body))


def test_unequal_budgets_are_refused_naming_the_algorithms_and_budgets(tmp_path):
    """Protocol 2 gives every method the same simulated seconds: a learner whose budget differs
    from the others' is refused, each learner named with its budget and where it comes from."""
    smoke = sweep.benchmark.BUDGETS["smoke"]
    with pytest.raises(sweep.SweepError, match=rf"learners' differ: ppo {smoke:g} s \(tier smoke\), "
                                               r"sac 7 s \(its budget\)"):
        sweep.load_sweep(_write(tmp_path, BASE + "algorithms: [ppo, {name: sac, budget: 7}, smc_qft]\n"))
    with pytest.raises(sweep.SweepError, match=r"ppo 3 s \(its budget\), td3 4 s \(the file's budget\)"):
        sweep.load_sweep(_write(tmp_path, "tasks: [TruckSeat]\nseeds: [0]\nbudget: 4.0\n"
                                          "algorithms: [{name: ppo, budget: 3}, td3]\n"))
    # the same budget everywhere is one budget, whoever gives it
    spec = sweep.load_sweep(_write(tmp_path, BASE + "algorithms: [{name: ppo, budget: 8.192}, {name: sac, budget: 8.192}]\n"))
    assert {t["budget_seconds"] for t in sweep.plan_trials(spec)} == {8.192}


def test_budgets_convert_to_each_trial_s_decisions(tmp_path):
    """One budget of simulated seconds, each trial's decisions from its config's decimation and the
    task's control period: PPO at 1 kHz, SAC at 200 Hz (its config's decimation 5), a decimation or
    control period set in the file."""
    from seat_env.envs import make_config

    seconds = ROLLOUTS
    spec = sweep.load_sweep(_write(tmp_path, FITS + "algorithms: [ppo, sac, {name: td3, set: {decimation: 2}},\n"
                                   "  {name: ppo_residual, set: {env_kwargs.control_period: 0.002}}, smc_qft]\n"))
    trials = {t["algorithm"]: t for t in sweep.plan_trials(spec)}
    period = make_config("TruckSeat").control_period
    sac_decimation = trials["sac"]["base_config"]["decimation"]
    assert sac_decimation > 1
    assert trials["ppo"]["budget"] == round(seconds / period)
    assert trials["sac"]["budget"] == round(seconds / (period * sac_decimation))
    assert trials["td3"]["budget"] == round(seconds / (period * 2))
    assert trials["ppo_residual"]["budget"] == round(seconds / 0.002)
    assert {t["budget_seconds"] for a, t in trials.items() if a != "smc_qft"} == {seconds}
    assert trials["smc_qft"]["budget"] == 0 and trials["smc_qft"]["budget_seconds"] == 0.0
    sweep._check_overrides(list(trials.values()))


def test_a_budget_of_no_decision_is_refused_before_anything_starts(tmp_path, capsys):
    path = _write(tmp_path, BASE.replace("tier: smoke", "budget: 0.0004") + "algorithms: [ppo]\n")
    assert main(["sweep", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "trial ppo/TruckSeat" in err and "0.0004 simulated seconds is no decision" in err
    assert not (tmp_path / "o").exists()


def test_a_protocol_1_sweep_reads_its_budgets_as_decisions(tmp_path):
    """A shipped protocol-1 sweep file is read with version=1 (as ``seat-env report`` reads the
    sweep beside protocol-1 lines): its tiers and budgets count decisions, learners may differ."""
    text = BASE.replace("tier: smoke", "tier: short") + "algorithms: [ppo, {name: sac, budget: 100000}]\n"
    spec = sweep.load_sweep(_write(tmp_path, text), version=1)
    budgets = {t["algorithm"]: (t["budget"], t["budget_seconds"]) for t in sweep.plan_trials(spec)}
    assert budgets == {"ppo": (sweep.benchmark.PROTOCOL_BUDGETS[1]["short"], None), "sac": (100000, None)}
    with pytest.raises(sweep.SweepError, match="learners' differ"):
        sweep.load_sweep(_write(tmp_path, text))
    with pytest.raises(sweep.SweepError, match=r"budget must be a positive int \(decisions\), got 2.5"):
        sweep.load_sweep(_write(tmp_path, BASE + "budget: 2.5\nalgorithms: [ppo]\n"), version=1)
    for shipped in sorted((ROOT / "docs" / "results").glob("*/sweep.yaml")):
        assert sweep.plan_trials(sweep.load_sweep(shipped, version=1)), shipped


def test_unknown_task_and_seed_are_refused(tmp_path):
    with pytest.raises(sweep.SweepError, match="TruckSeatMoon"):
        sweep.load_sweep(_write(tmp_path, "tasks: [TruckSeatMoon]\nseeds: [0]\nalgorithms: [ppo]\n"))
    with pytest.raises(sweep.SweepError, match="99"):
        sweep.load_sweep(_write(tmp_path, "tasks: [TruckSeat]\nseeds: [99]\nalgorithms: [ppo]\n"))


def test_plan_and_bad_training_keys(tmp_path):
    spec = sweep.load_sweep(_write(tmp_path, FITS + "algorithms: [smc_qft, {name: ppo, variants: {a: {}, b: {}}}]\n"))
    trials = sweep.plan_trials(spec)
    assert [t["trial"] for t in trials] == ["smc_qft/TruckSeat", "ppo[a]/TruckSeat/s0", "ppo[b]/TruckSeat/s0"]
    assert trials[0]["budget"] == 0 and trials[1]["budget"] == round(ROLLOUTS / 0.001)
    spec = sweep.load_sweep(_write(tmp_path, FITS + "algorithms: [{name: ppo, set: {num_envs: 0}}]\n"))
    with pytest.raises(sweep.SweepError, match="num_envs"):
        sweep._check_overrides(sweep.plan_trials(spec))


def test_cli_refuses_before_starting(tmp_path, capsys):
    bad = _write(tmp_path, BASE + "algorithms: [ppo, dqn]\n")
    assert main(["sweep", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "dqn" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    other = tmp_path / "busy"
    other.mkdir()
    (other / "keep.txt").write_text("x")
    assert main(["sweep", str(SMOKE), "--out", str(other)]) == 2
    assert "--overwrite" in capsys.readouterr().err and (other / "keep.txt").exists()
    assert main(["sweep", str(SMOKE), "--out", str(tmp_path / "o2"), "--address", "127.0.0.1:1"]) == 2
    assert "cannot reach" in capsys.readouterr().err


def test_smoke_sweep_resumes_and_reports(tmp_path, capsys):
    pytest.importorskip("ray")
    out = tmp_path / "out"
    first = sweep.run_sweep(SMOKE, out, num_cpus=2, stop_after=1, progress=False, shutdown=False)
    assert first["done"] >= 1
    lines1 = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    done1 = {r["trial"] for r in lines1 if r["status"] == "ok"}
    try:
        second = sweep.run_sweep(SMOKE, out, num_cpus=2, progress=False)
    finally:
        import ray

        ray.shutdown()
    assert second["skipped"] == len(done1) and second["failed"] == 0
    lines = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    trials = [r["trial"] for r in lines]
    assert sorted(set(trials)) == ["ppo/PaperSeat/s0", "ppo/PaperSeat/s1", "ppo_residual/PaperSeat/s0",
                                   "ppo_residual/PaperSeat/s1"]
    assert all(trials.count(t) == 1 for t in done1)  # finished trials are not run again
    smoke = sweep.benchmark.BUDGETS["smoke"]
    ppo = yaml.safe_load(SMOKE.read_text())["algorithms"][0]["set"]
    rollout = ppo["num_envs"] * ppo["algo_kwargs.n_steps"]  # decisions per PPO update
    per_rollout = ppo["algo_kwargs.n_epochs"] * -(-rollout // ppo["algo_kwargs.batch_size"])
    every = sweep.protocol.run_schedule(2000)["eval.freq"]  # ten evaluations and checkpoints, the last at the end
    evals = list(range(every, 2001, every))
    assert len(evals) == sweep.protocol.EVALUATIONS_PER_RUN
    for r in lines:
        assert r["status"] == "ok" and r["budget"] == 2000 and r["split"] == "test"
        assert r["budget_seconds"] == smoke and r["decisions"] == 2000  # PaperSeat at 1 kHz, no decimation
        assert r["simulated_seconds"] == pytest.approx(smoke, rel=1e-12)
        curve = r["learning_curve"]
        assert curve["decisions"][-1] == 2000 and set(curve["decisions"]) <= set(evals)
        period = sweep.benchmark.decision_period(r["env_id"])
        assert curve["simulated_seconds"] == pytest.approx([d * period for d in curve["decisions"]], rel=1e-12)
        assert len(curve["mean_return"]) == len(curve["decisions"])
        vc = r["validation_curve"]  # the file's validation_curve: 2 -> 2 of the 10 checkpoints, on validation
        assert vc["decisions"] == [1000, 2000] and all(math.isfinite(x) for x in vc["score"])
        assert vc["simulated_seconds"] == pytest.approx([d * period for d in vc["decisions"]], rel=1e-12)
        assert len(vc["ratios"]) == len(vc["failed"]) == 2
        full = 2000 // rollout * per_rollout  # a trial cut and resumed lost the updates after its checkpoint
        assert (r["gradient_steps"] == full and curve["decisions"] == evals) if r["trial"] in done1 else \
            0 < r["gradient_steps"] <= full
        # protocol 2's score: 0 at no control, below 0 worse than it, as a 2 s policy may be
        assert not r["failed"] and math.isfinite(r["score"]) and r["protocol_version"] == 2
        assert set(r["ratios"]) == {"tracking_rms", "chattering_energy", "peak_force", "awk_rms"}
        assert {"seat_env", "torch"} <= set(r["versions"]) and r["wall_time_s"] > 0
        assert r["wall_time_complete"] is True  # resumed trials too: their earlier training is in the ledger
        assert set(r["metrics"]) == {"50 kg", "70 kg", "100 kg"}
        assert r["chosen_on"] == "a_priori" and r["checkpoint_chosen_on"] == "training_eval" and r["retest_of"] is None
        eps = r["episode_metrics"]["50 kg"]
        assert set(eps) == set(sweep.protocol.SCORE_METRICS) and len(eps["tracking_rms"]) == r["episodes"] // 3
        assert np.mean(eps["tracking_rms"]) == pytest.approx(r["metrics"]["50 kg"]["tracking_rms"], rel=1e-12)
    assert main(["report", str(out), "--resamples", "200"]) == 0
    text = (out / "report" / "report.md").read_text()
    assert "IQM's CI with episode noise" in text and "a_priori, all 4 lines" in text
    assert "ppo_residual" in text and (out / "report" / "performance_profile.png").is_file()
    assert (out / "report" / "learning_curves.png").is_file() and "Protocol 2" in text
    assert (out / "report" / "validation_curves.png").is_file()
    assert list(json.loads((out / "curve_anchors.json").read_text())) == [
        "PaperSeat/validation/x8/" + json.dumps({"episode_duration": 0.5, "t_reach": 0.25}, sort_keys=True)]
    capsys.readouterr()
    assert main(["size", str(out)]) == 2  # its curves are on validation, its lines on test: a budget is a choice
    assert "was evaluated on the 'test' split" in capsys.readouterr().err


@pytest.mark.slow
def test_a_failing_trial_is_recorded_and_the_others_run(tmp_path):
    pytest.importorskip("ray")
    spec = SMOKE.read_text().replace("  - name: ppo_residual\n", "  - name: td3\n    set: {algo_kwargs.no_such_option: 1}\n"
                                     "  - name: ppo_residual\n")
    path = _write(tmp_path, spec)
    res = sweep.run_sweep(path, tmp_path / "out", num_cpus=2, progress=False)
    assert res["failed"] == 2 and res["done"] == 4
    lines = {r["trial"]: r for r in sweep.read_results(tmp_path / "out")}
    for s in (0, 1):
        bad = lines[f"td3/PaperSeat/s{s}"]
        assert bad["status"] == "error" and "no_such_option" in bad["error"]
        assert lines[f"ppo/PaperSeat/s{s}"]["status"] == "ok"
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 1  # the errored ones re-run


SHIPPED_SWEEPS = {"smoke": 4, "short": 3 * 5 * 5 + 6 * 5, "standard": 2 * 5 * 10,
                  "references": 9 * 5,
                  "residual_variants": 2 * 5 * 5 + 5, "residual_standard": 5 * 5 + 5,
                  "residual_history": 5 * 5 + 5, "residual_lowpass": 5 * 5 + 5, "sizing_ppo": 5 * 5}
#: Protocol 1's research sweeps, whose configurations were chosen on test: read under protocol 1.
CHOSEN_ON_TEST = ("residual_variants", "residual_standard", "residual_history", "residual_lowpass")


def test_every_shipped_sweep_file_is_counted():
    assert sorted(p.stem for p in (ROOT / "train" / "sweeps").glob("*.yaml")) == sorted(SHIPPED_SWEEPS)


@pytest.mark.parametrize("name", sorted(SHIPPED_SWEEPS))
def test_shipped_sweep_files_plan(name):
    path = ROOT / "train" / "sweeps" / f"{name}.yaml"
    if name in CHOSEN_ON_TEST:
        with pytest.raises(sweep.SweepError, match="chosen on the test split"):
            sweep.load_sweep(path)
    spec = sweep.load_sweep(path, version=1 if name in CHOSEN_ON_TEST else 2)
    trials = sweep.plan_trials(spec)
    sweep._check_overrides(trials)
    assert len(trials) == SHIPPED_SWEEPS[name]


def test_the_standard_sweep_trains_every_protocol_seed_on_every_official_task():
    from seat_env import benchmark

    from train import tuning

    spec = sweep.load_sweep(ROOT / "train" / "sweeps" / "standard.yaml")
    assert spec["tier"] == "standard" and spec["split"] == "test"
    assert tuple(spec["seeds"]) == benchmark.TRAINING_SEEDS and len(spec["seeds"]) >= 10
    assert sorted(spec["tasks"]) == sorted(benchmark.OFFICIAL_TASKS)
    # every shipped tuning, and nothing else: a method joins when its tuning ships; the references'
    # test runs are docs/results/references, pooled with it at report time
    shipped = json.loads(tuning.LEARNERS_TUNED_PATH.read_text(encoding="utf-8"))["tasks"]
    methods = set.intersection(*(set(shipped[t]) for t in benchmark.OFFICIAL_TASKS))
    assert sorted(e["name"] for e in spec["algorithms"]) == sorted(methods)
    assert all((ROOT / e["tuned"]).resolve() == tuning.LEARNERS_TUNED_PATH.resolve() for e in spec["algorithms"])


def test_the_sizing_sweep_trains_the_shipped_tuning_past_twice_the_standard_tier_on_validation():
    from seat_env import benchmark
    from train import tuning

    spec = sweep.load_sweep(ROOT / "train" / "sweeps" / "sizing_ppo.yaml")
    assert spec["split"] == "validation" and spec["validation_curve"] >= 10  # curves the sizing reads gains off
    assert spec["budget"] >= 2 * benchmark.budget_seconds("standard")
    assert sorted(spec["tasks"]) == sorted(benchmark.OFFICIAL_TASKS)
    shipped = json.loads(tuning.LEARNERS_TUNED_PATH.read_text(encoding="utf-8"))["tasks"]
    for trial in sweep.plan_trials(spec):
        assert trial["overrides"].items() >= shipped[trial["task"]]["ppo"]["config"].items(), trial["trial"]


def test_tasks_option_refuses_a_task_the_file_lacks(tmp_path, capsys):
    assert main(["sweep", str(SMOKE), "--out", str(tmp_path / "o"), "--tasks", "PaperSeatX"]) == 2
    err = capsys.readouterr().err
    assert "PaperSeatX" in err and "not tasks of" in err and not (tmp_path / "o").exists()
    assert main(["sweep", str(SMOKE), "--out", str(tmp_path / "o"), "--algorithms", "sac"]) == 2
    err = capsys.readouterr().err
    assert "'sac'" in err and "not algorithms of" in err and not (tmp_path / "o").exists()


def test_run_order_puts_references_first_then_seed_by_seed():
    spec = sweep.load_sweep(ROOT / "train" / "sweeps" / "short.yaml")
    order = sweep.run_order(sweep.plan_trials(spec))
    kinds = [t["kind"] for t in order]
    assert kinds == sorted(kinds, key=lambda k: k != "reference") and kinds.count("reference") == 6 * 5
    seeds = [t["seed"] for t in order if t["kind"] == "learned"]
    assert seeds == sorted(seeds)
    first = [t["trial"] for t in order if t["kind"] == "learned"][:3 * 5]  # seed 0 of every algorithm x task
    assert len({t.split("/")[0] for t in first}) == 3 and len({t.split("/")[1] for t in first}) == 5


@pytest.mark.slow
def test_address_runs_the_sweep_on_an_existing_cluster(tmp_path):
    """``--address HOST:PORT`` runs the smoke sweep on a Ray cluster started apart (``ray start
    --head``, as docs/protocol.md tells a user), and the results land on the driver's ``--out``."""
    import os
    import shutil
    import signal
    import socket
    import subprocess
    import sys
    import tempfile
    import time

    pytest.importorskip("ray")
    ray_cli = shutil.which("ray") or str(Path(sys.executable).with_name("ray"))
    with socket.socket() as s:  # a free port for the head's GCS
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    temp_dir = tempfile.mkdtemp(prefix="ray_", dir="/tmp")  # short: Ray's socket paths have a length limit
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    head = subprocess.Popen([ray_cli, "start", "--head", f"--port={port}", "--num-cpus=2", "--include-dashboard=false",
                             f"--temp-dir={temp_dir}", "--block"], env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                assert head.poll() is None and time.monotonic() < deadline, "ray start --head did not come up"
                time.sleep(1)
        out = tmp_path / "out"
        run = subprocess.run([sys.executable, "-m", "train.cli", "sweep", str(SMOKE), "--out", str(out),
                              "--address", f"127.0.0.1:{port}", "--no-progress"], cwd=ROOT, env=env,
                             capture_output=True, text=True, timeout=900)
        assert run.returncode == 0, run.stderr[-3000:]
        lines = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
        assert sorted(r["trial"] for r in lines) == ["ppo/PaperSeat/s0", "ppo/PaperSeat/s1",
                                                     "ppo_residual/PaperSeat/s0", "ppo_residual/PaperSeat/s1"]
        assert all(r["status"] == "ok" for r in lines)
    finally:
        os.killpg(head.pid, signal.SIGTERM)  # --block: the head stops the Ray processes it started
        try:
            head.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)
        shutil.rmtree(temp_dir, ignore_errors=True)


def test_eta_comes_from_each_methods_own_wall_times():
    """A sweep's reference trials take seconds and its learners minutes: the ETA prices each
    remaining trial by the finished ones of its method and budget, and says what it cannot price."""
    def trial(algo, seed, budget, variant="default", wall=None):
        t = {"trial": f"{algo}/T/s{seed}", "algorithm": algo, "variant": variant, "budget": budget}
        return t if wall is None else {**t, "status": "ok", "wall_time_s": wall}

    timed = [trial("smc_qft", None, 0, None, 30.0), trial("ppo", 0, 300_000, wall=300.0),
             trial("ppo", 1, 300_000, wall=500.0), trial("ppo", 2, 50_000, wall=60.0),
             trial("ppo", 3, 300_000, "conservative", 100.0),
             # a resumed trial whose earlier training time is unknown prices nothing
             {**trial("ppo", 7, 300_000, wall=20.0), "wall_time_complete": False}]
    remaining = [trial("ppo", s, 300_000) for s in (4, 5, 6)] + [trial("sac", 0, 300_000), trial("smc_qft", None, 0, None)]
    seconds, untimed = sweep.remaining_seconds(timed, remaining, workers=2)
    assert seconds == pytest.approx((3 * 400.0 + 30.0) / 2)  # the 50k and the variant's runs price nothing here
    assert untimed == 1
    assert sweep._fmt_remaining(seconds, untimed) == "ETA > 10m15s (+ 1 run not priced: no finished run of its method, no tuning cost)"
    assert sweep._fmt_remaining(*sweep.remaining_seconds(timed, remaining[:3], workers=1)) == "ETA 20m00s"


def test_a_second_sweep_on_an_out_in_use_is_refused_and_a_dead_one_holds_nothing(tmp_path):
    """One sweep per ``--out``: while a process holds ``OUT/.sweep.lock`` a second ``run_sweep``
    refuses before it starts Ray or touches the folder, naming the holder; a holder killed with
    SIGKILL leaves the lock free (the OS releases it)."""
    import signal
    import subprocess
    import sys

    out = tmp_path / "out"
    held = sweep._lock_out(out)
    (out / sweep.RESULTS).write_text("")
    (out / "sweep.yaml").write_bytes(SMOKE.read_bytes())  # the same sweep: resumable, but running
    with pytest.raises(sweep.SweepError, match=r"in use by another seat-env sweep \(pid \d+ on .*, since "):
        sweep.run_sweep(SMOKE, out, num_cpus=2, progress=False)
    assert sorted(p.name for p in out.iterdir()) == [sweep.LOCK, sweep.RESULTS, "sweep.yaml"]  # nothing written
    held.close()
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time\nfrom pathlib import Path\n"
                               "from train import sweep\nlock = sweep._lock_out(Path(sys.argv[1]))\nprint('held', flush=True)\n"
                               "time.sleep(600)\n", str(out)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(sweep.SweepError, match=f"pid {holder.pid} "):
            sweep._lock_out(out)
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=30)
    sweep._lock_out(out).close()  # the dead process holds nothing


def test_a_report_pools_two_commits_only_when_told(tmp_path):
    from train import report

    line = json.loads((ROOT / "docs/results/short/results.jsonl").read_text().splitlines()[-1])
    lines = [{**line, "trial": f"{line['trial']}-{c}", "versions": {**line["versions"], "seat_env_source": c}}
             for c in ("aaaa", "bbbb+dirty", None)]
    (tmp_path / "results.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))
    with pytest.raises(ValueError, match=r"trials of 2 commits of seat_env \(aaaa \(1\), bbbb\+dirty \(1\)\).*--allow-mixed"):
        report.build_report(tmp_path, n_resamples=100, plots=False)
    assert report.build_report(tmp_path, n_resamples=100, plots=False, allow_mixed=True)["markdown"]
    assert main(["report", str(tmp_path), "--no-plots", "--resamples", "100"]) == 2
    assert main(["report", str(tmp_path), "--no-plots", "--resamples", "100", "--allow-mixed"]) == 0


KILL_SWEEP = """name: kill
tier: smoke
budget: 30
split: test
tasks: [PaperSeat]
seeds: [0]
eval_env_kwargs: {episode_duration: 0.5, t_reach: 0.25}
algorithms:
  - name: ppo
    set: {num_envs: 4, env_kwargs.episode_duration: 0.5, algo_kwargs.n_steps: 250, algo_kwargs.batch_size: 250,
          algo_kwargs.n_epochs: 2, eval.episodes: 1, eval.env_kwargs.episode_duration: 0.5, log_formats: [csv]}
"""


@pytest.mark.slow
def test_a_killed_worker_s_trial_resumes_and_the_sweep_finishes(tmp_path):
    """SIGKILL the Ray worker of a running trial once it has checkpointed: Ray Tune runs the trial
    again (``TRIAL_RETRIES``), its training resumes from the checkpoint, and the sweep ends with the
    trial's one ok line at its full budget."""
    import signal
    import threading
    import time

    psutil = pytest.importorskip("psutil")
    pytest.importorskip("ray")
    path = tmp_path / "kill.yaml"
    path.write_text(KILL_SWEEP)
    out = tmp_path / "out"
    (trial,) = [t["trial"] for t in sweep.plan_trials(sweep.load_sweep(path))]
    ckpt = sweep.trial_dir(out, trial) / "checkpoints"
    killed: dict = {}

    def kill_after_first_checkpoint():
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline and not killed:
            if ckpt.is_dir() and any(ckpt.glob("model_*_steps.zip")):
                for p in psutil.process_iter(["cmdline"]):
                    if "ImplicitFunc" in " ".join(p.info["cmdline"] or ()):  # the trainable's actor
                        killed.update(pid=p.pid, at=time.time(), checkpoints=len(list(ckpt.glob("model_*.zip"))))
                        p.send_signal(signal.SIGKILL)
                        break
            time.sleep(0.2)

    killer = threading.Thread(target=kill_after_first_checkpoint, daemon=True)
    killer.start()
    res = sweep.run_sweep(path, out, num_cpus=1, progress=False)
    killer.join(timeout=5)
    assert killed, "the trial's worker was never found running"
    lines = [json.loads(x) for x in (out / sweep.RESULTS).read_text().splitlines() if x]
    mine = [r for r in lines if r["trial"] == trial]
    assert res["done"] >= 1 and len(mine) == 1 and mine[0]["status"] == "ok"
    assert mine[0]["decisions"] >= mine[0]["budget"] == 30_000  # trained to its budget after the kill
    # killed mid-training: a checkpoint before the kill, and the next attempt's after it
    times = sorted(p.stat().st_mtime for p in ckpt.glob("model_*_steps.zip"))
    assert times[0] < killed["at"] < times[-1]


def test_every_training_algorithm_plans_as_a_sweep_entry(tmp_path):
    from train.algorithms import ALGOS
    from train.training import DEFAULTS, apply_overrides, load_config, merge_config, default_config_path

    spec = sweep.load_sweep(_write(tmp_path, FITS + f"algorithms: [{', '.join(ALGOS)}]\n"))
    trials = sweep.plan_trials(spec)
    assert [t["sb3_algo"] for t in trials] == list(ALGOS)
    for t in trials:  # each at the same simulated seconds, converted with its own config's decimation
        cfg = apply_overrides(merge_config(DEFAULTS, load_config(default_config_path(t["sb3_algo"], "SeatEnv/TruckSeat-v2"))), {})
        assert t["budget"] == round(ROLLOUTS / (1e-3 * cfg["decimation"]))


def test_an_on_policy_budget_is_the_whole_rollouts_within_the_tier_never_more(tmp_path):
    """PPO trains on whole rollouts (16 envs x 256 steps): at 50 Hz the short tier's 250 s are 3.05
    of them, so it gets 3 (245.76 s) where SAC gets its 12 500 decisions (250 s), never 4 (327.68 s,
    31 % more experience than the others); less than one rollout is refused, naming the rollout."""
    short = sweep.benchmark.BUDGETS["short"]
    spec = sweep.load_sweep(_write(tmp_path, BASE.replace("tier: smoke", "tier: short") +
                                   "algorithms: [{name: ppo, set: {decimation: 20}}, {name: sac, set: {decimation: 20}},\n"
                                   "  {name: ppo_residual, set: {decimation: 20}}]\n"))
    budgets = {t["algorithm"]: t["budget"] for t in sweep.plan_trials(spec)}
    assert budgets == {"ppo": 3 * 4096, "sac": round(short / 0.02), "ppo_residual": 3 * 4096}
    assert short - 4096 * 0.02 < budgets["ppo"] * 0.02 <= short
    with pytest.raises(sweep.SweepError, match=r"trial ppo/TruckSeat: 2 simulated seconds is less than one ppo rollout "
                                               r"of this config \(num_envs 16 x n_steps 256 = 4096 decisions = 4.096 s\)"):
        sweep.plan_trials(sweep.load_sweep(_write(tmp_path, BASE + "algorithms: [ppo]\n")))


def test_a_learner_spends_the_same_simulated_seconds_at_random_and_remembers_as_many_whatever_its_interval(tmp_path):
    """SAC's config warms up for 5 000 decisions and keeps 200 000 at 200 Hz (25 s and 1 000 s): a
    trial at 1 kHz or 50 Hz holds those seconds (counted in decisions, 2 % of the short tier's
    250 s at 1 kHz, 40 % at 50 Hz), one at the config's interval or setting the span itself keeps
    its decisions, and PPO (no such span) is left as it was."""
    spec = sweep.load_sweep(_write(tmp_path, BASE.replace("tier: smoke", "tier: short") +
                                   "algorithms: [ppo, sac, {name: sac, variants: {fast: {decimation: 1}, slow: {decimation: 20},\n"
                                   "  own: {decimation: 20, algo_kwargs.learning_starts: 100}}}, {name: td3, set: {decimation: 20}}]\n"))
    by = {(t["algorithm"], t["variant"]): t for t in sweep.plan_trials(spec)}
    for (name, variant), t in by.items():
        period = sweep.benchmark.decision_period(sweep.protocol.task_id(t["task"]),
                                                 t["overrides"].get("decimation", t["base_config"]["decimation"]))
        base_period = sweep.benchmark.decision_period(sweep.protocol.task_id(t["task"]), t["base_config"]["decimation"])
        for key in sweep.protocol.EXPERIENCE_SPANS:
            declared = t["base_config"]["algo_kwargs"].get(key.split(".")[1])
            if declared is None:
                assert key not in t["overrides"], (name, variant)  # PPO: nothing to hold
            elif variant == "own" and key.endswith("learning_starts"):
                assert t["overrides"][key] == 100  # the file's own count is the file's
            else:
                held = t["overrides"].get(key, declared)
                assert held * period == pytest.approx(declared * base_period, rel=1e-12), (name, variant, key)
    assert by[("sac", "fast")]["overrides"]["algo_kwargs.learning_starts"] == 25_000
    assert by[("sac", "slow")]["overrides"]["algo_kwargs.learning_starts"] == 1_250
    assert by[("td3", "default")]["overrides"]["algo_kwargs.learning_starts"] == 2_500  # 50 s of the 250, not 200
    assert "algo_kwargs.learning_starts" not in by[("sac", "default")]["overrides"]


def test_an_estimate_prices_a_tuned_learner_by_its_tuning_trial_and_runs_nothing(tmp_path, capsys):
    """Before a sweep has a finished run, a tuned learner's trials are priced by the tuning trial of
    the chosen configuration, scaled to the sweep's simulated seconds; a finished run of the method
    in --out then prices the rest, and a method with neither says it is not priced."""
    chosen = {"algo_kwargs.learning_rate": 1e-4, "decimation": 5}
    rows = [{"config": {"decimation": 1}, "score": 0.1, "failed": False, "simulated_seconds": 2.0, "wall_time_s": 900.0},
            {"config": chosen, "score": 0.4, "failed": False, "simulated_seconds": 2.0, "decisions": 400,
             "gradient_steps": 8, "wall_time_s": 30.0}]
    entry = {"config": chosen, "validation_score": 0.4, "trials": 2, "space": {}, "rows": rows, "split": "validation",
             "protocol_version": 2, "default": {"score": 0.3, "failed": False}, "chosen": "search", "search": "tpe"}
    tuned = tmp_path / "tuned.json"
    tuned.write_text(json.dumps({"PaperSeat": {"ppo": entry, "sac": {**entry, "rows": rows[:1]}}}))
    spec = tmp_path / "s.yaml"
    spec.write_text(f"tasks: [PaperSeat]\nseeds: [0, 1, 2]\nbudget: 40.96\nalgorithms:\n  - {{name: ppo, tuned: {tuned}}}\n"
                    f"  - {{name: sac, tuned: {tuned}}}\n  - smc_qft\n")
    est = sweep.estimate(spec, workers=2)
    seconds = 40.96  # two of PPO's rollouts at the chosen decision interval (5 ms)
    assert est["methods"]["ppo"] == {"trials": 3, "priced": 3, "seconds": pytest.approx(3 * 30.0 * seconds / 2.0)}
    # sac's chosen configuration has no recorded cost (tuned before costs were recorded)
    assert est["methods"]["sac"]["priced"] == 0 and est["methods"]["smc_qft"]["priced"] == 0
    assert est["untimed"] == 4 and est["seconds"] == pytest.approx(3 * 30.0 * seconds / 2.0 / 2)
    out = tmp_path / "out"
    out.mkdir()
    (trial, *_) = [t for t in sweep.plan_trials(sweep.load_sweep(spec)) if t["algorithm"] == "ppo"]
    (out / sweep.RESULTS).write_text(json.dumps({"trial": trial["trial"], "status": "ok", "algorithm": "ppo",
                                                 "variant": "default", "budget": trial["budget"],
                                                 "wall_time_s": 10.0}) + "\n")
    est = sweep.estimate(spec, out, workers=1, algorithms=["ppo"])
    assert est["finished"] == 1 and est["methods"] == {"ppo": {"trials": 2, "priced": 2, "seconds": 20.0}}
    assert main(["sweep", str(spec), "--estimate", "--num-cpus", "2"]) == 0
    text = capsys.readouterr().out
    assert "s.yaml: 7 trials to run" in text and "(+ 4 runs not priced" in text
    assert not any(tmp_path.glob("*/.sweep.lock")) and sorted(p.name for p in out.iterdir()) == [sweep.RESULTS]
    assert main(["sweep", str(spec)]) == 2 and "--out DIR is required" in capsys.readouterr().err


def test_every_learner_is_evaluated_and_checkpointed_at_the_same_simulated_times(tmp_path):
    """Its best model is chosen among as many training-time evaluations whatever its decision
    interval: ten, one at every tenth of the budget in simulated seconds (counted in decisions, a
    1 kHz learner had twenty times as many as one at 50 Hz); a file may not set them per method."""
    spec = sweep.load_sweep(_write(tmp_path, BASE.replace("tier: smoke", "tier: short") +
                                   "algorithms: [ppo, {name: sac, set: {decimation: 20}}, {name: td3, set: {decimation: 1}}]\n"))
    for t in sweep.plan_trials(spec):
        period = sweep.benchmark.decision_period(sweep.protocol.task_id(t["task"]), t["overrides"].get(
            "decimation", t["base_config"]["decimation"]))
        for key in ("eval.freq", "checkpoint.freq"):
            every = t["overrides"][key] * period  # simulated seconds between evaluations
            assert t["budget"] // t["overrides"][key] == sweep.protocol.EVALUATIONS_PER_RUN, t["trial"]
            assert every == pytest.approx(t["budget"] * period / 10, abs=period), t["trial"]
    with pytest.raises(sweep.SweepError, match=r"algorithms\[0\] \(sac\): set sets \['eval.freq'\]; a trial is "
                                               r"evaluated and checkpointed at every 1/10 of its budget"):
        sweep.load_sweep(_write(tmp_path, BASE + "algorithms: [{name: sac, set: {eval.freq: 1000}}]\n"))
