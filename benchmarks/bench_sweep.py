"""Ray Tune scaling of ``seat-env sweep``: 8 equal trials on 1 and on 2 local Ray workers.

Each trial is the same PPO run (the official TruckSeat id, ``BUDGET`` decisions, 1 s episodes, seed 0 for
every trial: equal work) plus the protocol evaluation of its model, as ``train/sweep.py`` runs
it. Prints the wall time with ``--num-cpus 1`` and ``2`` and the speed-up's ratio to ideal
linear scaling (2.0). Run it on a quiet machine: the figure measures the cores the trials get.

    python benchmarks/bench_sweep.py              # ~10 min on 2 quiet cores
    python benchmarks/bench_sweep.py --budget 1000
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from _common import machine_info  # noqa: E402  (sibling module of the scripts)

TEMPLATE = """name: bench_scaling
budget: {seconds!r}
split: test
tasks: [TruckSeat]
seeds: [0]
eval_env_kwargs: {{episode_duration: 1.0, t_reach: 0.5}}
algorithms:
  - name: ppo
    set: {{num_envs: 4, env_kwargs.episode_duration: 1.0, algo_kwargs.n_steps: 250, algo_kwargs.batch_size: 250,
          algo_kwargs.n_epochs: 2, eval.freq: 100000, eval.episodes: 1, checkpoint.freq: 100000,
          log_formats: [csv]}}
    variants: {{{variants}}}
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=4000, help="decisions per trial")
    ap.add_argument("--trials", type=int, default=8)
    args = ap.parse_args()
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from seat_env import benchmark
    from train.sweep import run_sweep

    for line in machine_info():
        print(line)
    # the variants differ only in a name: the same config 8 times
    variants = ", ".join(f"t{i}: {{}}" for i in range(args.trials))
    times = {}
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "bench.yaml"
        # a sweep's budget is simulated seconds: BUDGET decisions of PPO (no decimation) on the task
        seconds = args.budget * benchmark.decision_period(benchmark.task_id("TruckSeat"))
        spec.write_text(TEMPLATE.format(seconds=seconds, variants=variants))
        for cpus in (1, 2):
            t0 = time.perf_counter()
            res = run_sweep(spec, Path(tmp) / f"out{cpus}", num_cpus=cpus, progress=False)
            times[cpus] = time.perf_counter() - t0
            print(f"{args.trials} trials, {cpus} Ray worker(s): {times[cpus]:.1f} s ({res['done']} ok, "
                  f"{res['failed']} failed)", flush=True)
    speedup = times[1] / times[2]
    print(f"speed-up 2 vs 1 workers: {speedup:.2f}x = {speedup / 2:.0%} of ideal linear scaling")


if __name__ == "__main__":
    main()
