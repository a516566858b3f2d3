"""Raw physics-kernel throughput of seat_env, as ratios against Gymnasium's CartPole.

One step is one 1 ms control period (``dt = 1e-3``): the truck kernel runs 4 RK4 substeps,
the seat-only kernel 1. Anchors measured in the same run:

* N = 1: ``gym.make("CartPole-v1").unwrapped.step`` (raw CartPole physics, no wrappers);
* N > 1: ``gymnasium.envs.classic_control.cartpole.CartPoleVectorEnv(num_envs=N).step``.

Every figure is the best of a few repeats after a warm-up (numba compiles on first call).

    python benchmarks/bench_physics.py           # ~1-2 min
    python benchmarks/bench_physics.py --quick   # < 30 s
"""

from __future__ import annotations

import time

import numpy as np

from _common import best_rate, parse_args, print_footer, print_header  # noqa: E402  (sibling module of the scripts)


# --------------------------------------------------------------------------- workloads
def truck_stepper(n: int):
    from seat_env.dynamics.truck import N_TRUCK_OUT, N_TRUCK_STATE, truck_step
    from seat_env.params import ModelParams, pack_truck

    state = np.zeros((N_TRUCK_STATE, n))
    params = np.ascontiguousarray(np.repeat(pack_truck(ModelParams())[:, None], n, 1))
    # Sustained excitation (so the state never decays into subnormal numbers): the road knots
    # alternate between 0 and 5 mm every period, the spool command between ±10 µm.
    lo, hi = np.zeros((4, n)), np.zeros((4, n))
    hi[:2] = 0.005
    knots = ((lo, hi), (hi, lo))
    spools = (np.full(n, 1e-5), np.full(n, -1e-5))
    out = np.empty((N_TRUCK_OUT, n))
    k = [0]

    def step():
        k[0] ^= 1
        road0, road1 = knots[k[0]]
        truck_step(state, params, road0, road1, spools[k[0]], 1e-3, 4, out=out)

    return step, state


def seat_stepper(n: int):
    from seat_env.dynamics.seat_only import seat_only_step
    from seat_env.params import ModelParams, pack_seat_only

    state = np.zeros((2, n))
    params = np.ascontiguousarray(np.repeat(pack_seat_only(ModelParams().seat)[:, None], n, 1))
    # sustained excitation, as for the truck: floor knots alternate 0 / 5 mm, force ±10 N
    lo, hi = np.zeros((2, n)), np.zeros((2, n))
    hi[0] = 0.005
    knots = ((lo, hi), (hi, lo))
    forces = (np.full(n, 10.0), np.full(n, -10.0))
    out = np.empty((1, n))
    k = [0]

    def step():
        k[0] ^= 1
        knots0, knots1 = knots[k[0]]
        seat_only_step(state, params, knots0, knots1, forces[k[0]], 1e-3, 1, out=out)

    return step, state


def cartpole_single_stepper():
    import gymnasium as gym

    env = gym.make("CartPole-v1").unwrapped
    env.reset(seed=0)
    raw = env.step
    reset = env.reset
    k = [0]

    def step():
        # alternate pushes keep the pole up for a while; reset (rarely) when it falls
        k[0] ^= 1
        if raw(k[0])[2]:
            reset()

    return step, env


def cartpole_vector_stepper(n: int):
    from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

    env = CartPoleVectorEnv(num_envs=n)
    env.reset(seed=0)
    a = [np.zeros(n, dtype=np.int64), np.ones(n, dtype=np.int64)]
    k = [0]

    def step():
        k[0] ^= 1
        env.step(a[k[0]])           # autoresets internally

    return step, env


# --------------------------------------------------------------------------- main
def main() -> None:
    args, repeats, target = parse_args(__doc__, quick=(3, 0.15), full=(7, 0.5))

    print_header("seat_env physics-kernel benchmark", args.quick, repeats, target)

    t_start = time.perf_counter()
    sizes = (1, 64, 4096)

    # warm-up: numba compiles (or loads its cache) on the first call of each kernel variant
    t0 = time.perf_counter()
    for n in sizes:
        for make in (truck_stepper, seat_stepper):
            fn, _ = make(n)
            for _ in range(3):
                fn()
    print(f"warm-up (numba compile / cache load): {time.perf_counter() - t0:.1f} s")
    print()

    anchors = {}
    fn, _ = cartpole_single_stepper()
    anchors[1] = best_rate(fn, 2000, repeats, target)
    for n in sizes[1:]:
        fn, _ = cartpole_vector_stepper(n)
        anchors[n] = best_rate(fn, 50, repeats, target)

    rows = []
    for name, make in (("truck (12 states, 4 RK4 sub)", truck_stepper),
                       ("seat-only (2 states, 1 RK4)", seat_stepper)):
        for n in sizes:
            fn, state = make(n)
            calls = 2000 if n == 1 else (200 if n == 64 else 20)
            rate = best_rate(fn, calls, repeats, target)
            if not np.all(np.isfinite(state)):
                raise RuntimeError(f"{name}, N={n}: state became non-finite")
            rows.append((name, n, rate))

    anchor_name = {1: "CartPole-v1 unwrapped.step", 64: "CartPoleVectorEnv(64).step",
                   4096: "CartPoleVectorEnv(4096).step"}
    print("Anchors (Gymnasium CartPole, same run):")
    print(f"  {'anchor':<32} {'N':>5} {'µs/call':>10} {'env-steps/s':>13}")
    for n in sizes:
        r = anchors[n]
        print(f"  {anchor_name[n]:<32} {n:>5} {1e6 / r:>10.3f} {r * n:>13,.0f}")
    print()

    print("seat_env physics kernels (one step = one 1 ms control period):")
    hdr = (f"  {'kernel':<30} {'N':>5} {'µs/call':>10} {'µs/env-step':>12} {'env-steps/s':>13}"
           f" {'× CartPole':>11}")
    print(hdr)
    print("  " + "-" * (len(hdr) - 2))
    for name, n, rate in rows:
        env_rate = rate * n
        ratio = env_rate / (anchors[n] * n)
        print(f"  {name:<30} {n:>5} {1e6 / rate:>10.3f} {1e6 / env_rate:>12.4f} {env_rate:>13,.0f}"
              f" {ratio:>10.2f}×")
    print("  (× CartPole = env-steps/s over the anchor with the same N: raw CartPole step for N=1,")
    print("   CartPoleVectorEnv for N>1)")
    print()

    truck = {n: r for name, n, r in rows if name.startswith("truck")}
    single_us = 1e6 / truck[1]
    big = truck[4096] * 4096
    print("Goals:")
    print(f"  truck single physics step well under 2 µs : {single_us:.3f} µs  -> "
          f"{'met' if single_us < 2.0 else 'NOT met'}")
    print(f"  truck N=4096 >= 2 M env-steps/s          : {big / 1e6:.2f} M/s -> "
          f"{'met' if big >= 2e6 else 'NOT met'}")
    print()
    print_footer(t_start)


if __name__ == "__main__":
    main()
