"""Where a task's first-use compile goes: numba's compile time per function, in a fresh process
with an empty numba cache (what a new install sees).

Each function's time is its own: numba's ``numba:compile`` event of that function less the events
of the functions compiled inside it (a callee is compiled while its caller is typed). LLVM's share
is the time spent inside numba's ``numba:llvm_lock`` events. This is the table behind
docs/integrations.md, "First use".

    python benchmarks/profile_compile.py                      # SeatEnv/TruckSeat-v1
    python benchmarks/profile_compile.py SeatEnv/PaperSeat-v1
    python benchmarks/profile_compile.py SeatEnv/TruckSeat-v1 --num-envs 8   # gym.make_vec's
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

from _common import machine_info  # noqa: E402  (sibling module of the scripts)

CHILD = r"""
import collections, sys, time
from numba.core import event

records = []


class Recorder(event.Listener):
    def on_start(self, e):
        records.append((time.perf_counter(), True, e.kind, e.data))

    def on_end(self, e):
        records.append((time.perf_counter(), False, e.kind, e.data))


recorder = Recorder()
for kind in ("numba:compile", "numba:llvm_lock"):
    event.register(kind, recorder)
t0 = time.perf_counter()
import gymnasium as gym
import seat_env  # noqa: F401

n_envs = int(sys.argv[2])
env = gym.make(sys.argv[1]) if n_envs == 0 else gym.make_vec(sys.argv[1], num_envs=n_envs)
env.reset(seed=0)
env.step(env.action_space.sample() * 0)
total = time.perf_counter() - t0

own = collections.Counter()
stack = []  # [name, time own time last resumed]
llvm, llvm_open = 0.0, []
for t, start, kind, data in records:
    if kind == "numba:compile":
        name = data["dispatcher"].py_func.__qualname__
        if start:
            if stack:
                own[stack[-1][0]] += t - stack[-1][1]
            stack.append([name, t])
        else:
            name, resumed = stack.pop()
            own[name] += t - resumed
            if stack:
                stack[-1][1] = t
    elif start:
        llvm_open.append(t)
    else:
        llvm += t - llvm_open.pop()
print(f"make + reset + first step: {total:.2f} s wall; numba compile {sum(own.values()):.2f} s, "
      f"of which LLVM {llvm:.2f} s")
for name, seconds in own.most_common():
    if seconds >= 0.02:
        print(f"  {seconds:6.2f} s  {name}")
"""


def main() -> None:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("env_id", nargs="?", default="SeatEnv/TruckSeat-v1")
    ap.add_argument("--num-envs", type=int, default=0, help="profile gym.make_vec with this many envs "
                    "(default: the single env, gym.make)")
    args = ap.parse_args()
    what = args.env_id if args.num_envs == 0 else f"make_vec({args.env_id}, num_envs={args.num_envs})"
    print(f"first-use compile of {what} (one fresh process, empty numba cache)")
    for line in machine_info():
        print("  " + line)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONWARNINGS="ignore",
                   PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))
        subprocess.run([sys.executable, "-c", CHILD, args.env_id, str(args.num_envs)], env=env, cwd=root,
                       check=True)


if __name__ == "__main__":
    main()
