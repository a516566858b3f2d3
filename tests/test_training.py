"""Training pipeline: short SB3 runs on every task, determinism, wrappers, resume, loading."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
yaml = pytest.importorskip("yaml")

import baselines  # noqa: E402
from seat_env import benchmark  # noqa: E402
from seat_env.envs import TASK_IDS  # noqa: E402
from seat_env.envs.sb3 import make_sb3_vec_env  # noqa: E402
from train import agents, training  # noqa: E402
from train.loading import SB3Policy, load_obs_normalizer, restore_vec_normalize  # noqa: E402
from train.residual import DecimationVecEnv, LearnedPolicy, ResidualVecEnv, combine  # noqa: E402

#: A tiny PPO config: 2 envs x 64 steps per update, 0.3 s episodes, evaluation every 128 steps.
TINY = {
    "num_envs": 2,
    "env_kwargs": {"episode_duration": 0.3},
    "normalize": {"obs": True},
    "policy_kwargs": {"net_arch": [16, 16]},
    "algo_kwargs": {"n_steps": 64, "batch_size": 64, "n_epochs": 2},
    "eval": {"freq": 128, "episodes": 2, "seed": 5000, "baseline_reference": None},
    "checkpoint": {"freq": 128},
    "log_formats": ["csv", "tensorboard"],
}


def _train(tmp, env_id="SeatEnv/TruckSeat-v2", steps=256, seed=0, algo="ppo", **over):
    base = TINY if algo == "ppo" else {k: v for k, v in TINY.items() if k != "algo_kwargs"}
    cfg = training.merge_config(base, over)
    return training.train(algo, env_id, cfg, seed=seed, total_timesteps=steps, out_dir=tmp, progress=False, verbose=0)


@pytest.mark.parametrize("env_id", TASK_IDS)
def test_short_training_every_id(tmp_path, env_id):
    best = _train(tmp_path / "run", env_id=env_id, steps=256)
    assert best.is_file()
    out = best.parent
    for name in ("config.yaml", "versions.json", "best_model.json", "final_model.zip",
                 "best_model_vecnormalize.npz", "eval/evaluations.npz"):
        assert (out / name).exists(), name
    assert list((out / "logs" / "run0").glob("events.out.tfevents*"))
    assert (out / "logs" / "run0" / "progress.csv").stat().st_size > 0
    versions = json.loads((out / "versions.json").read_text())
    assert {"python", "seat_env", "stable_baselines3", "torch", "gymnasium", "numpy"} <= set(versions)
    assert training.latest_checkpoint(out)[1] == 256


def test_training_seed_determinism(tmp_path):
    r = []
    for k in range(2):
        _train(tmp_path / f"r{k}", steps=128, seed=3)
        r.append(np.load(tmp_path / f"r{k}" / "eval" / "evaluations.npz")["results"][0])
    np.testing.assert_allclose(r[0], r[1], rtol=0, atol=1e-6)
    _train(tmp_path / "other", steps=128, seed=4)
    assert not np.allclose(np.load(tmp_path / "other" / "eval" / "evaluations.npz")["results"][0], r[0])


def test_config_overrides_and_checks(tmp_path):
    cfg = training.apply_overrides({"a": {"b": 1}}, ["a.b=2.5", "a.c=[64, 64]", "d.e=true", "f=smc"])
    assert cfg == {"a": {"b": 2.5, "c": [64, 64]}, "d": {"e": True}, "f": "smc"}
    with pytest.raises(ValueError):
        training.parse_overrides(["novalue"])
    with pytest.raises(ValueError, match="seed"):
        _train(tmp_path / "x", seed=50)
    with pytest.raises(ValueError, match="eval"):
        _train(tmp_path / "y", eval={"seed": 10_000})
    with pytest.raises(ValueError, match="unknown config"):
        _train(tmp_path / "z", learning_rate=1.0)
    for algo in training.ALGOS:
        for env_id in ("SeatEnv/PaperSeat-v2", "SeatEnv/TruckSeatRandom-v2"):
            cfg = training.load_config(training.default_config_path(algo, env_id))
            assert cfg["algo"] == algo
            training._check_config(training.merge_config(training.DEFAULTS, {k: v for k, v in cfg.items()
                                                                               if k != "algo"}), 0)


def test_decimation_repeats_action():
    k = 4
    seen = []
    inner = make_sb3_vec_env("TruckSeat", num_envs=2, seed=7, episode_duration=0.1)
    orig = inner.step_async
    inner.step_async = lambda a: (seen.append(np.array(a)), orig(a))[1]
    dec = DecimationVecEnv(inner, k)
    ref = make_sb3_vec_env("TruckSeat", num_envs=2, seed=7, episode_duration=0.1)
    dec.reset()
    ref.reset()
    a = np.array([[0.3], [-0.2]], dtype=np.float32)
    obs, rew, done, _ = dec.step(a)
    assert len(seen) == k and all(np.array_equal(s, a) for s in seen)
    total = np.zeros(2, dtype=np.float32)
    for _ in range(k):
        o, r, _, _ = ref.step(a)
        total += r
    np.testing.assert_array_equal(obs, o)
    np.testing.assert_allclose(rew, total, rtol=1e-6)
    # episode end inside a window: 100 steps = 25 windows exactly; ends are reported
    ends = 0
    for _ in range(30):
        _, _, done, infos = dec.step(a)
        ends += int(done.sum())
        assert all("episode_metrics" in infos[i] for i in np.flatnonzero(done))
    assert ends == 2


def test_residual_zero_action_equals_smc_qft():
    n = 3
    env = ResidualVecEnv(make_sb3_vec_env("TruckSeatRandom", num_envs=n, seed=11, episode_duration=0.05),
                         residual_scale=0.2)
    ref = make_sb3_vec_env("TruckSeatRandom", num_envs=n, seed=11, episode_duration=0.05)
    obs_r = env.reset()
    obs_b = ref.reset()
    pol = baselines.make("smc_qft")
    pol.reset(ref.venv.sim.nominal_params(), n)
    start = np.ones(n, dtype=bool)
    for _ in range(120):  # crosses two episode ends (50 steps each)
        base, _ = pol.predict(obs_b, episode_start=start)
        obs_r, _, d_r, _ = env.step(np.zeros((n, 1), np.float32))
        np.testing.assert_array_equal(env.last_action, base)
        obs_b, _, d_b, _ = ref.step(base)
        np.testing.assert_array_equal(obs_r, obs_b)
        np.testing.assert_array_equal(d_r, d_b)
        start = d_b
    assert combine(np.array([0.9]), np.array([1.0]), 0.2)[0, 0] == 1.0
    np.testing.assert_allclose(combine(np.array([0.1]), np.array([-3.0]), 0.2), [[-0.1]], atol=1e-7)


def test_resume_continues_timesteps(tmp_path):
    out = tmp_path / "run"
    _train(out, steps=256)
    assert training.latest_checkpoint(out)[1] == 256
    _train(out, steps=512)
    assert training.latest_checkpoint(out)[1] == 512
    assert json.loads((out / "best_model.json").read_text())["num_timesteps"] == 512
    assert (out / "logs" / "run1" / "progress.csv").exists()
    steps = np.load(out / "eval" / "evaluations.npz")["timesteps"]
    assert steps.tolist() == [128, 256, 384, 512]  # the first attempt's evaluations kept
    meta = json.loads((out / "best_model.json").read_text())
    rollout = TINY["num_envs"] * TINY["algo_kwargs"]["n_steps"]  # PPO: epochs x minibatches per rollout
    per_rollout = TINY["algo_kwargs"]["n_epochs"] * -(-rollout // TINY["algo_kwargs"]["batch_size"])
    assert meta["gradient_steps"] == 512 // rollout * per_rollout  # over both attempts
    period = benchmark.decision_period("SeatEnv/TruckSeat-v2")
    assert meta["decisions"] == 512 and meta["simulated_seconds"] == pytest.approx(512 * period, rel=1e-12)
    curve = training.learning_curve(out)
    assert curve["decisions"] == steps.tolist()
    assert curve["simulated_seconds"] == pytest.approx([t * period for t in steps], rel=1e-12)
    returns = np.load(out / "eval" / "evaluations.npz")["results"].astype(float).mean(axis=1)
    assert curve["mean_return"] == pytest.approx(returns.tolist(), rel=1e-12)
    with pytest.raises(ValueError, match=r"different run .*: seed: 0 -> 1\)"):  # the error names what differs
        _train(out, steps=768, seed=1)


def test_the_last_evaluation_is_at_the_run_s_end_and_its_model_a_best_model_candidate(tmp_path):
    """SB3 evaluates every eval.freq // num_envs steps of each env; PPO ends on a whole rollout, so
    a run of 3 rollouts (384 decisions) evaluated every 160 would end after its last evaluation
    (at 320), and the third rollout's update would never be a candidate for best_model."""
    out = tmp_path / "run"
    _train(out, steps=384, eval={"freq": 160}, checkpoint={"freq": 160})
    z = np.load(out / "eval" / "evaluations.npz")
    assert z["timesteps"].tolist() == [160, 320, 384]  # the periodic two, then one at the end
    returns = z["results"].astype(float).mean(axis=1)
    best = json.loads((out / "best.json").read_text())
    assert best["best_mean_reward"] == pytest.approx(returns.max()) and best["num_timesteps"] == z["timesteps"][returns.argmax()]
    assert training.learning_curve(out)["decisions"] == [160, 320, 384]
    # rerun at its end (nothing left to train): the end is evaluated already, nothing is added
    _train(out, steps=384, eval={"freq": 160}, checkpoint={"freq": 160})
    assert np.load(out / "eval" / "evaluations.npz")["timesteps"].tolist() == [160, 320, 384]
    # a run whose periodic evaluations end at its end gets no extra one
    aligned = tmp_path / "aligned"
    _train(aligned, steps=256)
    assert np.load(aligned / "eval" / "evaluations.npz")["timesteps"].tolist() == [128, 256]


def test_a_run_resumed_at_its_end_is_evaluated_there(tmp_path):
    """A run cut after its last update but before its final evaluation (a checkpoint at its end,
    evaluations short of it) is evaluated at its end when rerun, though nothing is left to train."""
    out = tmp_path / "run"
    _train(out, steps=384, eval={"freq": 1000}, checkpoint={"freq": 128})  # no periodic evaluation at all
    assert np.load(out / "eval" / "evaluations.npz")["timesteps"].tolist() == [384]
    (out / "final_model.zip").unlink()
    (out / "eval" / "evaluations.npz").unlink()
    (out / "best.json").unlink()
    _train(out, steps=384, eval={"freq": 1000}, checkpoint={"freq": 128})
    assert np.load(out / "eval" / "evaluations.npz")["timesteps"].tolist() == [384]
    assert json.loads((out / "best.json").read_text())["num_timesteps"] == 384


def test_a_resumed_run_s_wall_time_counts_every_attempt(tmp_path):
    """best_model.json's ``wall_time_s`` is the run's training over all its attempts: the ledger's
    seconds up to the checkpoint the run resumed from plus the last attempt's; unknown (None) when
    the ledger has no entry for that checkpoint."""
    out = tmp_path / "run"
    _train(out, steps=256, checkpoint={"freq": 128})
    first = json.loads((out / "best_model.json").read_text())
    ledger = json.loads((out / training.WALL_TIME_LEDGER).read_text())
    assert set(ledger) == {"128", "256"} and 0 < ledger["128"] < ledger["256"]
    assert first["wall_time_s"] == first["wall_time_s_last_run"] > 0  # one attempt
    _train(out, steps=512, checkpoint={"freq": 128})
    meta = json.loads((out / "best_model.json").read_text())
    ledger = json.loads((out / training.WALL_TIME_LEDGER).read_text())
    assert set(ledger) == {"128", "256", "384", "512"}
    earlier = meta["wall_time_s"] - meta["wall_time_s_last_run"]
    assert earlier == pytest.approx(ledger["256"], rel=1e-9)  # the first attempt, up to its checkpoint
    assert ledger["512"] > ledger["384"] > ledger["256"]
    (out / training.WALL_TIME_LEDGER).unlink()  # a run from before the ledger
    _train(out, steps=640, checkpoint={"freq": 128})
    meta = json.loads((out / "best_model.json").read_text())
    assert meta["wall_time_s"] is None and meta["wall_time_s_last_run"] > 0
    assert not (out / training.WALL_TIME_LEDGER).exists()  # an unknown total is not recorded


def test_saved_residual_model_loads_and_is_deterministic(tmp_path):
    from train.evaluate import evaluate

    best = _train(tmp_path / "run", steps=128, residual={"enabled": True, "scale": 0.2}, decimation=2)
    pol = agents.load_path(best)
    assert isinstance(pol, LearnedPolicy) and pol.residual["scale"] == 0.2 and pol.decimation == 2
    runs = []
    for _ in range(2):
        env = make_sb3_vec_env("TruckSeat", num_envs=2, seed=10_000, episode_duration=0.1).venv
        obs, info = env.reset(seed=10_000)
        pol.reset(info["nominal_params"], 2)
        acts, start = [], np.ones(2, dtype=bool)
        for _ in range(100):
            a, _ = pol.predict(obs, episode_start=start)
            acts.append(a)
            obs, _, term, trunc, _ = env.step(a)
            start = term | trunc
        runs.append(np.array(acts))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert np.all(np.abs(runs[0]) <= 1.0)
    recs = evaluate("SeatEnv/TruckSeat-v2", pol, 2, 10_000, env_kwargs={"episode_duration": 0.1}, progress=False)
    assert len(recs) == 2 and recs[0]["steps"] == 100


def test_agents_registry():
    names = agents.available()
    assert isinstance(names, list)
    with pytest.raises(ValueError, match="unknown learned agent"):
        agents.resolve("no-such-agent")
    for name in names:
        assert agents.resolve(name).is_file()
        meta = agents.metadata(name)
        assert {"command", "num_timesteps", "wall_time_s", "machine"} <= set(meta)


def test_cli_main(tmp_path, capsys):
    rc = training.main(["--algo", "ppo", "--env", "PaperSeat", "--seed", "2", "--total-timesteps", "128",
                        "--out", str(tmp_path / "cli"), "--no-progress", "--quiet",
                        "--set", "num_envs=2", "--set", "env_kwargs.episode_duration=0.2",
                        "--set", "algo_kwargs={n_steps: 64, batch_size: 64, n_epochs: 1}",
                        "--set", "eval.freq=64", "--set", "eval.episodes=1", "--set", "eval.baseline_reference=null",
                        "--set", "log_formats=[csv]"])
    assert rc == 0
    assert (tmp_path / "cli" / "best_model.zip").is_file()
    assert training.main(["--algo", "ppo", "--env", "NoSuchTask", "--out", str(tmp_path / "bad")]) == 2


def test_simulated_seconds_give_the_budget(tmp_path, capsys):
    """``--simulated-seconds S`` trains round(S / (control_period x decimation)) decisions; with
    ``--total-timesteps`` it is refused, and so is a budget of no decision, before anything is written."""
    period = benchmark.decision_period("PaperSeat")
    seconds = 128 * 2 * period  # 128 decisions of 2 physics steps each
    args = ["--algo", "ppo", "--env", "PaperSeat", "--no-progress", "--quiet", "--set", "num_envs=2",
            "--set", "decimation=2", "--set", "env_kwargs.episode_duration=0.2",
            "--set", "algo_kwargs={n_steps: 64, batch_size: 64, n_epochs: 1}", "--set", "eval.freq=64",
            "--set", "eval.episodes=1", "--set", "eval.baseline_reference=null", "--set", "log_formats=[csv]"]
    assert training.main(args + ["--simulated-seconds", str(seconds), "--out", str(tmp_path / "s")]) == 0
    meta = json.loads((tmp_path / "s" / "best_model.json").read_text())
    assert meta["decisions"] == 128 and meta["decision_period_s"] == pytest.approx(2 * period, rel=1e-12)
    assert meta["simulated_seconds"] == pytest.approx(seconds, rel=1e-12)
    assert yaml.safe_load((tmp_path / "s" / "config.yaml").read_text())["config"]["total_timesteps"] == 128
    with pytest.raises(SystemExit):  # argparse: not allowed with --total-timesteps
        training.main(args + ["--simulated-seconds", "1", "--total-timesteps", "10", "--out", str(tmp_path / "b")])
    assert "not allowed with" in capsys.readouterr().err
    assert training.main(args + ["--simulated-seconds", str(0.4 * period), "--out", str(tmp_path / "z")]) == 2
    assert "no decision" in capsys.readouterr().err and not (tmp_path / "z").exists()
    with pytest.raises(ValueError, match=r"total_timesteps \(10\) or as simulated_seconds \(1.0\), not both"):
        training.train("ppo", "PaperSeat", {}, total_timesteps=10, simulated_seconds=1.0, out_dir=tmp_path / "t")
    assert not (tmp_path / "t").exists()


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_off_policy_smoke_and_resume(tmp_path, algo):
    over = {"algo_kwargs": {"learning_starts": 64, "buffer_size": 2000, "batch_size": 32, "train_freq": 8,
                            "gradient_steps": 1},
            "policy_kwargs": {"net_arch": [16, 16]}, "decimation": 2,
            "checkpoint": {"freq": 128, "save_replay_buffer": True}}
    if algo == "td3":
        over["action_noise"] = {"type": "normal", "std": 0.1}
    out = tmp_path / algo
    _train(out, steps=128, algo=algo, **over)
    assert list((out / "checkpoints").glob("model_replay_buffer_*_steps.pkl"))
    _train(out, steps=512, algo=algo, **over)
    assert training.latest_checkpoint(out)[1] == 512
    # every checkpoint's model stays; of the replay buffers (each the whole buffer) the newest two
    assert [s for _, s in training.checkpoints(out)] == [512, 384, 256, 128]
    assert sorted(p.name for p in (out / "checkpoints").glob("model_replay_buffer_*_steps.pkl")) == [
        "model_replay_buffer_384_steps.pkl", "model_replay_buffer_512_steps.pkl"]
    pol = agents.load_path(out / "best_model.zip")
    assert pol.decimation == 2 and pol.residual is None
    # one gradient step per round of train_freq env steps (x num_envs decisions) once past learning_starts,
    # counted over both attempts
    per_round = over["algo_kwargs"]["train_freq"] * TINY["num_envs"]
    meta = json.loads((out / "best_model.json").read_text())
    assert meta["gradient_steps"] == (512 - over["algo_kwargs"]["learning_starts"]) // per_round


def test_a_finished_run_is_pruned_to_what_a_rerun_reads(tmp_path):
    """prune_finished: a finished off-policy run loses its replay buffers (and, asked, every
    checkpoint but the newest); train() on the folder then resumes at its end, trains nothing
    and returns the same best model; an unfinished run is refused."""
    over = {"algo_kwargs": {"learning_starts": 64, "buffer_size": 2000, "batch_size": 32, "train_freq": 8,
                            "gradient_steps": 1},
            "policy_kwargs": {"net_arch": [16, 16]}, "checkpoint": {"freq": 128, "save_replay_buffer": True}}
    out = tmp_path / "sac"
    best = _train(out, steps=384, algo="sac", **over)
    buffers = list((out / "checkpoints").glob("model_replay_buffer_*_steps.pkl"))
    assert len(buffers) == 2
    size = sum(b.stat().st_size for b in buffers)
    assert training.prune_finished(out) == size > 0
    assert not list((out / "checkpoints").glob("model_replay_buffer_*")) and \
        [s for _, s in training.checkpoints(out)] == [384, 256, 128]
    freed = training.prune_finished(out, keep_checkpoints=False)
    assert freed > 0 and [s for _, s in training.checkpoints(out)] == [384]
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == ["model_384_steps.zip",
                                                                       "model_vecnormalize_384_steps.npz"]
    before = (out / "best_model.zip").read_bytes()
    assert _train(out, steps=384, algo="sac", **over) == best and (out / "best_model.zip").read_bytes() == before
    assert json.loads((out / "best_model.json").read_text())["num_timesteps"] == 384
    (out / "final_model.zip").unlink()
    with pytest.raises(ValueError, match="not a finished run"):
        training.prune_finished(out)


def test_residual_obs_baseline_action_appends_base():
    n = 2
    env = ResidualVecEnv(make_sb3_vec_env("TruckSeatRandom", num_envs=n, seed=13, episode_duration=0.05),
                         residual_scale=0.1, obs_baseline_action=True)
    ref = make_sb3_vec_env("TruckSeatRandom", num_envs=n, seed=13, episode_duration=0.05)
    assert env.observation_space.shape == (ref.observation_space.shape[0] + 1,)
    obs_r = env.reset()
    obs_b = ref.reset()
    pol = baselines.make("smc_qft")
    pol.reset(ref.venv.sim.nominal_params(), n)
    start = np.ones(n, dtype=bool)
    ends = 0
    for _ in range(60):  # crosses one episode end (50 steps)
        base, _ = pol.predict(obs_b, episode_start=start)
        np.testing.assert_array_equal(obs_r[:, :-1], obs_b)
        np.testing.assert_array_equal(obs_r[:, -1:], base)
        assert env.observation_space.contains(obs_r[0])
        obs_r, _, d_r, infos = env.step(np.zeros((n, 1), np.float32))
        obs_b, _, d_b, _ = ref.step(base)
        for i in np.flatnonzero(d_r):
            assert infos[i]["terminal_observation"].shape == env.observation_space.shape
            ends += 1
        start = d_b
    assert ends == n


@pytest.mark.parametrize("obs_base", [False, True])
def test_zero_init_residual_agent_is_smc_qft(tmp_path, obs_base):
    """A zero-initialised residual agent (no learning: lr 0) reproduces smc_qft's episode exactly."""
    from train.evaluate import evaluate

    best = _train(tmp_path / "run", env_id="SeatEnv/TruckSeatRandom-v2", steps=128, zero_init=True,
                  residual={"enabled": True, "scale": 0.2, "obs_baseline_action": obs_base},
                  policy_kwargs={"net_arch": [16, 16], "log_std_init": -2.5},
                  algo_kwargs={"n_steps": 64, "batch_size": 64, "n_epochs": 1, "learning_rate": 0.0})
    pol = agents.load_path(best)
    assert pol.residual["obs_baseline_action"] is obs_base
    kw = {"episode_duration": 1.2, "t_reach": 0.2}
    got = evaluate("SeatEnv/TruckSeatRandom-v2", pol, 2, 10_000, env_kwargs=kw, progress=False)
    ref = evaluate("SeatEnv/TruckSeatRandom-v2", "smc_qft", 2, 10_000, env_kwargs=kw, progress=False)
    for g, r in zip(got, ref):
        for k in ("tracking_rms", "chattering_energy", "peak_force", "awk_rms"):
            assert g["metrics"][k] == pytest.approx(r["metrics"][k], rel=1e-9, abs=1e-12), k
    from stable_baselines3 import PPO

    model = PPO.load(str(best), device="cpu")
    assert float(np.abs(model.policy.action_net.weight.detach().numpy()).max()) == 0.0


def test_learned_policy_matches_training_wrappers(tmp_path):
    """LearnedPolicy (load_path) gives the same actions as the training wrapper chain on the same episode."""

    best = _train(tmp_path / "run", env_id="SeatEnv/TruckSeatRandom-v2", steps=256,
                  residual={"enabled": True, "scale": 0.1, "obs_baseline_action": True})
    pol = agents.load_path(best)
    cfg = training.merge_config(training.DEFAULTS, training.merge_config(
        TINY, {"residual": {"enabled": True, "scale": 0.1, "obs_baseline_action": True}}))
    chain = training.build_vec_env("TruckSeatRandom", cfg, 2, 10_000, {"episode_duration": 0.05})
    chain = restore_vec_normalize(chain, load_obs_normalizer(best.with_name("best_model_vecnormalize.npz")),
                                  training=False)
    res = chain.venv.venv  # VecNormalize -> VecMonitor -> ResidualVecEnv
    assert isinstance(res, ResidualVecEnv)
    obs_n = chain.reset()
    pol.reset(res.venv.venv.sim.nominal_params(), 2)
    start = np.ones(2, dtype=bool)
    for _ in range(80):
        raw_obs = chain.get_original_obs()[:, :-1]  # the env's observation (without the base action)
        a_pol, _ = pol.predict(raw_obs, episode_start=start)
        a_agent, _ = pol.model.predict(obs_n, deterministic=True)
        obs_n, _, done, _ = chain.step(a_agent)
        np.testing.assert_allclose(res.last_action, a_pol, rtol=0, atol=1e-6)
        start = done


@pytest.mark.legacy_id  # the shipped agents were trained and picked on protocol 1's ids
def test_shipped_agents_load_by_name():
    from train.evaluate import evaluate, resolve_policy
    from train.protocol import task_id

    for name in agents.available():
        pol = resolve_policy(f"learned:{name}")
        meta = agents.metadata(name)
        if meta.get("residual"):  # rebuilt as trained: the correction on its baseline
            assert isinstance(pol, LearnedPolicy) and pol.residual["baseline"] == meta["residual"]["baseline"]
        else:  # an agent trained from scratch at 1 kHz is SB3's model behind the observation normaliser
            assert isinstance(pol, SB3Policy) and pol.model.__class__.__name__ == meta["algo"]
        assert meta["env_id"] == task_id(name, 1)  # picked from the published (protocol 1) sweep on its ids
        # small enough to ship in the repo: a residual-SAC zip ([256, 256] actor, two critics, their
        # targets and three Adam states, all SB3's loader needs) is 3.1 MB, a PPO one 0.15 MB
        assert (agents.AGENT_DIR / f"{name}.zip").stat().st_size < 4_000_000
        recs = evaluate(meta["env_id"], pol, 1, 10_000, env_kwargs={"episode_duration": 0.05}, progress=False)
        assert recs[0]["steps"] == 50


def test_stack_frames_matches_vec_frame_stack():
    """``stack_frames`` (LearnedPolicy's history) is SB3's VecFrameStack for 1-D observations."""
    from stable_baselines3.common.vec_env import VecFrameStack

    from train.residual import stack_frames

    k = 3
    env = VecFrameStack(make_sb3_vec_env("TruckSeatRandom", num_envs=2, seed=17, episode_duration=0.01), k)
    raw = make_sb3_vec_env("TruckSeatRandom", num_envs=2, seed=17, episode_duration=0.01)
    got = env.reset()
    o = raw.reset()
    stack = np.zeros((2, o.shape[1] * k), np.float32)
    stack_frames(stack, o, np.ones(2, bool))
    a = np.zeros((2, 1), np.float32)
    for _ in range(25):  # two episode ends (10 steps each)
        np.testing.assert_array_equal(got, stack)
        got, _, _, _ = env.step(a)
        o, _, d, _ = raw.step(a)
        stack_frames(stack, o, d)


def test_frame_stack_config_and_hp_penalty(tmp_path):
    with pytest.raises(ValueError, match="frame_stack"):
        _train(tmp_path / "x", frame_stack=0)
    cfg = training.merge_config(training.DEFAULTS, training.merge_config(
        TINY, {"frame_stack": 4, "residual": {"enabled": True, "obs_baseline_action": True, "hp_penalty": 10.0}}))
    v = training.build_vec_env("TruckSeatRandom", cfg, 2, 0, {"episode_duration": 0.05})
    assert v.observation_space.shape == (4 * 13,)
    ref_cfg = training.merge_config(cfg, {"frame_stack": 1, "residual": {"hp_penalty": 0.0}})
    ref = training.build_vec_env("TruckSeatRandom", ref_cfg, 2, 0, {"episode_duration": 0.05})
    o, o_ref = v.reset(), ref.reset()
    np.testing.assert_array_equal(o[:, -13:], o_ref)
    assert not o[:, :-13].any()  # no history at the episode start
    lower = 0
    for _ in range(60):
        a = np.full((2, 1), 0.0, np.float32)
        o, r, _, _ = v.step(a)
        o_ref, r_ref, _, _ = ref.step(a)
        np.testing.assert_array_equal(o[:, -13:], o_ref)
        assert np.all(r <= r_ref + 1e-6)
        lower += int(np.any(r < r_ref - 1e-9))
    assert lower > 0


def test_lowpass_correction_is_a_first_order_lag_and_restarts_each_episode():
    """``residual.lowpass_hz``: a held agent action reaches the valve through the exact step
    response of ``τ ċ = a − c`` (1 − e^(−t/τ), τ = 1/(2π f)); the filter state is the agent's
    last observation entry and starts at 0 in every episode."""
    f, scale, n_ep = 20.0, 0.05, 30
    cfg = training.merge_config(training.DEFAULTS, training.merge_config(
        TINY, {"residual": {"enabled": True, "scale": scale, "obs_baseline_action": True, "lowpass_hz": f}}))
    v = training.build_vec_env("TruckSeat", cfg, 2, 0, {"episode_duration": n_ep * 1e-3})
    res = v.venv
    assert isinstance(res, ResidualVecEnv) and v.observation_space.shape == (14,)  # 12 + base action + c
    obs = v.reset()
    assert not obs[:, -1].any()
    a = np.array([[1.0], [-0.5]], np.float32)
    tau = 1.0 / (2 * np.pi * f)
    for j in range(1, 2 * n_ep + 1):
        obs, _, done, infos = v.step(a)
        jj = (j - 1) % n_ep + 1  # steps into the current episode
        c = a[:, 0] * (1.0 - np.exp(-jj * 1e-3 / tau))
        np.testing.assert_allclose(res.last_action[:, 0], np.clip(res.last_baseline_action[:, 0] + scale * c, -1, 1),
                                   rtol=0, atol=1e-7)
        if jj == n_ep:
            assert done.all()
            np.testing.assert_allclose([i["terminal_observation"][-1] for i in infos], c, rtol=1e-6)
            assert not obs[:, -1].any()  # the next episode starts at rest
        else:
            assert not done.any()
            np.testing.assert_allclose(obs[:, -1], c, rtol=1e-6)
    with pytest.raises(ValueError, match="lowpass_hz"):
        ResidualVecEnv(make_sb3_vec_env("TruckSeat", num_envs=1, seed=0), lowpass_hz=-1.0)
    with pytest.raises(ValueError, match="lowpass_hz.*'fast'"):
        training.build_vec_env("TruckSeat", training.merge_config(cfg, {"residual": {"lowpass_hz": "fast"}}), 1, 0, {})


@pytest.mark.parametrize("k,lowpass_hz", [(4, 0.0), (1, 20.0)])
def test_frame_stacked_zero_init_residual_is_smc_qft_and_policy_matches_wrappers(tmp_path, k, lowpass_hz):
    """An untrained zero-init frame-stacked (or low-passed) residual agent is smc_qft; a trained
    one's LearnedPolicy (with its own per-env history or filter state) gives the training
    wrappers' actions."""
    from train.evaluate import evaluate

    res_cfg = {"enabled": True, "scale": 0.2, "obs_baseline_action": True, "hp_penalty": 10.0,
               "lowpass_hz": lowpass_hz}
    best = _train(tmp_path / "zi", env_id="SeatEnv/TruckSeatRandom-v2", steps=128, zero_init=True, frame_stack=k,
                  residual=res_cfg, policy_kwargs={"net_arch": [16, 16], "log_std_init": -2.5},
                  algo_kwargs={"n_steps": 64, "batch_size": 64, "n_epochs": 1, "learning_rate": 0.0})
    pol = agents.load_path(best)
    assert isinstance(pol, LearnedPolicy) and pol.frame_stack == k and pol.lowpass_hz == lowpass_hz
    kw = {"episode_duration": 1.2, "t_reach": 0.2}
    got = evaluate("SeatEnv/TruckSeatRandom-v2", pol, 2, 10_000, env_kwargs=kw, progress=False)
    ref = evaluate("SeatEnv/TruckSeatRandom-v2", "smc_qft", 2, 10_000, env_kwargs=kw, progress=False)
    for g, r in zip(got, ref):
        for m in ("tracking_rms", "chattering_energy", "peak_force", "awk_rms"):
            assert g["metrics"][m] == pytest.approx(r["metrics"][m], rel=1e-9, abs=1e-12), m

    # a trained (non-zero) agent: LearnedPolicy == training wrapper chain, across episode ends
    trained = {"enabled": True, "scale": 0.1, "obs_baseline_action": True, "lowpass_hz": lowpass_hz}
    best = _train(tmp_path / "tr", env_id="SeatEnv/TruckSeatRandom-v2", steps=256, frame_stack=k, residual=trained)
    pol = agents.load_path(best)
    assert pol.frame_stack == k
    cfg = training.merge_config(training.DEFAULTS, training.merge_config(TINY, {"frame_stack": k, "residual": trained}))
    chain = training.build_vec_env("TruckSeatRandom", cfg, 2, 10_000, {"episode_duration": 0.05})
    chain = restore_vec_normalize(chain, load_obs_normalizer(best.with_name("best_model_vecnormalize.npz")),
                                  training=False)
    res = chain.venv.venv.venv if k > 1 else chain.venv.venv  # VecNormalize -> VecMonitor -> (VecFrameStack) -> ResidualVecEnv
    assert isinstance(res, ResidualVecEnv)
    obs_n = chain.reset()
    pol.reset(res.venv.venv.sim.nominal_params(), 2)
    start = np.ones(2, dtype=bool)
    d = res.observation_space.shape[0]
    extra = 1 + int(lowpass_hz > 0)  # the base action (and the filter state) after the env's entries
    moved = 0
    for _ in range(130):  # crosses two episode ends (50 steps each)
        raw_obs = chain.get_original_obs()[:, -d:-extra]  # newest frame, the env's own entries
        a_pol, _ = pol.predict(raw_obs, episode_start=start)
        a_agent, _ = pol.model.predict(obs_n, deterministic=True)
        obs_n, _, done, _ = chain.step(a_agent)
        np.testing.assert_allclose(res.last_action, a_pol, rtol=0, atol=1e-6)
        moved += int(np.any(np.abs(res.last_action - res.last_baseline_action) > 1e-7))
        start = done
    assert moved > 0


def test_added_keys_hold_their_defaults():
    """Each key of ADDED_KEYS is in DEFAULTS with the value a run that predates it is resumed as."""
    for key, value in training.ADDED_KEYS.items():
        node = training.DEFAULTS
        for part in key.split("."):
            node = node[part]
        assert node == value, key


def test_a_run_checkpointed_before_an_added_key_resumes(tmp_path):
    """A run whose config.yaml predates an ADDED_KEYS key (as one written before it existed) resumes;
    the same run asking another value of that key is a different run."""
    out = tmp_path / "run"
    _train(out, steps=256)
    record = yaml.safe_load((out / "config.yaml").read_text())
    del record["config"]["residual"]["lowpass_hz"]
    (out / "config.yaml").write_text(yaml.safe_dump(record, sort_keys=False))
    with pytest.raises(ValueError, match=r"different run .*: config\.residual\.lowpass_hz: 0\.0 -> 20\.0\)"):
        _train(out, steps=512, residual={"lowpass_hz": 20.0})
    _train(out, steps=512)
    assert training.latest_checkpoint(out)[1] == 512
    assert yaml.safe_load((out / "config.yaml").read_text())["config"]["residual"]["lowpass_hz"] == 0.0
    record["config"]["eval"]["episodes"] = 3  # any other difference is still refused
    (out / "config.yaml").write_text(yaml.safe_dump(record, sort_keys=False))
    with pytest.raises(ValueError, match=r"different run .*: config\.eval\.episodes: 3 -> 2\)"):
        _train(out, steps=768)


def test_source_revision_names_the_checkout_s_commit(tmp_path):
    """versions.json's seat_env_source: the commit of a git checkout, +dirty once a tracked file
    changes; None for a folder that is not a work tree's top (a wheel, even one inside a repository)."""
    import shutil
    import subprocess

    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    repo = tmp_path / "checkout"
    (repo / "seat_env").mkdir(parents=True)
    (repo / "seat_env" / "__init__.py").write_text("")

    def git(*args):
        return subprocess.run(["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@example.org",
                               *args], check=True, capture_output=True, text=True).stdout.strip()

    assert training.source_revision(repo) is None  # not yet a repository
    git("init", "-q")
    git("add", "seat_env/__init__.py")
    git("commit", "-q", "-m", "first")
    commit = git("rev-parse", "HEAD")
    assert training.source_revision(repo) == commit
    (repo / "untracked.txt").write_text("x")
    assert training.source_revision(repo) == commit  # untracked files are not the package's source
    (repo / "seat_env" / "__init__.py").write_text("x = 1\n")
    assert training.source_revision(repo) == commit + "+dirty"
    (repo / "site" / "pkgs").mkdir(parents=True)
    assert training.source_revision(repo / "site" / "pkgs") is None


def test_a_different_run_s_error_lists_what_differs():
    old = {"seed": 0, "config": {"eval": {"episodes": 2, "freq": 10}, "residual": {}, "gamma": 1}}
    new = {"seed": 0, "config": {"eval": {"episodes": 3, "freq": 10}, "residual": {"lowpass_hz": 20.0}, "gamma": 1.0}}
    assert training._differences(old, new) == ("config.eval.episodes: 2 -> 3; "
                                                "config.residual.lowpass_hz: <absent> -> 20.0")  # 1 == 1.0: same
    many = training._differences({f"k{i}": i for i in range(6)}, {}, limit=4)
    assert many.startswith("k0: 0 -> <absent>; k1: 1 -> <absent>;") and many.endswith("; and 2 more")
    assert training._differences({"config": {"residual": {}}}, {"config": {}}) == "an empty section differs"
