"""Shared helpers of the benchmark scripts: machine description and best-of-N timing."""

from __future__ import annotations

import os
import platform
import time

import numpy as np


def machine_info() -> list[str]:
    import gymnasium
    import numba

    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        with open("/proc/loadavg") as f:
            load = " ".join(f.read().split()[:3])
    except OSError:
        load = "n/a"
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = os.cpu_count()
    return [
        f"CPU            : {cpu}",
        f"cores          : {os.cpu_count()} logical ({affinity} usable by this process), "
        f"numba threads {numba.config.NUMBA_NUM_THREADS}",
        f"load average   : {load} (1/5/15 min, at start)",
        f"python         : {platform.python_version()} ({platform.python_implementation()})",
        f"numpy          : {np.__version__}",
        f"numba          : {numba.__version__}",
        f"gymnasium      : {gymnasium.__version__}",
        f"platform       : {platform.platform()}",
    ]


def best_rate(fn, calls: int, repeats: int, target_s: float) -> float:
    """Best calls/s of ``fn`` over ``repeats`` timed blocks, each sized to about ``target_s``."""
    # calibrate the block size on a short run
    t0 = time.perf_counter()
    for _ in range(calls):
        fn()
    dt = max(time.perf_counter() - t0, 1e-9)
    block = max(calls, int(calls * target_s / dt))
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(block):
            fn()
        dt = time.perf_counter() - t0
        best = max(best, block / dt)
    return best


def parse_args(doc: str, quick: tuple[int, float], full: tuple[int, float], add_arguments=None):
    """``(args, repeats, target_s)`` from the command line (``--quick``), ``doc`` its help;
    ``add_arguments(parser)`` adds a script's own options."""
    import argparse

    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short run (< 30 s)")
    if add_arguments is not None:
        add_arguments(ap)
    args = ap.parse_args()
    repeats, target = quick if args.quick else full
    return args, repeats, target


def print_header(title: str, quick: bool, repeats: int, target: float) -> None:
    """The run's title, the machine and the timing protocol."""
    print(title + (" (--quick)" if quick else ""))
    for line in machine_info():
        print("  " + line)
    print(f"  timing         : best of {repeats} repeats of ~{target:g} s each, after warm-up")
    print()


def print_footer(t_start: float) -> None:
    """The load average at the end of the run and its total time (from ``t_start``)."""
    try:
        with open("/proc/loadavg") as f:
            load = " ".join(f.read().split()[:3])
    except OSError:
        load = "n/a"
    print(f"load average at end: {load}; total run time {time.perf_counter() - t_start:.1f} s")
