"""The optional learners of seat-env train: sb3-contrib's TQC / RecurrentPPO (extra ``contrib``) and
SBX's SAC / TD3 / TQC / CrossQ (extra ``sbx``): configs, the missing-extra error, a tiny run each
with checkpoint, resume and reload (skipped where the package is not installed)."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("yaml")

from train import training  # noqa: E402

ADDED = ("tqc", "recurrent_ppo", "sbx_sac", "sbx_td3", "sbx_tqc", "sbx_crossq")

#: A tiny run: 2 envs, 0.3 s episodes, a checkpoint (with replay buffer) every 128 decisions.
TINY = {"num_envs": 2, "env_kwargs": {"episode_duration": 0.3}, "normalize": {"obs": True},
        "policy_kwargs": {"net_arch": [16, 16]},
        "eval": {"freq": 128, "episodes": 1, "seed": 5000, "baseline_reference": None},
        "checkpoint": {"freq": 128, "save_replay_buffer": True}, "log_formats": ["csv"]}
OFF_POLICY_KWARGS = {"learning_starts": 64, "buffer_size": 2000, "batch_size": 32, "train_freq": 8, "gradient_steps": 1}
ON_POLICY_KWARGS = {"n_steps": 64, "batch_size": 64, "n_epochs": 2}


def tiny(algo):
    kwargs = ON_POLICY_KWARGS if algo in training.ON_POLICY else OFF_POLICY_KWARGS
    return training.merge_config(TINY, {"algo_kwargs": kwargs})


def test_every_algo_is_offered_with_its_extra():
    assert set(ADDED) < set(training.ALGOS)
    for algo in training.ALGOS:
        module, cls, extra = training.ALGO_SOURCES[algo]
        assert extra in ("learn", "contrib", "sbx")
        assert (module == "sbx") == (algo in training.JAX_ALGOS)


@pytest.mark.parametrize("algo", ADDED)
@pytest.mark.parametrize("env_id", ["TruckSeat", "PaperSeat"])
def test_default_configs_exist_and_pass_the_checks(algo, env_id):
    path = training.default_config_path(algo, env_id)
    cfg = training.load_config(path)
    assert cfg["algo"] == algo, path
    got_algo, _, _, merged = training._run_config(algo, env_id, cfg, 0, None, None)
    assert got_algo == algo and merged["total_timesteps"] > 0
    # derived from the SB3 family config: the same budget, envs, decimation and evaluation
    family = "ppo" if algo in training.ON_POLICY else ("td3" if algo.endswith("td3") else "sac")
    base = training.load_config(training.default_config_path(family, env_id))
    for key in ("total_timesteps", "num_envs", "decimation", "normalize", "eval", "checkpoint"):
        assert cfg[key] == base[key], (path, key)


@pytest.mark.parametrize("algo, module, extra", [("sbx_sac", "sbx", "sbx"), ("tqc", "sb3_contrib", "contrib")])
def test_a_missing_extra_is_named_and_nothing_written(tmp_path, capsys, monkeypatch, algo, module, extra):
    monkeypatch.setitem(sys.modules, module, None)  # importing it now raises ImportError, as if not installed
    out = tmp_path / "run"
    rc = training.main(["--algo", algo, "--env", "TruckSeat", "--out", str(out), "--no-progress", "--quiet"])
    assert rc == 2
    err = capsys.readouterr().err
    assert f"algo {algo!r} needs the {extra!r} extra" in err and f"seat_env[{extra}]" in err
    assert not out.exists()


@pytest.mark.parametrize("algo", ["sbx_sac", "sbx_td3"])
def test_a_zero_initialised_sbx_residual_agent_starts_at_its_baseline(tmp_path, algo):
    """zero_init on SBX: the actor's mean layer zeroed (TD3's target actor too), so before any
    update the agent's deterministic correction is 0 on every observation, as the torch
    learners' is (tests/test_training.py); without it the actor's correction is not 0."""
    pytest.importorskip("sbx")
    obs = np.random.default_rng(0).normal(size=(16, 12)).astype(np.float32)

    def correction(zero_init: bool) -> float:
        cfg = training.merge_config(tiny(algo), {"zero_init": zero_init, "residual": {"enabled": True, "scale": 0.2}})
        out = tmp_path / f"{algo}_{zero_init}"
        training.train(algo, "SeatEnv/TruckSeat-v2", cfg, total_timesteps=64, out_dir=out, progress=False, verbose=0)
        model = training._algo_class(algo).load(str(out / "final_model.zip"), device="cpu")  # learning_starts 64: no update
        if algo == "sbx_td3":  # the target actor's mean layer (the last of net_arch [16, 16] + 1)
            kernel = model.policy.actor_state.target_params["params"]["Dense_2"]["kernel"]
            assert (float(np.abs(np.asarray(kernel)).max()) == 0.0) == zero_init
        return float(np.abs(model.predict(obs, deterministic=True)[0]).max())

    assert correction(True) == 0.0 and correction(False) > 0.0


@pytest.mark.parametrize("algo", ADDED)
def test_tiny_run_checkpoints_resumes_and_reloads(tmp_path, algo):
    module, _, _ = training.ALGO_SOURCES[algo]
    pytest.importorskip(module)
    out = tmp_path / algo
    cfg = tiny(algo)
    if algo == "recurrent_ppo":
        cfg["policy"] = "MlpLstmPolicy"
    training.train(algo, "SeatEnv/TruckSeat-v2", cfg, total_timesteps=128, out_dir=out, progress=False, verbose=0)
    assert [s for _, s in training.checkpoints(out)] == [128]
    training.train(algo, "SeatEnv/TruckSeat-v2", cfg, total_timesteps=256, out_dir=out, progress=False, verbose=0)
    assert [s for _, s in training.checkpoints(out)] == [256, 128]
    meta = json.loads((out / "best_model.json").read_text())
    assert meta["num_timesteps"] == 256 and meta["algo"] == algo.upper()
    assert (out / "logs" / "run1" / "progress.csv").exists()  # the second call resumed, not restarted
    buffers = sorted(p.name for p in (out / "checkpoints").glob("model_replay_buffer_*_steps.pkl"))
    assert buffers == ([] if algo in training.ON_POLICY else
                       ["model_replay_buffer_128_steps.pkl", "model_replay_buffer_256_steps.pkl"])
    versions = json.loads((out / "versions.json").read_text())
    assert versions[module]
    model = training._algo_class(algo).load(str(out / "final_model.zip"), device="cpu")
    assert model.num_timesteps == 256
    obs = np.zeros((1, model.observation_space.shape[0]), dtype=np.float32)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (1, 1) and np.all(np.abs(action) <= 1.0)


def test_cli_trains_an_sbx_agent(tmp_path):
    pytest.importorskip("sbx")
    out = tmp_path / "cli"
    rc = training.main(["--algo", "sbx_td3", "--env", "PaperSeat", "--total-timesteps", "128", "--out", str(out),
                        "--no-progress", "--quiet", "--set", "num_envs=2", "--set", "env_kwargs.episode_duration=0.2",
                        "--set", "algo_kwargs={learning_starts: 64, batch_size: 32, buffer_size: 1000, train_freq: 8,"
                                 " gradient_steps: 1}", "--set", "policy_kwargs={net_arch: [16, 16]}",
                        "--set", "eval.freq=64", "--set", "eval.episodes=1", "--set", "eval.baseline_reference=null",
                        "--set", "log_formats=[csv]"])
    assert rc == 0 and (out / "best_model.zip").is_file()
