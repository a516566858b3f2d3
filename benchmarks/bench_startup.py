"""Start-up times of seat_env, each in a fresh Python process, against Gymnasium's CartPole.

Measured (wall clock of the whole child process, best of the repeats, and the child's CPU time,
user + sys, of that run: on a shared machine the wall clock grows with the others' load, the CPU
time much less):

* ``import seat_env`` (warm: byte-code compiled), against ``import gymnasium``;
* ``gym.make`` + ``reset`` + first ``step`` of ``SeatEnv/TruckSeat-v1`` and ``PaperSeat-v1``,
  with an **empty numba cache** (``NUMBA_CACHE_DIR`` a new folder: what a fresh install sees, the
  first-use compile included) and with a warm cache, against the same for ``CartPole-v1``;
* ``seat-env list``;
* ``seat-env qft example`` with an empty and with a warm result cache (``SEAT_ENV_CACHE_DIR``).

    python benchmarks/bench_startup.py           # ~3-5 min (two cold compiles per env)
    python benchmarks/bench_startup.py --quick   # one repeat each
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time

from _common import parse_args, print_footer, print_header  # noqa: E402  (sibling module of the scripts)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

FIRST_STEP = """
import gymnasium as gym{extra}
env = gym.make({env_id!r})
env.reset(seed=0)
env.step(env.action_space.sample() * 0)
"""


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_child(code: str | None = None, argv: list[str] | None = None, env: dict | None = None) -> tuple[float, float]:
    """``(wall, cpu)`` seconds of one fresh ``python -c code`` (or ``python -m argv``) process:
    its wall clock and its CPU time (user + sys)."""
    cmd = [sys.executable] + (["-c", code] if code is not None else ["-m"] + argv)
    full_env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""), **(env or {}))
    c0 = _children_cpu()
    t0 = time.perf_counter()
    subprocess.run(cmd, env=full_env, cwd=ROOT, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0, _children_cpu() - c0


def best(repeats: int, fn) -> tuple[float, float]:
    """The run of least wall clock among ``repeats`` (its ``(wall, cpu)``)."""
    return min((fn() for _ in range(repeats)), key=lambda r: r[0])


def main() -> None:
    t_start = time.perf_counter()
    args, repeats, _ = parse_args(__doc__, quick=(1, 0.0), full=(3, 0.0))
    print_header("seat_env start-up (fresh processes)", args.quick, repeats, 0.0)
    rows = []

    def add(what: str, run: tuple[float, float], anchor: tuple[float, float] | None = None, goal: str = "") -> None:
        seconds, cpu = run
        ratio = f"{seconds / anchor[0]:.1f}x" if anchor else ""
        rows.append((what, seconds, cpu, ratio, goal))
        print(f"  {what:<52} {seconds:7.2f} s  cpu {cpu:6.2f} s  {ratio:>7}  {goal}", flush=True)

    run_child("import seat_env")  # byte-code compiled once
    t_gym = best(repeats, lambda: run_child("import gymnasium"))
    add("import gymnasium (anchor)", t_gym)
    add("import seat_env (warm)", best(repeats, lambda: run_child("import seat_env")), t_gym, "goal <= 0.5 s")

    t_cart = best(repeats, lambda: run_child(FIRST_STEP.format(extra="", env_id="CartPole-v1")))
    add("CartPole-v1: make + reset + first step (anchor)", t_cart)
    for env_id in ("SeatEnv/TruckSeat-v1", "SeatEnv/PaperSeat-v1"):
        code = FIRST_STEP.format(extra="\nimport seat_env", env_id=env_id)

        def cold():
            with tempfile.TemporaryDirectory() as cache:
                return run_child(code, env={"NUMBA_CACHE_DIR": cache})

        # cold repeats cost a full compile each: at most two
        add(f"{env_id}: first step, empty numba cache", best(min(repeats, 2), cold), t_cart, "goal <= 10 s")
        with tempfile.TemporaryDirectory() as cache:
            run_child(code, env={"NUMBA_CACHE_DIR": cache})
            add(f"{env_id}: first step, warm numba cache",
                best(repeats, lambda: run_child(code, env={"NUMBA_CACHE_DIR": cache})), t_cart)

    add("seat-env list", best(repeats, lambda: run_child(argv=["train.cli", "list"])), t_gym, "goal <= 1.5 s")
    with tempfile.TemporaryDirectory() as cache:
        qft = ["train.cli", "qft", "example", "--json"]
        add("seat-env qft example, empty result cache", run_child(argv=qft, env={"SEAT_ENV_CACHE_DIR": cache}))
        add("seat-env qft example, cached result",
            best(repeats, lambda: run_child(argv=qft, env={"SEAT_ENV_CACHE_DIR": cache})), t_gym, "goal <= 5 s")
    print()
    print("| what | s (wall) | s (CPU, user + sys) | x anchor | goal |")
    print("|---|---|---|---|---|")
    for what, s, cpu, ratio, goal in rows:
        print(f"| {what} | {s:.2f} | {cpu:.2f} | {ratio} | {goal} |")
    print_footer(t_start)


if __name__ == "__main__":
    main()
