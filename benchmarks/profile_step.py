"""Where a vector env's step time goes, function by function: Linux ``perf`` samples of the
compiled step, attributed to the numba functions whose machine code they fall in.

numba's JIT code has no symbols that ``perf`` can read. The child process compiles the step with
an empty numba cache (so each compiled library still holds its object code), reads each
library's symbol table with ``nm`` and its load address from LLVM, and writes the map; the
samples are then binned by the nearest function start below them. Functions IR-inlined into
another count as that one (the physics kernel ``_step_block`` holds its RK4 stages and
right-hand side). Needs ``perf`` and ``nm`` (binutils); the step runs single-threaded, so the
shares are those of one core.

    python benchmarks/profile_step.py                         # TruckSeat-v1, N = 4096
    python benchmarks/profile_step.py SeatEnv/PaperSeat-v1 1024
"""

from __future__ import annotations

import bisect
import collections
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

from _common import machine_info  # noqa: E402  (sibling module of the scripts)

CHILD = r"""
import gc, json, subprocess, sys, time, warnings
warnings.simplefilter("ignore")
import numba, numpy as np, gymnasium as gym, seat_env
from numba.core.registry import CPUDispatcher

numba.set_num_threads(1)
env_id, n, steps, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
env = gym.make_vec(env_id, num_envs=n)
env.reset(seed=0)
action = np.zeros((n, 1), np.float32)
for _ in range(20):
    env.step(action)
symbols = {}
for k, d in enumerate(o for o in gc.get_objects() if isinstance(o, CPUDispatcher)):
    for cres in d.overloads.values():
        lib = cres.library
        try:
            blob = lib._get_compiled_object()
        except RuntimeError:  # loaded from a cache: no object code to read
            continue
        path = f"{out}.{k}.o"
        with open(path, "wb") as f:
            f.write(blob)
        table = {}
        for line in subprocess.run(["nm", "--defined-only", path], capture_output=True, text=True).stdout.splitlines():
            parts = line.split()
            if len(parts) == 3 and parts[1] in "tT":
                table[parts[2]] = int(parts[0], 16)
        top = cres.fndesc.mangled_name
        if top in table:
            base = lib._codegen._engine.get_function_address(top) - table[top]
            symbols.update({name: base + off for name, off in table.items()})
t0 = time.perf_counter()
for _ in range(steps):
    env.step(action)
dt = (time.perf_counter() - t0) / steps
with open(out, "w") as f:
    json.dump({"symbols": symbols, "us_per_step": dt * 1e6}, f)
"""


def _short(mangled: str) -> str:
    """``_ZN8seat_env4envs6_shell10_end_blockB4v129...`` -> ``seat_env.envs._shell._end_block``."""
    m = re.match(r"_ZN(.*)", mangled)
    if not m:
        return mangled
    rest, parts = m.group(1), []
    while rest and rest[0].isdigit():
        k = re.match(r"\d+", rest).group(0)
        rest = rest[len(k):]
        parts.append(rest[:int(k)])
        rest = rest[int(k):]
    name = ".".join(parts) or mangled
    return re.sub(r"B\d.*$", "", name)


def main() -> None:
    env_id = sys.argv[1] if len(sys.argv) > 1 else "SeatEnv/TruckSeat-v1"
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 4096
    steps = 400
    for tool in ("perf", "nm"):
        if shutil.which(tool) is None:
            sys.exit(f"profile_step needs `{tool}` on PATH")
    print(f"seat_env step profile: {env_id}, N = {n}, {steps} steps, one numba thread")
    for line in machine_info():
        print("  " + line)
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, "cache"))
        data, out = os.path.join(tmp, "perf.data"), os.path.join(tmp, "symbols.json")
        print("compiling the step with an empty cache (about a minute), then sampling ...", flush=True)
        subprocess.run(["perf", "record", "-q", "-o", data, sys.executable, "-c", CHILD, env_id, str(n), str(steps),
                        out], env=env, check=True, stdout=subprocess.DEVNULL)
        info = json.load(open(out))
        script = subprocess.run(["perf", "script", "-i", data, "-F", "ip,dso"], capture_output=True,
                                text=True).stdout
    items = sorted((a, name) for name, a in info["symbols"].items())
    starts = [a for a, _ in items]
    counts: collections.Counter = collections.Counter()
    other = 0
    for line in script.splitlines():
        parts = line.split()
        if len(parts) < 2:
            continue
        if "perf-" in parts[1] or "JIT" in parts[1]:
            k = bisect.bisect_right(starts, int(parts[0], 16)) - 1
            counts[_short(items[k][1]) if k >= 0 else "?"] += 1
        else:
            other += 1
    jit = sum(counts.values())
    print(f"\n{info['us_per_step']:.0f} µs per step under perf ({info['us_per_step'] / n * 1e3:.0f} ns per env-step);"
          f" compiled code {jit} samples, everything else (Python, numpy, the compile itself) {other}\n")
    print(f"{'share of compiled code':>24}  function")
    for name, c in counts.most_common(20):
        print(f"{100 * c / jit:23.1f}%  {name}")


if __name__ == "__main__":
    main()
