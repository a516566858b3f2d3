"""Rendering cost of seat_env, against Gymnasium's CartPole-v1 ``rgb_array`` render in the same run.

Measured (best of a few repeats after a warm-up):

* ms per frame of ``env.render()`` with ``render_mode="rgb_array"``, one frame every 40 steps (a
  25 fps video's rate) with the 2 s trace full, on ``SeatEnv/TruckSeat-v1`` and ``PaperSeat-v1``
  (the env's figure, built at its first frame, is kept), and of
  ``seat_env.envs.render.render_frame`` (a fresh figure per frame: what an env's first frame
  costs);
* the anchor: ``CartPole-v1``'s ``rgb_array`` frame (pygame; skipped with a note when pygame is
  not installed);
* one 10 s ``TruckSeat-v1`` episode recorded by ``gymnasium.wrappers.RecordVideo`` at the default
  25 fps (``render_mode="rgb_array_list"``, 251 frames) and at 10 fps (101 frames), as wall and
  CPU time (this process and its ffmpeg child): stepping and drawing, then encoding (``close``;
  needs moviepy, else only the drawing is timed).

The script calls only what every version of seat_env has (``env.render()``, ``render_frame``), so
it also measures an older checkout for a before/after comparison (``PYTHONPATH=<checkout>``).

    python benchmarks/bench_render.py           # ~1-2 min
    python benchmarks/bench_render.py --quick   # < 1 min
"""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np

from _common import best_rate, parse_args, print_footer, print_header  # noqa: E402  (sibling module of the scripts)

EPISODE_ID = "SeatEnv/TruckSeat-v1"
STEPS_PER_FRAME = 40  # control steps between frames at the default 25 fps


def seat_frame(env_id: str, fresh: bool):
    """STEPS_PER_FRAME steps and one frame of ``env_id`` (``rgb_array``), resetting when an episode ends."""
    import gymnasium as gym

    from seat_env.envs.render import render_frame

    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    u = env.unwrapped
    action = np.zeros(1, np.float32)

    def frame():
        for _ in range(STEPS_PER_FRAME):
            _, _, term, trunc, _ = env.step(action)
            if term or trunc:
                env.reset()
        return render_frame(u.sim, 0, u._trace) if fresh else env.render()

    for _ in range(2500):  # past the first TRACE_WINDOW: the trace shows a full 2 s
        env.step(action)
    return frame


def cartpole_frame():
    import gymnasium as gym

    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # off-screen surfaces only; no display needed

    env = gym.make("CartPole-v1", render_mode="rgb_array")
    env.reset(seed=0)

    def frame():
        _, _, term, trunc, _ = env.step(1)
        if term or trunc:
            env.reset()
        return env.render()

    return frame


def cpu_s() -> float:
    """CPU seconds of this process and its finished children (RecordVideo's ffmpeg)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def record_episode(video: bool, fps: float) -> tuple[int, float, float, float, float]:
    """``(frames, draw wall s, draw CPU s, encode wall s, encode CPU s)`` of one episode of EPISODE_ID."""
    import gymnasium as gym

    env = gym.make(EPISODE_ID, render_mode="rgb_array_list", render_fps=fps)
    folder = os.path.join(tempfile.mkdtemp(prefix="bench_render_"), "videos")
    if video:
        from gymnasium.wrappers import RecordVideo

        env = RecordVideo(env, folder, disable_logger=True)
    action = np.zeros(1, np.float32)
    w0, c0 = time.perf_counter(), cpu_s()
    env.reset(seed=0)
    n = 0 if video else len(env.render())
    while True:
        _, _, term, trunc, _ = env.step(action)
        if not video:
            n += len(env.render())
        if term or trunc:
            break
    if video:
        n = len(env.recorded_frames)
    w1, c1 = time.perf_counter(), cpu_s()
    env.close()  # RecordVideo encodes here
    return n, w1 - w0, c1 - c0, time.perf_counter() - w1, cpu_s() - c1


def main() -> None:
    import importlib.util
    import warnings

    doc = __doc__ or ""
    args, repeats, target = parse_args(doc, quick=(2, 0.5), full=(3, 2.0))
    t_start = time.perf_counter()
    print_header("seat_env render benchmark", args.quick, repeats, target)
    warnings.filterwarnings("ignore", message=".*env.render.*")  # RecordVideo on the skipped steps

    import seat_env  # noqa: F401  (registers the ids)

    t0 = time.perf_counter()
    seat_frame(EPISODE_ID, fresh=False)()
    print(f"warm-up (numba compile / cache load, first figure): {time.perf_counter() - t0:.1f} s")
    print()

    rows = []
    if importlib.util.find_spec("pygame") is not None:
        cart = best_rate(cartpole_frame(), 20, repeats, target)
        rows.append(("CartPole-v1 rgb_array (anchor)", cart))
    else:
        cart = None
        print("  (anchor skipped: CartPole-v1's rgb_array render needs pygame)")
    for env_id in (EPISODE_ID, "SeatEnv/PaperSeat-v1"):
        name = env_id.split("/")[1]
        rows.append((f"{name} env.render() (kept figure)", best_rate(seat_frame(env_id, False), 3, repeats, target)))
    rows.append((f"{EPISODE_ID.split('/')[1]} render_frame (fresh figure)",
                 best_rate(seat_frame(EPISODE_ID, True), 2, repeats, target)))
    print(f"One frame (seat_env: 960x480, after {STEPS_PER_FRAME} steps; CartPole: 600x400, after one step):")
    print(f"  {'':<44} {'ms/frame':>9} {'frames/s':>9} {'× CartPole':>11}")
    for label, rate in rows:
        ratio = f"{cart / rate:>11.0f}" if cart else f"{'n/a':>11}"
        print(f"  {label:<44} {1e3 / rate:>9.2f} {rate:>9.1f} {ratio}")
    print()

    video = importlib.util.find_spec("moviepy") is not None
    for fps in (25, 10):
        n, dw, dc, ew, ec = record_episode(video, fps)
        print(f"One 10 s {EPISODE_ID} episode at {fps} fps ({n} frames), "
              + ("gymnasium.wrappers.RecordVideo:" if video else "rgb_array_list (moviepy missing: no encoding):"))
        print(f"  stepping + drawing : {dw:6.1f} s wall, {dc:6.1f} s CPU ({1e3 * dc / n:.1f} ms CPU a frame)")
        if video:
            print(f"  encoding (close)   : {ew:6.1f} s wall, {ec:6.1f} s CPU")
            print(f"  whole episode      : {dw + ew:6.1f} s wall, {dc + ec:6.1f} s CPU")
        print()
    print_footer(t_start)


if __name__ == "__main__":
    main()
