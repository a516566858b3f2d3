"""Smoke tests of the recipes in docs/integrations.md, one per client.

SB3 and Gymnasium run in the default suite. The ones that need other packages (RL Zoo, RLlib,
Ray, CleanRL's script, moviepy) are marked ``integration`` (``pytest -m integration``; not in
the default run) and skip when the package is missing;
CleanRL's ``ppo_continuous_action.py`` is not shipped: point ``CLEANRL_PPO_CONTINUOUS`` at it.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import seat_env
from seat_env.envs import parse_env_id

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"episode_duration": 0.05, "t_reach": 0.0}
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}


# ---------------------------------------------------------------------------- ids
def test_parse_env_id_every_id_form():
    for task in ("PaperSeat", "TruckSeat", "TruckSeatRandom", "TruckSeatRoad", "TruckSeatBump"):
        forms = (f"SeatEnv/{task}-v0", f"seat_env:SeatEnv/{task}-v0")
        assert {parse_env_id(f) for f in forms} == {(f"SeatEnv/{task}-v0", task)}
        assert parse_env_id(task)[1] == task
    for bad in ("SeatEnv/TruckSeat-v9", "seat_env:TruckSeatX", "other:SeatEnv/TruckSeat-v2", ""):
        with pytest.raises(ValueError, match="unknown env"):
            parse_env_id(bad)


def test_module_qualified_id_in_a_fresh_process():
    """Without ``import seat_env`` only the ``seat_env:`` id resolves (what a subprocess worker sees)."""
    code = ("import gymnasium as gym\n"
            "try:\n    gym.make('SeatEnv/TruckSeat-v2')\nexcept gym.error.NamespaceNotFound:\n    print('plain: not found')\n"
            "env = gym.make('seat_env:SeatEnv/TruckSeat-v2', episode_duration=0.002)\n"
            "print(type(env.unwrapped).__name__, env.reset(seed=0)[0].shape)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == ["plain: not found", "SeatEnv (12,)"]


def test_import_registers_without_loading_the_simulation_stack():
    """``import seat_env`` registers every id but loads neither numba, scipy nor torch (the
    simulation modules load on the first ``make``), so registration stays cheap."""
    code = ("import sys, gymnasium as gym, seat_env\n"
            "print(all(i in gym.registry for i in seat_env.envs.REGISTERED_IDS))\n"
            "print(sorted(m for m in ('numba', 'scipy', 'torch', 'seat_env.road') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == ["True", "[]"]


# ---------------------------------------------------------------------------- SB3
def test_sb3_batched_adapter_recipe():
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    from seat_env.envs.sb3 import make_sb3_vec_env

    firsts = [make_sb3_vec_env(name, num_envs=2, seed=0, **SHORT).reset()
              for name in ("TruckSeat", "SeatEnv/TruckSeat-v2", "seat_env:SeatEnv/TruckSeat-v2")]
    assert all(np.array_equal(f, firsts[0]) for f in firsts)
    with pytest.raises(ValueError, match="unknown env 'SeatEnv/TruckSeat-v9'"):
        make_sb3_vec_env("SeatEnv/TruckSeat-v9")
    venv = VecMonitor(make_sb3_vec_env("seat_env:SeatEnv/TruckSeat-v2", num_envs=4, seed=0, **SHORT))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0).learn(256)
    assert model.num_timesteps >= 256 and len(model.ep_info_buffer) > 0


def test_sb3_subprocess_workers_recipe():
    """SubprocVecEnv with spawn: fresh worker processes that never imported seat_env."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env("seat_env:SeatEnv/TruckSeat-v2", n_envs=1, seed=0, env_kwargs=SHORT,
                        vec_env_cls=SubprocVecEnv, vec_env_kwargs={"start_method": "spawn"})
    try:
        model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0).learn(64)
        assert model.num_timesteps >= 64
    finally:
        venv.close()


# ---------------------------------------------------------------------------- RL Zoo files
def test_zoo_hyperparameter_files_are_the_configs():
    import yaml

    from train import zoo

    for algo in zoo.ALGOS:
        shipped = (ROOT / "train" / "zoo" / f"{algo}.yml").read_text(encoding="utf-8")
        assert shipped == zoo.zoo_yaml(algo), f"train/zoo/{algo}.yml is stale: run python -m train.zoo"
        entries = yaml.safe_load(shipped)
        # every registered id, so the official versions (-v2) find theirs too: each version its task's
        assert set(entries) == set(seat_env.envs.REGISTERED_IDS)
        for env_id, entry in entries.items():
            assert entry == entries[env_id.rsplit("-v", 1)[0] + "-v0"], env_id
    with open(ROOT / "train" / "configs" / "ppo_truckseat.yaml", encoding="utf-8") as fh:
        cfg = yaml.safe_load(fh)
    ppo = yaml.safe_load((ROOT / "train" / "zoo" / "ppo.yml").read_text())["SeatEnv/TruckSeatRoad-v2"]
    assert ppo["n_envs"] == cfg["num_envs"] and ppo["gamma"] == cfg["algo_kwargs"]["gamma"]
    assert ppo["policy_kwargs"] == cfg["policy_kwargs"]
    td3 = yaml.safe_load((ROOT / "train" / "zoo" / "td3.yml").read_text())["SeatEnv/TruckSeat-v2"]
    assert td3["vec_env_wrapper"] == [{"train.residual.DecimationVecEnv": {"k": 5}}]
    assert (td3["noise_type"], td3["noise_std"]) == ("normal", 0.1)


# ---------------------------------------------------------------------------- integration
def _run(args, cwd, timeout=540):
    return subprocess.run(args, capture_output=True, text=True, env=ENV, cwd=cwd, timeout=timeout)


@pytest.mark.integration
def test_rl_zoo_trains_with_the_shipped_file(tmp_path):
    pytest.importorskip("rl_zoo3")
    out = _run([sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "SeatEnv/TruckSeat-v2",
                "--gym-packages", "seat_env", "-conf", str(ROOT / "train" / "zoo" / "ppo.yml"),
                "-n", "512", "--env-kwargs", "episode_duration:0.1", "--eval-freq", "-1", "-f", str(tmp_path),
                "--hyperparams", "n_envs:2", "n_steps:128", "batch_size:64", "n_epochs:1", "--seed", "0"],
               cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert f"Loading hyperparameters from: {ROOT / 'train' / 'zoo' / 'ppo.yml'}" in out.stdout
    assert "'gamma': 0.98" in out.stdout and "'log_std_init': -1.0" in out.stdout
    assert list(tmp_path.glob("ppo/SeatEnv-TruckSeat-v2_1/SeatEnv-TruckSeat-v2.zip"))


@pytest.mark.integration
def test_rllib_new_api_stack_on_the_native_vector_env():
    pytest.importorskip("ray.rllib")
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        config = (PPOConfig()
                  .environment("seat_env:SeatEnv/TruckSeat-v2", env_config={"episode_duration": 0.1})
                  .env_runners(num_env_runners=0, num_envs_per_env_runner=8,
                               gym_env_vectorize_mode=gym.VectorizeMode.VECTOR_ENTRY_POINT)
                  .training(train_batch_size_per_learner=800, minibatch_size=200, num_epochs=1))
        algo = config.build_algo()
        try:
            runner_env = algo.env_runner.env.unwrapped
            assert isinstance(runner_env, seat_env.SeatVectorEnv) and runner_env.num_envs == 8
            result = algo.train()
            assert result["env_runners"]["num_env_steps_sampled"] >= 800
            assert result["env_runners"]["num_episodes"] > 0  # 100-step episodes ended and were reported
        finally:
            algo.stop()
    finally:
        ray.shutdown()


@pytest.mark.integration
def test_ray_fan_out_of_evaluate():
    ray = pytest.importorskip("ray")
    from train.evaluate import evaluate

    @ray.remote
    def one(seed: int) -> list[dict]:
        return evaluate("seat_env:SeatEnv/TruckSeat-v2", "smc_qft", episodes=2, seed=seed, env_kwargs=SHORT,
                        progress=False)

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             runtime_env={"env_vars": {"PYTHONPATH": ENV["PYTHONPATH"]}})
    try:
        fanned = [r for rows in ray.get([one.remote(s) for s in (10_000, 10_002)]) for r in rows]
    finally:
        ray.shutdown()
    local = evaluate("seat_env:SeatEnv/TruckSeat-v2", "smc_qft", episodes=4, seed=10_000, env_kwargs=SHORT,
                     progress=False)
    assert [r["seed"] for r in fanned] == [r["seed"] for r in local]
    for a, b in zip(fanned, local):  # bit-identical: episode i depends only on its seed
        timing = {k for k in a["metrics"] if k.startswith("compute_")}  # the controller's run time
        assert timing and {k: v for k, v in a["metrics"].items() if k not in timing} == \
            {k: v for k, v in b["metrics"].items() if k not in timing}


CLEANRL_CHANGE = ("gym.wrappers.TransformObservation(env, lambda obs: np.clip(obs, -10, 10))",
                  "gym.wrappers.TransformObservation(env, lambda obs: np.clip(obs, -10, 10), env.observation_space)")


@pytest.mark.integration
def test_cleanrl_ppo_continuous_action(tmp_path):
    script = os.environ.get("CLEANRL_PPO_CONTINUOUS")
    if not script or not Path(script).is_file():
        pytest.skip("set CLEANRL_PPO_CONTINUOUS to CleanRL's cleanrl/ppo_continuous_action.py")
    pytest.importorskip("tyro")
    pytest.importorskip("torch.utils.tensorboard")
    text = Path(script).read_text(encoding="utf-8")
    assert CLEANRL_CHANGE[0] in text, "CleanRL's script changed: re-check the recipe"
    patched = tmp_path / "ppo_continuous_action.py"
    patched.write_text(text.replace(*CLEANRL_CHANGE), encoding="utf-8")
    out = _run([sys.executable, str(patched), "--env-id", "seat_env:SeatEnv/TruckSeat-v2", "--seed", "1",
                "--total-timesteps", "2048", "--num-envs", "2", "--num-steps", "512", "--num-minibatches", "4",
                "--update-epochs", "1", "--no-cuda"], cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "SPS:" in out.stdout and list(tmp_path.rglob("events.out.tfevents.*"))  # runs/<env id>__.../


@pytest.mark.integration
def test_record_video_plays_in_real_time(tmp_path):
    pytest.importorskip("moviepy")
    pytest.importorskip("matplotlib")
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    from gymnasium.wrappers import RecordVideo

    duration = 0.4  # s: 1 + 400 / 40 = 11 frames at 25 fps
    env = RecordVideo(gym.make("seat_env:SeatEnv/TruckSeat-v2", render_mode="rgb_array_list",
                               episode_duration=duration), str(tmp_path), disable_logger=True)
    assert env.frames_per_sec == 25
    env.reset(seed=0)
    t0 = time.perf_counter()
    while not any(env.step(np.zeros(1, np.float32))[2:4]):
        pass
    assert len(env.recorded_frames) == 11  # frame j shows t = j / 25 s: the episode in real time
    env.close()
    elapsed = time.perf_counter() - t0
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(tmp_path / "rl-video-episode-0.mp4"))
    # moviepy writes floor(duration · fps) frames, and 11 / 25 in floating point is just under 0.44,
    # so the last frame may be dropped (then the file lasts exactly the episode)
    assert frames in (10, 11) and seconds == pytest.approx(frames / 25)
    print(f"one {duration} s episode recorded in {elapsed:.1f} s")
