"""Learner throughput on TruckSeat: SB3's SAC / TD3 / PPO against SBX's (JAX), as ratios to SB3 in the same run.

One thread for everything (torch ``set_num_threads(1)``, XLA single-threaded CPU flags set before
jax starts), one env (``seat_env.envs.sb3.make_sb3_vec_env("SeatEnv/TruckSeat-v2", 1)``), the same
networks on both sides (256 × 256 actor and critic), batch 256.

* off-policy (SAC, TD3, TQC, CrossQ): ``train_freq=1, gradient_steps=1`` — one gradient step per
  env step. ``decisions/s`` is ``learn()``'s env steps per second (act, step, store, update);
  ``grad steps/s`` is ``train(gradient_steps=1, batch_size=256)`` alone, called repeatedly.
* PPO: ``n_steps=1024, batch_size=256, n_epochs=4`` (16 gradient steps per 1024 decisions).
  ``decisions/s`` is ``learn()``'s over whole rollouts plus updates; ``grad steps/s`` is
  ``train()`` alone on a full rollout buffer, over its 16 gradient steps.

TQC and CrossQ have no SB3 counterpart: TQC is compared with sb3-contrib's TQC (when installed),
CrossQ (its SBX default critic, 1024 × 1024, batch-renormalised) with SB3's SAC. Every figure is
the best of a few repeats after a warm-up that includes JAX's compilation.

    python benchmarks/bench_learners.py            # 1500 decisions per repeat: > 8 min on a shared 2-core host
    python benchmarks/bench_learners.py --quick    # 300 decisions per repeat, about half that
"""

from __future__ import annotations

import importlib
import os
import time

os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "")
                           + " --xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1").strip()
os.environ.setdefault("OMP_NUM_THREADS", "1")

from _common import machine_info, parse_args, print_footer  # noqa: E402  (sibling module of the scripts)

ENV_ID = "SeatEnv/TruckSeat-v2"
BATCH = 256
NET = [256, 256]
#: PPO's rollout: steps per update, minibatch, epochs (16 gradient steps per rollout).
PPO_ROLLOUT = {"n_steps": 1024, "batch_size": BATCH, "n_epochs": 4}

#: ``(label, module, class, SB3 anchor label, extra constructor kwargs)``.
LEARNERS = (
    ("SB3 SAC", "stable_baselines3", "SAC", None, {}),
    ("SBX SAC", "sbx", "SAC", "SB3 SAC", {}),
    ("SB3 TD3", "stable_baselines3", "TD3", None, {}),
    ("SBX TD3", "sbx", "TD3", "SB3 TD3", {}),
    ("SB3 PPO", "stable_baselines3", "PPO", None, {}),
    ("SBX PPO", "sbx", "PPO", "SB3 PPO", {}),
    ("contrib TQC", "sb3_contrib", "TQC", None, {}),
    ("SBX TQC", "sbx", "TQC", "contrib TQC", {}),
    ("SBX CrossQ", "sbx", "CrossQ", "SB3 SAC", {"policy_kwargs": {}}),
)


def build(module: str, cls_name: str, extra: dict):
    from seat_env.envs.sb3 import make_sb3_vec_env

    cls = getattr(importlib.import_module(module), cls_name)
    venv = make_sb3_vec_env(ENV_ID, num_envs=1, seed=0)
    on_policy = cls_name == "PPO"
    kw = dict(PPO_ROLLOUT) if on_policy else {"batch_size": BATCH, "train_freq": 1, "gradient_steps": 1,
                                             "learning_starts": BATCH, "buffer_size": 100_000}
    kw["policy_kwargs"] = {"net_arch": NET}
    kw.update(extra)
    return cls("MlpPolicy", venv, seed=0, device="cpu", verbose=0, **kw), on_policy


def timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def measure(module: str, cls_name: str, extra: dict, repeats: int, steps: int) -> tuple[float, float]:
    """``(decisions/s, gradient steps/s)`` of one learner, best of ``repeats``."""
    model, on_policy = build(module, cls_name, extra)
    if on_policy:
        n = PPO_ROLLOUT["n_steps"]
        grads = PPO_ROLLOUT["n_epochs"] * -(-n // PPO_ROLLOUT["batch_size"])
        model.learn(n)  # warm-up (compiles SBX's update)
        dec = max(2 * n / timed(lambda: model.learn(2 * n, reset_num_timesteps=False)) for _ in range(repeats))
        model.train()
        grad = max(grads / timed(model.train) for _ in range(repeats))
        return dec, grad
    model.learn(BATCH + 200)  # fills the buffer past learning_starts and compiles SBX's update
    dec = max(steps / timed(lambda: model.learn(steps, reset_num_timesteps=False)) for _ in range(repeats))

    def updates():
        for _ in range(steps):
            model.train(gradient_steps=1, batch_size=BATCH)

    grad = max(steps / timed(updates) for _ in range(repeats))
    return dec, grad


def main() -> None:
    args, repeats, steps = parse_args(__doc__, quick=(2, 300), full=(3, 1500))
    import torch

    torch.set_num_threads(1)
    t_start = time.perf_counter()
    print("Learner throughput on TruckSeat-v2 (1 env, 1 thread, batch 256)" + (" (--quick)" if args.quick else ""))
    for line in machine_info():
        print("  " + line)
    versions = []
    for name in ("stable_baselines3", "torch", "sb3_contrib", "sbx", "jax"):
        try:
            versions.append(f"{name} {importlib.import_module(name).__version__}")
        except ImportError:
            versions.append(f"{name} (not installed)")
    print("  learners       : " + ", ".join(versions))
    print(f"  protocol       : off-policy {steps} decisions per repeat (1 gradient step each), PPO 2 rollouts "
          f"of {PPO_ROLLOUT['n_steps']}; best of {repeats}\n")
    rates: dict[str, tuple[float, float]] = {}
    print(f"  {'learner':<12} {'decisions/s':>12} {'grad steps/s':>13} {'× anchor (dec)':>15} {'× anchor (grad)':>16}"
          f"  anchor")
    for label, module, cls_name, anchor, extra in LEARNERS:
        try:
            importlib.import_module(module)
        except ImportError:
            print(f"  {label:<12} {'(not installed)':>12}")
            continue
        rates[label] = measure(module, cls_name, extra, repeats, steps)
        dec, grad = rates[label]
        if anchor in rates:
            a_dec, a_grad = rates[anchor]
            ratio = f"{dec / a_dec:>15.2f} {grad / a_grad:>16.2f}  {anchor}"
        else:
            ratio = f"{'':>15} {'':>16}  (anchor)" if anchor is None else f"{'':>15} {'':>16}  ({anchor} missing)"
        print(f"  {label:<12} {dec:>12.0f} {grad:>13.0f} {ratio}", flush=True)
    print()
    print_footer(t_start)


if __name__ == "__main__":
    main()
