"""Environment-level throughput of seat_env, as ratios against Gymnasium's CartPole-v1.

Both sides run with their default wrappers and a constant valid action (seat_env: 0.0,
CartPole: push right), resetting when an episode ends. Anchors measured in the same run:

* single env: ``gym.make("SeatEnv/TruckSeat-v1")`` / ``PaperSeat-v1`` vs ``gym.make("CartPole-v1")``;
* batched: ``gym.make_vec("SeatEnv/TruckSeat-v1", num_envs=N)`` vs
  ``gym.make_vec("CartPole-v1", num_envs=N, vectorization_mode="vector_entry_point")``, N = 8, 64, 4096
  (both autoreset themselves);
* the seat-test rig: ``gym.make("SeatEnv/SeatTest-v0")`` and its vector env at N = 3 (the seat
  test's batch) and 8, against the same anchors.

Every figure is the best of a few repeats after a warm-up (numba compiles on first call).
``--runs K`` measures everything K times and judges the goals by the median ratio of the runs
(one run's ratio moves with the host's speed by up to ±30 %, CartPole's too).

    python benchmarks/bench_envs.py                    # ~1-2 min
    python benchmarks/bench_envs.py --quick            # < 30 s
    python benchmarks/bench_envs.py --quick --runs 3   # the goals by the median of three runs
"""

from __future__ import annotations

import time

import numpy as np

from _common import best_rate, parse_args, print_footer, print_header  # noqa: E402  (sibling module of the scripts)


def single_stepper(env_id: str, action):
    """``step`` of ``gym.make(env_id)`` (default wrappers), constant action, reset when done."""
    import gymnasium as gym

    env = gym.make(env_id)
    env.reset(seed=0)
    counts = {"steps": 0, "episodes": 0}
    step_fn, reset_fn = env.step, env.reset

    def step():
        _, _, term, trunc, _ = step_fn(action)
        counts["steps"] += 1
        if term or trunc:
            counts["episodes"] += 1
            reset_fn()

    return step, env, counts


def vector_stepper(env_id: str, n: int, action, **kw):
    import gymnasium as gym

    env = gym.make_vec(env_id, num_envs=n, **kw)
    env.reset(seed=0)
    actions = np.repeat(np.asarray(action)[None], n, 0)
    step_fn = env.step

    def step():
        step_fn(actions)            # vector envs autoreset themselves

    return step, env


#: Batch sizes of the vector rows: a typical on-policy learner's (8), a mid-size batch and the
#: size of the vector floor.
VECTOR_NS = (8, 64, 4096)
#: Single envs measured: the two of the goals, then the road tasks (their excitation is sampled
#: by a separate compiled call each step, not inside the fused step).
SINGLE_IDS = ("SeatEnv/TruckSeat-v1", "SeatEnv/PaperSeat-v1", "SeatEnv/TruckSeatRoad-v0", "SeatEnv/TruckSeatBump-v1",
              "SeatEnv/SeatTest-v0")
#: The seat-test rig's vector env at the seat test's batch (its three runs) and a learner's.
RIG_VECTOR_NS = (3, 8)


# --------------------------------------------------------------------------- main
#: The goals the summary judges (docs/performance.md): ``(what, row label, floor)``.
GOALS = (("TruckSeat single env >= 2× CartPole (goal)", "gym.make(TruckSeat-v1)", 2.0),
         ("TruckSeat single env >= 1.5× CartPole (floor)", "gym.make(TruckSeat-v1)", 1.5),
         ("PaperSeat single env >= 2× CartPole (goal)", "gym.make(PaperSeat-v1)", 2.0),
         ("TruckSeat N=4096 >= 0.25× CartPole vector env (floor)", "make_vec(TruckSeat, 4096)", 0.25))


def measure(repeats: int, target: float) -> dict[str, float]:
    """One run: prints its tables and returns ``{row label: ratio to its CartPole anchor}``."""
    seat_action = np.zeros(1, dtype=np.float32)
    cart_action = 1
    results = []   # (label, N, calls/s, anchor label, anchor calls/s, note)

    fn, env, cnt = single_stepper("CartPole-v1", cart_action)
    cart1 = best_rate(fn, 2000, repeats, target)
    cart_ep = cnt["steps"] / max(cnt["episodes"], 1)
    env.close()
    for env_id in SINGLE_IDS:
        fn, env, cnt = single_stepper(env_id, seat_action)
        rate = best_rate(fn, 500, repeats, target)
        note = f"{cnt['episodes']} episode ends in {cnt['steps']:,} steps"
        results.append((f"gym.make({env_id.split('/')[1]})", 1, rate,
                        "gym.make(CartPole-v1)", cart1, note))
        env.close()
    cart_note = f"CartPole, action {cart_action}: mean episode {cart_ep:.1f} steps (reset included)"

    cart_rates: dict[int, float] = {}  # one CartPole anchor per N, for every row of that N
    vector_rows = (("TruckSeat", "SeatEnv/TruckSeat-v1", VECTOR_NS, {}),
                   ("SeatTest", "SeatEnv/SeatTest-v0", RIG_VECTOR_NS, {"vectorization_mode": "vector_entry_point"}))
    for name, env_id, ns, kw in vector_rows:
        for n in ns:
            if n not in cart_rates:
                fn, env = vector_stepper("CartPole-v1", n, cart_action, vectorization_mode="vector_entry_point")
                cart_rates[n] = best_rate(fn, 20, repeats, target)
                env.close()
            fn, env = vector_stepper(env_id, n, seat_action, **kw)
            rate = best_rate(fn, 5 if n == 4096 else 50, repeats, target)
            env.close()
            results.append((f"make_vec({name}, {n})", n, rate,
                            f"make_vec(CartPole, {n}, vector_entry_point)", cart_rates[n], ""))

    print("Anchors (Gymnasium CartPole-v1, same run):")
    print(f"  {'anchor':<44} {'N':>5} {'µs/call':>10} {'env-steps/s':>13}")
    seen = set()
    for _, n, _, alabel, arate, _ in results:
        if alabel in seen:
            continue
        seen.add(alabel)
        print(f"  {alabel:<44} {n:>5} {1e6 / arate:>10.2f} {arate * n:>13,.0f}")
    print(f"  ({cart_note})")
    print()

    print("seat_env environments (one step = one 1 ms control period; constant action 0.0):")
    hdr = (f"  {'env':<28} {'N':>5} {'µs/call':>10} {'µs/env-step':>12} {'env-steps/s':>13}"
           f" {'× CartPole':>11}")
    print(hdr)
    print("  " + "-" * (len(hdr) - 2))
    ratio = {}
    for label, n, rate, _, arate, note in results:
        ratio[label] = rate / arate
        print(f"  {label:<28} {n:>5} {1e6 / rate:>10.2f} {1e6 / (rate * n):>12.4f} {rate * n:>13,.0f}"
              f" {rate / arate:>10.2f}×" + (f"   ({note})" if note else ""))
    print("  (× CartPole = env-steps/s over the CartPole anchor with the same N and wrappers:")
    print("   gym.make for N=1, make_vec(..., vectorization_mode='vector_entry_point') for N>1)")
    print()
    return ratio


def main() -> None:
    def add_runs(ap) -> None:
        ap.add_argument("--runs", type=int, default=1, metavar="K",
                        help="measure K times; judge the goals by the median ratio (default 1)")

    args, repeats, target = parse_args(__doc__, quick=(3, 0.3), full=(5, 1.5), add_arguments=add_runs)
    if args.runs < 1:
        raise SystemExit(f"--runs must be >= 1, got {args.runs}")

    import seat_env  # noqa: F401  (registers SeatEnv/*)

    print_header("seat_env environment benchmark", args.quick, repeats, target)
    t_start = time.perf_counter()
    seat_action = np.zeros(1, dtype=np.float32)

    # warm-up: numba compiles / loads its cache on the first env step of each size
    t0 = time.perf_counter()
    for env_id in SINGLE_IDS:
        fn, env, _ = single_stepper(env_id, seat_action)
        for _ in range(20):
            fn()
        env.close()
    for n in VECTOR_NS:
        fn, env = vector_stepper("SeatEnv/TruckSeat-v1", n, seat_action)
        for _ in range(5):
            fn()
        env.close()
    print(f"warm-up (numba compile / cache load): {time.perf_counter() - t0:.1f} s")
    print()

    runs = []
    for k in range(args.runs):
        if args.runs > 1:
            print(f"=== run {k + 1} of {args.runs}")
        runs.append(measure(repeats, target))

    summary = "the median of " + f"{args.runs} runs" if args.runs > 1 else "one run"
    print(f"Goals ({summary}; docs/performance.md):")
    for what, label, floor in GOALS:
        values = [r[label] for r in runs]
        med = float(np.median(values))
        spread = f"  [{min(values):.2f}–{max(values):.2f}]" if len(values) > 1 else ""
        print(f"  {what:<66}: {med:.2f}×{spread} -> {'met' if med >= floor else 'NOT met'}")
    print()
    print_footer(t_start)


if __name__ == "__main__":
    main()
