"""Train agents on the seat tasks (``seat-env train``; see docs/training.md): SB3's PPO / SAC / TD3,
sb3-contrib's TQC and RecurrentPPO (extra ``contrib``), SBX's SAC / TD3 / TQC / CrossQ on JAX
(extra ``sbx``; :data:`ALGO_SOURCES`).

::

    seat-env train --algo ppo --env TruckSeat --config train/configs/ppo_truckseat.yaml \\
        --seed 0 --total-timesteps 200000 --out runs/ppo_truckseat_s0 --set residual.enabled=true

Everything a run needs is in one nested config dict (the YAML file merged over
:data:`DEFAULTS`, then the ``--set key.sub=value`` overrides, values parsed as YAML). The output
folder holds::

    config.yaml            exact merged config (+ algo, env id, seed, budget)
    versions.json          python, seat_env (and seat_env_source, its git commit), stable_baselines3,
                           torch, gymnasium, numpy, platform
    best_model.zip         best model of the periodic evaluation (EvalCallback)
    best_model_vecnormalize.npz   its normalisation statistics (when normalising; plain arrays)
    best_model.json        how to rebuild the policy (decimation, residual, normalisation), and
                           the training wall time over all attempts (wall_time_s) and of the
                           last one (wall_time_s_last_run)
    wall_time.json         training seconds up to each checkpoint, over all attempts
    final_model.zip (+ final_model_vecnormalize.npz)
    checkpoints/model_<steps>_steps.zip (+ model_vecnormalize_<steps>_steps.npz, replay buffer)
    eval/evaluations.npz   evaluation history;  baseline_reference.json  smc_qft on the eval seeds
    logs/run<k>/           progress.csv + TensorBoard events of each (re)start

Every model, statistics, replay-buffer and sidecar file is written to a temporary file in its
folder and renamed into place (``train.atomic``): a kill leaves the old file or the new one.

Seeds: the training env ``i`` starts from seed ``100·seed + i`` (``seed`` in 0..49, so at most
100 envs per seed and all training seeds < 5000); evaluation episodes use the fixed held-out
seeds ``eval.seed + j`` in [5000, 10000), the same at every evaluation; ``seat-env evaluate``
uses seeds ≥ 10000, so the three sets are disjoint. The torch / numpy / random seeds are set
with SB3's ``set_random_seed(seed)``.

Re-running with the same ``--out`` after an interruption resumes from the newest readable
checkpoint (model, normalisation statistics and, for SAC/TD3, the replay buffer when saved;
an unreadable checkpoint is skipped with a warning) with ``reset_num_timesteps=False``. Budgets (``total_timesteps``) count agent decisions summed over
envs (SB3's ``num_timesteps``); with ``decimation: k`` each decision is ``k`` physics steps.
``simulated_seconds`` (``--simulated-seconds``) gives the budget as the protocol does, in simulated
seconds of experience summed over the envs (:func:`seat_env.benchmark.budget_decisions` converts it).
"""

from __future__ import annotations

import argparse
import copy
import functools
import json
import math
import platform
import re
import sys
import time
import warnings
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import yaml

from seat_env import benchmark
from seat_env.envs import parse_env_id
from seat_env.wrappers import PRESSURE_BANDWIDTH, SPOOL_BANDWIDTH

from .algorithms import ALGO_SOURCES, ALGOS, JAX_ALGOS, ON_POLICY, MissingExtraError, algo_class, policy_kwargs_for
from .atomic import atomic_save, atomic_write_text
from .loading import load_obs_normalizer, normalizer_path, policy_meta, restore_vec_normalize, save_obs_normalizer
from .overrides import apply_overrides, parse_overrides

__all__ = ["train", "main", "DEFAULTS", "load_config", "merge_config", "apply_overrides", "parse_overrides",
           "default_config_path", "build_vec_env", "latest_checkpoint", "checkpoints", "checkpoint_normalizer_path", "baseline_reference",
           "TRAIN_SEED_STRIDE", "EVAL_SEED_MIN", "EVAL_SEED_MAX", "WALL_TIME_LEDGER", "ADDED_KEYS",
           "source_revision", "ALGOS", "ALGO_SOURCES", "ON_POLICY", "JAX_ALGOS", "MissingExtraError",
           "gradient_steps", "learning_curve", "run_decisions", "RUN_EXPERIENCE", "run_record"]

CONFIG_DIR = Path(__file__).resolve().parent / "configs"
#: Training env ``i`` of seed ``s`` starts from ``TRAIN_SEED_STRIDE·s + i`` (the benchmark's seed table).
TRAIN_SEED_STRIDE = benchmark.TRAIN_SEED_STRIDE
#: Held-out evaluation seeds during training: [EVAL_SEED_MIN, EVAL_SEED_MAX) (the benchmark's seed table).
EVAL_SEED_MIN, EVAL_SEED_MAX = benchmark.SEED_RANGES["training_eval"].start, benchmark.SEED_RANGES["training_eval"].stop

#: Defaults every config is merged over (documented in docs/training.md).
DEFAULTS: dict[str, Any] = {
    "total_timesteps": 100_000,
    "num_envs": 8,                   # envs of the batched training env
    "env_kwargs": {},                # TaskConfig kwargs of the training env (e.g. episode_duration)
    "decimation": 1,                 # agent acts every k physics steps (action held, rewards summed)
    "interface": {"type": "native",  # native: the task's action; force: a force command via the nominal inner loop
                  "force_range": None, "pressure_bandwidth": PRESSURE_BANDWIDTH, "spool_bandwidth": SPOOL_BANDWIDTH},
    "frame_stack": 1,                # agent sees its last k observations (VecFrameStack; LearnedPolicy rebuilds it)
    "normalize": {"obs": False, "reward": False, "clip_obs": 10.0, "clip_reward": 10.0},
    "residual": {"enabled": False, "baseline": "smc_qft", "scale": 0.2, "baseline_kwargs": {},
                 "obs_baseline_action": False,   # append the baseline's action to the agent's obs
                 "hp_penalty": 0.0, "hp_cutoff_hz": 20.0,   # training shaping: -w·HP(applied action)²
                 "lowpass_hz": 0.0},  # > 0: the correction smoothed inside the policy (first-order low-pass, Hz)
    "zero_init": False,              # zero the actor's last (action-mean) layer: a residual agent starts at its baseline
    "policy": "MlpPolicy",
    "policy_kwargs": {},             # activation_fn given by name: relu, tanh, elu, leaky_relu
    "algo_kwargs": {},               # keyword arguments of the SB3 algorithm
    "action_noise": None,            # SAC/TD3: {type: normal, std: 0.1}
    "torch_threads": 1,
    "eval": {"freq": 20_000, "episodes": 4, "seed": EVAL_SEED_MIN, "env_kwargs": {}, "baseline_reference": "smc_qft"},
    "checkpoint": {"freq": 50_000, "save_replay_buffer": False},
    "log_formats": ["csv", "tensorboard", "stdout"],
}

#: Keys added to DEFAULTS after runs had been checkpointed without them (dotted path: the value that
#: makes a run behave as it did before the key existed, which is the key's default). A checkpointed
#: run whose config.yaml lacks one of them resumes as if it held that value, so an upgrade of
#: seat_env does not orphan a half-trained run; every other difference makes it a different run.
ADDED_KEYS: dict[str, Any] = {
    "residual.lowpass_hz": 0.0,  # 88f34ca; 0: no low-pass, the correction as before
    "interface": copy.deepcopy(DEFAULTS["interface"]),  # the native interface: the task's own action, as before
}


# --------------------------------------------------------------------------- config
def merge_config(base: Mapping[str, Any], over: Mapping[str, Any] | None) -> dict[str, Any]:
    """Recursive merge: dicts merged key by key, everything else replaced."""
    out = copy.deepcopy(dict(base))
    for k, v in (over or {}).items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = merge_config(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def load_config(path: str | Path | None) -> dict[str, Any]:
    """The YAML mapping at ``path`` (``{}`` for ``None``)."""
    if path is None:
        return {}
    with open(path, encoding="utf-8") as fh:
        data = yaml.safe_load(fh) or {}
    if not isinstance(data, dict):
        raise ValueError(f"config {path}: must be a YAML mapping")
    return data


def default_config_path(algo: str, env_id: str) -> Path:
    """``train/configs/<algo>_<family>.yaml`` (family ``paperseat`` or ``truckseat``)."""
    family = "paperseat" if parse_env_id(env_id)[1] == "PaperSeat" else "truckseat"
    return CONFIG_DIR / f"{algo.lower()}_{family}.yaml"


def _check_config(cfg: Mapping[str, Any], seed: int) -> None:
    unknown = sorted(set(cfg) - set(DEFAULTS) - {"algo", "env"})
    if unknown:
        raise ValueError(f"unknown config key(s) {unknown}; known: {sorted(DEFAULTS)}")
    n = cfg["num_envs"]
    if not isinstance(n, int) or not 1 <= n <= TRAIN_SEED_STRIDE:
        raise ValueError(f"num_envs must be an int in 1..{TRAIN_SEED_STRIDE}, got {n!r}")
    if not isinstance(seed, int) or seed < 0 or TRAIN_SEED_STRIDE * seed + n > EVAL_SEED_MIN:
        raise ValueError(f"seed must be an int in 0..{EVAL_SEED_MIN // TRAIN_SEED_STRIDE - 1} (training seeds "
                         f"{TRAIN_SEED_STRIDE}·seed + i stay below {EVAL_SEED_MIN}), got {seed!r}")
    ev = cfg["eval"]
    if not isinstance(ev["episodes"], int) or ev["episodes"] < 1:
        raise ValueError(f"eval.episodes must be a positive int, got {ev['episodes']!r}")
    if not (EVAL_SEED_MIN <= ev["seed"] and ev["seed"] + ev["episodes"] <= EVAL_SEED_MAX):
        raise ValueError(f"evaluation seeds eval.seed..eval.seed+episodes-1 must lie in [{EVAL_SEED_MIN}, "
                         f"{EVAL_SEED_MAX}) (held out from training, disjoint from seat-env evaluate's >= 10000)")
    if not isinstance(cfg["decimation"], int) or cfg["decimation"] < 1:
        raise ValueError(f"decimation must be a positive int, got {cfg['decimation']!r}")
    if not isinstance(cfg["frame_stack"], int) or cfg["frame_stack"] < 1:
        raise ValueError(f"frame_stack must be a positive int, got {cfg['frame_stack']!r}")
    from .residual import check_interface  # names a bad interface.* value

    if check_interface(cfg["interface"]) is not None and cfg["residual"].get("enabled"):
        raise ValueError("interface.type 'force' with residual.enabled: a residual corrects its baseline's spool "
                         "command, not a force command; use one of the two")


# --------------------------------------------------------------------------- envs
def _reseed_wrapper():
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class ReseedOnReset(VecEnvWrapper):
        """Every ``reset`` starts env ``i`` from seed ``seed + i``: each evaluation sees the same episodes."""

        def __init__(self, venv, seed: int):
            super().__init__(venv)
            self._seed_value = int(seed)

        def reset(self):
            self.venv.seed(self._seed_value)
            return self.venv.reset()

        def step_wait(self):
            return self.venv.step_wait()

    return ReseedOnReset


def build_vec_env(env_id: str, cfg: Mapping[str, Any], num_envs: int, seed: int, env_kwargs: Mapping[str, Any],
                  reseed_every_reset: bool = False):
    """Adapter → (residual) → (decimation) → (frame stack) → VecMonitor; no VecNormalize (added by the caller).

    ``env_id``: any form :func:`seat_env.envs.parse_env_id` takes; its registered version applies."""
    from stable_baselines3.common.vec_env import VecFrameStack, VecMonitor

    from seat_env.envs.sb3 import make_sb3_vec_env
    from seat_env.wrappers import ForceCommandVector

    from .residual import DecimationVecEnv, ResidualVecEnv, check_interface

    force = check_interface(cfg.get("interface"))
    # the force command held for `decimation` periods by the batched ForceCommand (not DecimationVecEnv)
    wrap = None if force is None else functools.partial(
        ForceCommandVector, decision_interval=int(cfg["decimation"]), force_range=force["force_range"],
        pressure_bandwidth=force["pressure_bandwidth"], spool_bandwidth=force["spool_bandwidth"])
    venv: Any = make_sb3_vec_env(env_id, num_envs=num_envs, seed=seed, vector_wrapper=wrap, **dict(env_kwargs))
    dt = float(venv.venv.config.control_period)
    if reseed_every_reset:
        venv = _reseed_wrapper()(venv, seed)
    res = cfg["residual"]
    if res.get("enabled"):
        venv = ResidualVecEnv(venv, residual_scale=float(res.get("scale", 0.2)), baseline=res.get("baseline", "smc_qft"),
                              baseline_kwargs=res.get("baseline_kwargs") or {},
                              obs_baseline_action=bool(res.get("obs_baseline_action", False)),
                              hp_penalty=float(res.get("hp_penalty", 0.0) or 0.0),
                              hp_cutoff_hz=float(res.get("hp_cutoff_hz", 20.0)),
                              dt=dt, lowpass_hz=res.get("lowpass_hz", 0.0) or 0.0)  # checked (and named) there
    if cfg["decimation"] > 1 and force is None:
        venv = DecimationVecEnv(venv, cfg["decimation"])
    if int(cfg.get("frame_stack", 1)) > 1:
        venv = VecFrameStack(venv, int(cfg["frame_stack"]))
    return VecMonitor(venv)


def baseline_reference(env_id: str, env_kwargs: Mapping[str, Any], seed: int, episodes: int,
                       policy: str = "smc_qft") -> dict[str, Any]:
    """Mean episode return (sum of physics-step rewards) of a baseline on the evaluation seeds."""
    import baselines
    from seat_env.envs.sb3 import make_sb3_vec_env

    v = make_sb3_vec_env(env_id, num_envs=episodes, seed=seed, **dict(env_kwargs))
    obs = v.reset()
    pol = baselines.make(policy)
    pol.reset(v.venv.sim.nominal_params(), episodes)
    ret = np.zeros(episodes)
    done_once = np.zeros(episodes, dtype=bool)
    start = np.ones(episodes, dtype=bool)
    metrics: list[dict | None] = [None] * episodes
    while not done_once.all():
        a, _ = pol.predict(obs, episode_start=start)
        obs, r, d, infos = v.step(a)
        ret[~done_once] += r[~done_once]
        for i in np.flatnonzero(d & ~done_once):
            metrics[i] = infos[i].get("episode_metrics")
        done_once |= d
        start = d
    return {"policy": policy, "seeds": [seed + i for i in range(episodes)], "returns": ret.tolist(),
            "mean_return": float(ret.mean()), "episode_metrics": metrics}


# --------------------------------------------------------------------------- model
def _algo_class(algo: str):
    return algo_class(algo)


def _policy_kwargs(algo: str, raw: Mapping[str, Any] | None) -> dict[str, Any]:
    """``policy_kwargs`` of the config for the algorithm's backend (``activation_fn`` by name)."""
    return policy_kwargs_for(algo, raw)


def _action_noise(spec: Any):
    if not spec:
        return None
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    kind = spec.get("type", "normal")
    std = float(spec.get("std", 0.1))
    cls = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}.get(kind)
    if cls is None:
        raise ValueError(f"action_noise.type must be 'normal' or 'ornstein-uhlenbeck', got {kind!r}")
    return cls(mean=np.zeros(1), sigma=std * np.ones(1))


def checkpoints(out_dir: str | Path) -> list[tuple[Path, int]]:
    """``(path, steps)`` of every ``checkpoints/model_<steps>_steps.zip``, newest first."""
    found = []
    for p in (Path(out_dir) / "checkpoints").glob("model_*_steps.zip"):
        m = re.fullmatch(r"model_(\d+)_steps\.zip", p.name)
        if m:
            found.append((p, int(m.group(1))))
    return sorted(found, key=lambda c: -c[1])


def latest_checkpoint(out_dir: str | Path) -> tuple[Path, int] | None:
    """``(path, steps)`` of the newest ``checkpoints/model_<steps>_steps.zip``, or ``None``."""
    found = checkpoints(out_dir)
    return found[0] if found else None


def source_revision(root: str | Path | None = None) -> str | None:
    """The git commit of the checkout seat_env runs from (``+dirty`` when a tracked file differs from it).

    ``root``: the folder holding the ``seat_env`` package (default: the imported one's). None when
    that folder is not the top of a git work tree (an installed wheel) or git is not available:
    ``seat_env``'s version number alone does not tell two commits of a development checkout apart.
    """
    import subprocess

    if root is None:
        import seat_env

        root = Path(seat_env.__file__).resolve().parent.parent
    root = Path(root).resolve()

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.SubprocessError):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    top = git("rev-parse", "--show-toplevel")
    if top is None or Path(top).resolve() != root:  # an install inside some other repository is not its source
        return None
    commit = git("rev-parse", "HEAD")
    if commit is None:
        return None
    changed = git("status", "--porcelain", "--untracked-files=no")
    return commit + ("+dirty" if changed else "")


def _versions(algo: str | None = None) -> dict[str, str | None]:
    """The versions a run depends on; with ``algo``, also its package's (and jax's for SBX)."""
    import importlib

    import gymnasium
    import stable_baselines3
    import torch

    import seat_env

    out = {"python": platform.python_version(), "seat_env": seat_env.__version__,
           "seat_env_source": source_revision(),
           "stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__,
           "gymnasium": gymnasium.__version__, "numpy": np.__version__, "platform": platform.platform()}
    module = ALGO_SOURCES[algo][0] if algo in ALGO_SOURCES else "stable_baselines3"
    extra = [module] + (["jax"] if algo in JAX_ALGOS else [])
    for name in extra:
        if name not in out:
            out[name] = getattr(importlib.import_module(name), "__version__", None)
    return out


#: XLA's CPU flags for a single-threaded JAX (read once, when jax starts its backend).
_XLA_ONE_THREAD = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"


def _limit_xla_threads(threads: int) -> None:
    """With ``torch_threads: 1``, JAX (SBX) runs single-threaded too, when its backend has not started yet."""
    import os

    if threads == 1 and "jax" not in sys.modules and "xla_cpu_multi_thread_eigen" not in os.environ.get("XLA_FLAGS", ""):
        os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {_XLA_ONE_THREAD}".strip()


def _save_model(model: Any, path: Path) -> None:
    """The model zip and, when normalising, ``<stem>_vecnormalize.npz`` beside it; each written atomically."""
    vn = model.get_vec_normalize_env()
    if vn is not None:
        save_obs_normalizer(vn, normalizer_path(path))
    atomic_save(path, model.save)


#: Replay buffers kept in ``checkpoints/``: those of the newest checkpoints only. Each is the whole
#: buffer (22 MB for SAC's 200 000 transitions on the truck), and a resume reads the newest
#: readable checkpoint's; the one before stays for a resume whose newest checkpoint is unreadable.
KEEP_REPLAY_BUFFERS = 2


def _replay_buffer_path(checkpoint: Path, steps: int) -> Path:
    """The replay buffer saved beside ``checkpoints/model_<steps>_steps.zip``."""
    return checkpoint.with_name(f"model_replay_buffer_{steps}_steps.pkl")


def checkpoint_normalizer_path(checkpoint: Path, steps: int) -> Path:
    """The observation normaliser's statistics saved beside ``checkpoints/model_<steps>_steps.zip``."""
    return checkpoint.with_name(f"model_vecnormalize_{steps}_steps.npz")


#: ``{steps: seconds}``: a run's training wall time up to each of its checkpoints, summed over
#: the attempts that produced it (an interrupted run resumes from a checkpoint, so the work after
#: that checkpoint is done again and counted once).
WALL_TIME_LEDGER = "wall_time.json"


class _TrainingClock:
    """A run's training wall time across its attempts: the seconds up to the checkpoint this
    attempt resumed from (from :data:`WALL_TIME_LEDGER`) plus this attempt's own.

    ``resumed_steps`` None: a fresh run (the ledger starts empty). A resumed run whose checkpoint
    has no entry (a run from before the ledger) has an unknown total: :meth:`total` is None.
    """

    def __init__(self, out: Path, resumed_steps: int | None):
        self.path = out / WALL_TIME_LEDGER
        self.ledger: dict[str, float] = {}
        if resumed_steps is not None and self.path.exists():
            try:
                self.ledger = {str(k): float(v) for k, v in json.loads(self.path.read_text()).items()}
            except (ValueError, TypeError, AttributeError):  # unreadable: the total is unknown
                self.ledger = {}
        self.prior = 0.0 if resumed_steps is None else self.ledger.get(str(resumed_steps))
        self.t0 = time.time()

    def attempt(self) -> float:
        """Seconds of this attempt so far."""
        return time.time() - self.t0

    def total(self, attempt: float | None = None) -> float | None:
        """Seconds of the run over all its attempts (None: unknown), this attempt's taken as
        ``attempt`` (default: so far)."""
        if self.prior is None:
            return None
        return self.prior + (self.attempt() if attempt is None else attempt)

    def record(self, steps: int) -> None:
        """Enter the total at checkpoint ``steps`` in the ledger (atomically); nothing when unknown."""
        total = self.total()
        if total is not None:
            self.ledger[str(int(steps))] = total
            atomic_write_text(self.path, json.dumps(self.ledger))


def _save_checkpoint(model: Any, out: Path, save_replay_buffer: bool, clock: _TrainingClock) -> None:
    """``checkpoints/model_<n>_steps.zip`` written last, after its statistics, replay buffer and
    entry in the wall-time ledger (``clock``); then the replay buffers of all but the newest
    :data:`KEEP_REPLAY_BUFFERS` checkpoints are removed."""
    d = out / "checkpoints"
    n = model.num_timesteps
    zip_path = d / f"model_{n}_steps.zip"
    vn = model.get_vec_normalize_env()
    if vn is not None:
        save_obs_normalizer(vn, checkpoint_normalizer_path(zip_path, n))
    if save_replay_buffer and hasattr(model, "save_replay_buffer"):
        atomic_save(_replay_buffer_path(zip_path, n), model.save_replay_buffer)
    clock.record(n)
    atomic_save(zip_path, model.save)
    for path, steps in checkpoints(out)[KEEP_REPLAY_BUFFERS:]:
        _replay_buffer_path(path, steps).unlink(missing_ok=True)


def prune_finished(out_dir: str | Path, keep_checkpoints: bool = True) -> int:
    """Remove what only a longer training of a finished run would read, and return the bytes
    freed: its replay buffers and, unless ``keep_checkpoints``, every checkpoint but the newest
    (which a rerun of :func:`train` resumes at its end, so the folder still stands for the run).
    For runs that are never trained further (tuning trials, a sweep's trials once scored); an
    off-policy run's buffers are most of its folder (22 MB each at SAC's 200 000 transitions).
    A run not finished (no ``final_model.zip``) is refused with a ``ValueError``."""
    out = Path(out_dir)
    if not (out / "final_model.zip").is_file():
        raise ValueError(f"{out}: not a finished run (no final_model.zip); its checkpoints resume it")
    found = checkpoints(out)
    doomed = [_replay_buffer_path(p, n) for p, n in found]
    if not keep_checkpoints:
        doomed += [f for p, n in found[1:] for f in (p, checkpoint_normalizer_path(p, n))]
    freed = 0
    for f in doomed:
        if f.is_file():
            freed += f.stat().st_size
            f.unlink()
    return freed


def _callbacks(out: Path, cfg: Mapping[str, Any], eval_env: Any, n_envs: int, progress: bool, best_so_far: float,
               clock: _TrainingClock, earlier: Mapping[str, list] | None = None):
    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

    class SaveBest(BaseCallback):
        """On a new best evaluation: best_model.zip, its normalisation statistics and best.json."""

        def _on_step(self) -> bool:
            _save_model(self.model, out / "best_model.zip")
            atomic_write_text(out / "best.json", json.dumps({"best_mean_reward": float(self.parent.best_mean_reward),
                                                             "num_timesteps": int(self.num_timesteps)}))
            return True

    class Checkpoint(BaseCallback):
        """Every ``freq`` calls (``freq`` // n_envs steps of each env): :func:`_save_checkpoint`."""

        def __init__(self, freq: int, save_replay_buffer: bool):
            super().__init__()
            self.freq = freq
            self.save_replay_buffer = save_replay_buffer

        def _on_step(self) -> bool:
            if self.n_calls % self.freq == 0:
                _save_checkpoint(self.model, out, self.save_replay_buffer, clock)
            return True

    class Progress(BaseCallback):
        def _on_training_start(self) -> None:
            self.bar = None
            if progress:
                from tqdm import tqdm

                self.bar = tqdm(total=int(self.locals["total_timesteps"]), initial=int(self.model.num_timesteps),
                                unit="step", desc="train", file=sys.stderr, dynamic_ncols=True)

        def _on_step(self) -> bool:
            if self.bar is not None:
                self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self) -> None:
            if self.bar is not None:
                self.bar.close()

    ev = cfg["eval"]
    eval_cb = EvalCallback(eval_env, n_eval_episodes=int(ev["episodes"]), eval_freq=max(int(ev["freq"]) // n_envs, 1),
                           log_path=str(out / "eval"), best_model_save_path=None, deterministic=True,
                           callback_on_new_best=SaveBest(), verbose=0, warn=False)
    eval_cb.best_mean_reward = best_so_far
    for key, values in (earlier or {}).items():  # a resumed run's evaluations stay in eval/evaluations.npz
        setattr(eval_cb, key, list(values))
    ck = cfg["checkpoint"]
    ckpt_cb = Checkpoint(max(int(ck["freq"]) // n_envs, 1), bool(ck.get("save_replay_buffer")))
    return [ckpt_cb, eval_cb, Progress()]


# --------------------------------------------------------------------------- train
def run_decisions(env_id: str, cfg: Mapping[str, Any], simulated_seconds: float, algo: str | None = None) -> int:
    """The decisions (SB3 ``total_timesteps``, summed over the envs) that give a run of config
    ``cfg`` (merged, with ``decimation`` and ``env_kwargs``) ``simulated_seconds`` of experience on
    ``env_id`` (:func:`seat_env.benchmark.budget_decisions`). An on-policy ``algo`` trains on whole
    rollouts (``num_envs`` × ``n_steps`` decisions; SB3 ends a run on one), so its budget is the
    whole rollouts within those seconds: never more experience than another method's, less by
    under one rollout. A budget of less than one rollout is refused (``ValueError`` naming it)."""
    decisions = benchmark.budget_decisions(simulated_seconds, env_id, int(cfg.get("decimation", 1)),
                                           cfg.get("env_kwargs") or {})
    if algo not in ON_POLICY:
        return decisions
    envs, steps = int(cfg["num_envs"]), _n_steps(algo, cfg)
    if envs < 1 or steps < 1:
        raise ValueError(f"num_envs and algo_kwargs.n_steps must be >= 1, got {envs} and {steps}")
    rollout = envs * steps
    if decisions < rollout:
        period = simulated_seconds / decisions
        raise ValueError(f"{simulated_seconds:g} simulated seconds is less than one {algo} rollout of this config "
                         f"(num_envs {envs} x n_steps {steps} = {rollout} decisions "
                         f"= {rollout * period:g} s): {algo} trains on whole rollouts; give at least that or a "
                         f"smaller algo_kwargs.n_steps or num_envs")
    return decisions // rollout * rollout


def _n_steps(algo: str, cfg: Mapping[str, Any]) -> int:
    """An on-policy run's decisions per env per rollout: its config's ``n_steps`` or its algorithm's default."""
    steps = (cfg.get("algo_kwargs") or {}).get("n_steps")
    if steps is None:
        import inspect

        steps = inspect.signature(algo_class(algo).__init__).parameters["n_steps"].default
    return int(steps)


def _run_config(algo: str, env_id: str, config: Mapping[str, Any] | None, seed: int, total_timesteps: int | None,
                overrides: Sequence[str] | Mapping[str, Any] | None,
                simulated_seconds: float | None = None) -> tuple[str, str, str, dict[str, Any]]:
    """``(algo, env id, task, config)`` of a run: the config merged over DEFAULTS, overridden and checked;
    ``simulated_seconds`` (not with ``total_timesteps``) sets ``total_timesteps`` to its decisions."""
    if total_timesteps is not None and simulated_seconds is not None:
        raise ValueError(f"give the budget as total_timesteps ({total_timesteps!r}) or as simulated_seconds "
                         f"({simulated_seconds!r}), not both")
    algo = algo.lower()
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {list(ALGOS)}, got {algo!r}")
    env_id, task = parse_env_id(env_id)
    cfg = apply_overrides(merge_config(DEFAULTS, config or {}), overrides)
    if cfg.get("algo") not in (None, algo):
        raise ValueError(f"config is for algo {cfg['algo']!r}, not {algo!r}")
    cfg.pop("algo", None)
    cfg.pop("env", None)
    _check_config(cfg, seed)  # decimation and the rest named before the budget is converted with them
    if simulated_seconds is not None:
        cfg["total_timesteps"] = run_decisions(env_id, cfg, simulated_seconds, algo)
    cfg["total_timesteps"] = int(cfg["total_timesteps"] if total_timesteps is None else total_timesteps)
    if cfg["total_timesteps"] < 1:
        raise ValueError(f"total_timesteps must be a positive int, got {cfg['total_timesteps']!r}")
    return algo, env_id, task, cfg


def _with_added_keys(record: Mapping[str, Any]) -> dict[str, Any]:
    """A run record (config.yaml) with each of :data:`ADDED_KEYS` it predates set to its old-behaviour value."""
    rec = copy.deepcopy(dict(record))
    for key, value in ADDED_KEYS.items():
        *parents, leaf = key.split(".")
        node = rec.get("config")
        for p in parents:
            node = node.get(p) if isinstance(node, dict) else None
        if isinstance(node, dict) and leaf not in node:
            node[leaf] = value
    return rec


def _differences(old: Mapping[str, Any], new: Mapping[str, Any], limit: int = 4) -> str:
    """``key: old -> new`` for the first ``limit`` dotted keys whose values differ (``<absent>`` where a side lacks one)."""
    def leaves(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in d.items():
            if isinstance(v, Mapping):
                out.update(leaves(v, f"{prefix}{k}."))
            else:
                out[f"{prefix}{k}"] = v
        return out

    def show(d: Mapping[str, Any], k: str) -> str:
        return repr(d[k]) if k in d else "<absent>"

    a, b = leaves(old), leaves(new)
    keys = [k for k in sorted(set(a) | set(b)) if k not in a or k not in b or a[k] != b[k]]
    shown = [f"{k}: {show(a, k)} -> {show(b, k)}" for k in keys[:limit]]
    if not shown:  # only empty mappings differ
        return "an empty section differs"
    return "; ".join(shown) + (f"; and {len(keys) - limit} more" if len(keys) > limit else "")


def _claim_out_dir(out: Path, run_record: Mapping[str, Any]) -> None:
    """Write config.yaml and versions.json; refuse a folder whose checkpoints belong to another run."""
    out.mkdir(parents=True, exist_ok=True)
    cfg_file = out / "config.yaml"
    if cfg_file.exists() and latest_checkpoint(out) is not None:
        prev = yaml.safe_load(cfg_file.read_text(encoding="utf-8")) or {}

        def same_run(rec: Mapping[str, Any]) -> dict[str, Any]:
            cfg = {k: v for k, v in dict(rec.get("config") or {}).items() if k != "total_timesteps"}
            return {**{k: v for k, v in rec.items() if k != "config"}, "config": cfg}

        old, new = same_run(_with_added_keys(prev)), same_run(run_record)
        if old != new:
            raise ValueError(f"{out} holds a different run ({cfg_file}: {_differences(old, new)}); "
                             f"use a new --out to start another")
    atomic_write_text(cfg_file, yaml.safe_dump(dict(run_record), sort_keys=False))
    atomic_write_text(out / "versions.json", json.dumps(_versions(run_record.get("algo")), indent=1))


def _make_envs(env_id: str, cfg: Mapping[str, Any], seed: int) -> tuple[Any, Any, dict[str, Any]]:
    """The training env (no VecNormalize yet), the evaluation env and the evaluation env kwargs."""
    from stable_baselines3.common.vec_env import VecNormalize

    train_kwargs = dict(cfg["env_kwargs"])
    venv = build_vec_env(env_id, cfg, int(cfg["num_envs"]), TRAIN_SEED_STRIDE * int(seed), train_kwargs)
    ev = cfg["eval"]
    eval_kwargs = merge_config(train_kwargs, ev.get("env_kwargs") or {})
    eval_env = build_vec_env(env_id, cfg, int(ev["episodes"]), int(ev["seed"]), eval_kwargs, reseed_every_reset=True)
    norm = cfg["normalize"]
    if norm.get("obs") or norm.get("reward"):
        eval_env = VecNormalize(eval_env, training=False, norm_obs=bool(norm.get("obs")), norm_reward=False,
                                clip_obs=float(norm.get("clip_obs", 10.0)), gamma=_gamma(cfg))
    return venv, eval_env, eval_kwargs


def _gamma(cfg: Mapping[str, Any]) -> float:
    return float(cfg["algo_kwargs"].get("gamma", 0.99))


def _new_model(algo: str, cfg: Mapping[str, Any], venv: Any, seed: int) -> Any:
    from stable_baselines3.common.vec_env import VecNormalize

    norm = cfg["normalize"]
    if norm.get("obs") or norm.get("reward"):
        venv = VecNormalize(venv, training=True, norm_obs=bool(norm.get("obs")), norm_reward=bool(norm.get("reward")),
                            clip_obs=float(norm.get("clip_obs", 10.0)),
                            clip_reward=float(norm.get("clip_reward", 10.0)), gamma=_gamma(cfg))
    kwargs = dict(cfg["algo_kwargs"])
    if algo not in ON_POLICY:
        noise = _action_noise(cfg.get("action_noise"))
        if noise is not None:
            kwargs["action_noise"] = noise
    elif cfg.get("action_noise"):
        raise ValueError(f"action_noise is for the off-policy algorithms only, not {algo!r}")
    model = _algo_class(algo)(cfg["policy"], venv, seed=int(seed), device="cpu", verbose=0,
                              policy_kwargs=_policy_kwargs(algo, cfg["policy_kwargs"]), **kwargs)
    if cfg.get("zero_init"):
        from .residual import zero_init_policy

        zero_init_policy(model)
    return model


def _resume_model(algo: str, cfg: Mapping[str, Any], venv: Any, out: Path, seed: int, verbose: int) -> Any:
    """The model of the newest readable checkpoint (unreadable ones skipped with a warning), or ``None``.

    A checkpoint is its ``model_<n>_steps.zip`` plus, when normalising, its statistics
    (``model_vecnormalize_<n>_steps.npz``); the replay buffer is restored when readable. These
    are the run's own files, loaded with SB3's loader (which unpickles).
    """
    found = checkpoints(out)
    norm = cfg["normalize"]
    use_vn = bool(norm.get("obs") or norm.get("reward"))
    for path, steps in found:
        try:
            env = venv
            if use_vn:
                stats = load_obs_normalizer(checkpoint_normalizer_path(path, steps))
                env = restore_vec_normalize(venv, stats, training=True)
            model = _algo_class(algo).load(str(path), env=env, device="cpu", seed=int(seed))
        except Exception as exc:  # noqa: BLE001 - a torn or missing file of any kind: try the previous one
            msg = f"resume: skipping unreadable checkpoint {path} ({type(exc).__name__}: {exc})"
            warnings.warn(msg, stacklevel=2)
            print(f"warning: {msg}", file=sys.stderr)
            continue
        rb = _replay_buffer_path(path, steps)
        if algo not in ON_POLICY and rb.exists():
            try:
                model.load_replay_buffer(str(rb))
            except Exception as exc:  # noqa: BLE001 - the model resumes without its buffer
                print(f"warning: resume: replay buffer {rb} unreadable ({exc}); continuing with an empty one",
                      file=sys.stderr)
        if verbose:
            print(f"resuming {out} from {path.name} ({model.num_timesteps} steps)", file=sys.stderr)
        return model
    if found:
        raise ValueError(f"resume: none of the {len(found)} checkpoints in {out / 'checkpoints'} is readable; "
                         f"use a new --out")
    return None


def gradient_steps(model: Any) -> int:
    """The minibatch gradient steps a model has taken over its run (resumes included: SB3 saves the
    count with the model). Off-policy algorithms: SB3's ``_n_updates`` (one per sampled minibatch;
    TD3's delayed actor updates not counted apart). PPO (and RecurrentPPO): ``_n_updates`` counts
    epochs, each ``ceil(n_steps·n_envs / batch_size)`` minibatches (an upper bound where a
    ``target_kl`` stopped an epoch early)."""
    n = int(getattr(model, "_n_updates", 0) or 0)
    if all(hasattr(model, a) for a in ("n_epochs", "n_steps", "batch_size")) and not hasattr(model, "replay_buffer"):
        rollout = int(model.n_steps) * int(model.n_envs)
        batch = int(model.batch_size or rollout)
        n *= -(-rollout // batch)
    return n


#: A finished run's experience, as its sidecar (``best_model.json``) records it: simulated
#: seconds summed over the envs, decisions, gradient steps.
RUN_EXPERIENCE = ("simulated_seconds", "decisions", "gradient_steps")


def run_record(best: str | Path) -> dict[str, Any]:
    """The sidecar of the run whose best model is ``best`` (:func:`_finish_run`): how to rebuild its
    policy, its experience (:data:`RUN_EXPERIENCE`) and its training wall time (``wall_time_s``)."""
    return json.loads(Path(best).with_suffix(".json").read_text(encoding="utf-8"))


def learning_curve(out_dir: str | Path) -> dict[str, list[float]] | None:
    """A run's training-time evaluations (``eval/evaluations.npz``, the held-out training-eval
    seeds) against the simulated seconds of experience at each:
    ``{"simulated_seconds": [...], "decisions": [...], "mean_return": [...]}``; ``None`` when no
    evaluation ran or the run's ``best_model.json`` predates ``decision_period_s``."""
    out = Path(out_dir)
    path, meta_path = out / "eval" / "evaluations.npz", out / "best_model.json"
    if not path.is_file() or not meta_path.is_file():
        return None
    period = json.loads(meta_path.read_text()).get("decision_period_s")
    if period is None:
        return None
    with np.load(path) as data:
        steps = np.asarray(data["timesteps"], dtype=np.int64)
        returns = np.asarray(data["results"], dtype=float).reshape(len(steps), -1).mean(axis=1)
    return {"simulated_seconds": [float(t) * float(period) for t in steps], "decisions": [int(t) for t in steps],
            "mean_return": [float(r) for r in returns]}


def _earlier_evaluations(out: Path, steps: int) -> dict[str, list] | None:
    """The evaluations of ``eval/evaluations.npz`` up to ``steps`` (a resumed run's, which its new
    EvalCallback would otherwise overwrite); None when there is none or it is unreadable."""
    path = out / "eval" / "evaluations.npz"
    if not path.is_file():
        return None
    try:
        with np.load(path) as data:
            keep = np.asarray(data["timesteps"]) <= steps
            return {"evaluations_timesteps": [int(t) for t in np.asarray(data["timesteps"])[keep]],
                    "evaluations_results": [list(r) for r in np.asarray(data["results"])[keep]],
                    "evaluations_length": [list(r) for r in np.asarray(data["ep_lengths"])[keep]]}
    except (OSError, ValueError, KeyError) as exc:
        print(f"warning: resume: {path} unreadable ({exc}); the learning curve starts at this attempt", file=sys.stderr)
        return None


def _evaluate_at_end(eval_cb: Any, model: Any) -> None:
    """The run's last evaluation at its end, through its ``EvalCallback`` (so a better final model
    becomes ``best_model`` and the learning curve ends there). SB3 evaluates every ``eval_freq``
    steps of each env, so a run whose steps are not a multiple of it would end after its last
    evaluation: PPO ends on a whole rollout, and a run whose last rollout's update came after the
    last evaluation left that update out of its best-model choice (a third of a 50 Hz short-tier
    PPO run's three)."""
    done = eval_cb.evaluations_timesteps
    if done and done[-1] >= model.num_timesteps:
        return
    if getattr(eval_cb, "model", None) is None:  # a run resumed at its end: learn() did not set it up
        eval_cb.init_callback(model)
    eval_cb.eval_freq = 1  # the next step the callback sees evaluates
    eval_cb.on_step()


def _finish_run(model: Any, out: Path, algo: str, env_id: str, cfg: Mapping[str, Any], seed: int,
                clock: _TrainingClock) -> Path:
    """final_model, the last checkpoint, best_model (the final one when no evaluation ran) and
    best_model.json (with the run's training wall time: ``wall_time_s`` over all its attempts,
    None when unknown, and ``wall_time_s_last_run``, this attempt's; its experience:
    ``decisions``, ``decision_period_s``, ``simulated_seconds`` and ``gradient_steps``)."""
    _save_model(model, out / "final_model.zip")
    _save_checkpoint(model, out, bool(cfg["checkpoint"].get("save_replay_buffer")), clock)
    best = out / "best_model.zip"
    if not best.exists():
        _save_model(model, best)
    meta = policy_meta(algo, env_id, cfg)
    attempt = clock.attempt()
    period = benchmark.decision_period(env_id, int(cfg["decimation"]), cfg["env_kwargs"])
    meta.update({"num_timesteps": int(model.num_timesteps), "seed": int(seed),
                 "wall_time_s": clock.total(attempt), "wall_time_s_last_run": attempt,
                 "decisions": int(model.num_timesteps), "decision_period_s": period,
                 "simulated_seconds": int(model.num_timesteps) * period, "gradient_steps": gradient_steps(model)})
    if (out / "best.json").exists():
        best_rec = json.loads((out / "best.json").read_text())
        meta["best_mean_reward"] = best_rec["best_mean_reward"]
        meta["best_num_timesteps"] = best_rec["num_timesteps"]
    atomic_write_text(out / "best_model.json", json.dumps(meta, indent=1))
    return best


def train(algo: str, env_id: str, config: Mapping[str, Any] | None = None, seed: int = 0,
          total_timesteps: int | None = None, out_dir: str | Path = "runs/train",
          overrides: Sequence[str] | Mapping[str, Any] | None = None, progress: bool = True,
          verbose: int = 1, simulated_seconds: float | None = None) -> Path:
    """Train (or resume) one agent; returns the path of the best model (``out_dir/best_model.zip``).

    ``config`` is merged over :data:`DEFAULTS`, then ``overrides`` (dotted keys) are applied.
    The budget: ``total_timesteps`` decisions, or ``simulated_seconds`` of experience summed over
    the envs (converted with the merged config's ``decimation`` and ``env_kwargs``:
    :func:`run_decisions`), not both; neither: the config's ``total_timesteps``.
    An ``out_dir`` that already holds a checkpoint of the same run (same algo, env, seed and
    config, a key of :data:`ADDED_KEYS` its config.yaml predates counting as that key's old
    behaviour) is resumed from its newest readable checkpoint; a different run in it raises
    ``ValueError``.
    """
    import torch
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.utils import set_random_seed

    algo, env_id, task, cfg = _run_config(algo, env_id, config, seed, total_timesteps, overrides, simulated_seconds)
    if algo in JAX_ALGOS:
        _limit_xla_threads(int(cfg["torch_threads"]))
    _algo_class(algo)  # a missing extra is named before anything is written
    out = Path(out_dir)
    _claim_out_dir(out, {"algo": algo, "env_id": env_id, "seed": int(seed), "config": cfg})
    torch.set_num_threads(int(cfg["torch_threads"]))
    set_random_seed(int(seed))
    venv, eval_env, eval_kwargs = _make_envs(env_id, cfg, seed)
    ev = cfg["eval"]
    if ev.get("baseline_reference") and not (out / "baseline_reference.json").exists():
        ref = baseline_reference(env_id, eval_kwargs, int(ev["seed"]), int(ev["episodes"]), ev["baseline_reference"])
        atomic_write_text(out / "baseline_reference.json", json.dumps(ref, indent=1, default=float))
        if verbose:
            print(f"{ev['baseline_reference']} on the eval seeds: mean return {ref['mean_return']:.3f}", file=sys.stderr)

    model = _resume_model(algo, cfg, venv, out, seed, verbose)
    resumed = model is not None
    if model is None:
        model = _new_model(algo, cfg, venv, seed)
    runs = sorted((out / "logs").glob("run*")) if (out / "logs").exists() else []
    formats = [f for f in cfg["log_formats"] if verbose or f != "stdout"]
    model.set_logger(configure(str(out / "logs" / f"run{len(runs)}"), formats))

    best_so_far = -math.inf
    if resumed and (out / "best.json").exists():
        best_so_far = float(json.loads((out / "best.json").read_text())["best_mean_reward"])
    clock = _TrainingClock(out, int(model.num_timesteps) if resumed else None)
    earlier = _earlier_evaluations(out, int(model.num_timesteps)) if resumed else None
    ckpt_cb, eval_cb, progress_cb = _callbacks(out, cfg, eval_env, int(cfg["num_envs"]), progress, best_so_far, clock,
                                               earlier)
    remaining = int(cfg["total_timesteps"]) - int(model.num_timesteps)
    try:
        if remaining > 0:
            model.learn(remaining, callback=[ckpt_cb, eval_cb, progress_cb], reset_num_timesteps=not resumed,
                        progress_bar=False)
    except KeyboardInterrupt:
        _save_checkpoint(model, out, bool(cfg["checkpoint"].get("save_replay_buffer")), clock)
        raise
    _evaluate_at_end(eval_cb, model)
    best = _finish_run(model, out, algo, env_id, cfg, seed, clock)
    model.get_env().close()
    eval_env.close()
    return best


# --------------------------------------------------------------------------- CLI
def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="seat-env train", description="train an SB3 / sb3-contrib / SBX agent on a seat task "
                                 "(see docs/training.md)")
    ap.add_argument("--algo", required=True, choices=list(ALGOS))
    ap.add_argument("--env", required=True, help="task id, e.g. SeatEnv/TruckSeat-v0 or TruckSeat")
    ap.add_argument("--config", default=None, metavar="FILE.yaml",
                    help="default: train/configs/<algo>_<paperseat|truckseat>.yaml")
    ap.add_argument("--seed", type=int, default=0, help="0..49; training env i starts from seed 100*seed+i")
    budget = ap.add_mutually_exclusive_group()
    budget.add_argument("--total-timesteps", type=int, default=None,
                        help="budget in agent decisions summed over the envs (default: the config's total_timesteps)")
    budget.add_argument("--simulated-seconds", type=float, default=None, metavar="S",
                        help="budget in simulated seconds of experience summed over the envs, as the protocol's "
                             "tiers (seat_env.benchmark.BUDGETS): decisions = round(S / (control_period x "
                             "decimation))")
    ap.add_argument("--interface", choices=["native", "force"], default=None,
                    help="the agent's action: native (the task's own, default) or force (a normalised force command "
                         "through the nominal inner loop, seat_env.wrappers.ForceCommandVector); as --set interface.type=")
    ap.add_argument("--decision-interval", type=int, default=None, metavar="K",
                    help="control periods per agent decision (the action held K periods); as --set decimation=K")
    ap.add_argument("--out", required=True, metavar="DIR", help="output folder; re-run with the same DIR to resume")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="config override with a dotted key, VALUE parsed as YAML (repeatable), "
                         "e.g. residual.enabled=true env_kwargs.episode_duration=2")
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--quiet", action="store_true", help="no stdout log table")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """``seat-env train ...``; returns the exit status (130 when interrupted, after a checkpoint)."""
    args = _parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        path = Path(args.config) if args.config else default_config_path(args.algo, args.env)
        config = load_config(path)
        flags = ([f"interface.type={args.interface}"] if args.interface else []) + \
            ([f"decimation={args.decision_interval}"] if args.decision_interval is not None else [])
        best = train(args.algo, args.env, config, seed=args.seed, total_timesteps=args.total_timesteps,
                     out_dir=args.out, overrides=flags + list(args.set), progress=not args.no_progress, verbose=0 if args.quiet else 1,
                     simulated_seconds=args.simulated_seconds)
    except KeyboardInterrupt:
        print(f"seat-env train: interrupted; re-run with --out {args.out} to resume from the last checkpoint",
              file=sys.stderr)
        return 130
    except (ValueError, TypeError, FileNotFoundError, MissingExtraError) as exc:
        print(f"seat-env train: error: {exc}", file=sys.stderr)
        return 2
    print(f"best model: {best}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
