"""``seat-env seat-test``: a seat test after ISO 10326-1 on the rig, and its certificate.

>>> from train.seat_test import main
>>> main(["--policy", "passive", "--classes", "EM6", "--duration", "5", "--out", "cert"])  # doctest: +SKIP

For each input class and load, three runs (the ``--seeds``, default 0, 1, 2: three records of
the class) on ``SeatEnv/SeatTest-v0``, each giving its SEAT value; their mean and whether every
run lies within ±5 % of it (ISO 10326-1's repeatability rule). Then the damping test: the
seat with its inert mass on the swept sine of :func:`seat_env.envs.seat_test.damping_sweep`
(0.2–5 Hz, the band bracketing the chapter's seat resonance; docs/seat-test.md), its
transmissibility ``|H(f)| = sqrt(Σ|C(f)|² / Σ|P(f)|²)`` over 1/12-octave bands of the cushion's
and the platform's spectra, the resonance frequency (the band of the largest ``|H|``) and the
peak. The inert mass is 75 kg, or 60 kg for an active suspension (docs/seat-test.md): 75 kg for
the ``passive`` and ``locked`` policies, 60 kg for every other (``--damping-load`` overrides).

Writes ``DIR/certificate.md`` (SEAT per class and load with the ±5 % check, the resonance and
peak, end-stop hits; no pass/fail marks: the machine standards' SEAT limits are not in
seat_env's sources), ``DIR/transmissibility.png`` (the resonance marked) and
``DIR/certificate.json``. Progress goes to stderr.

The standard's records are longer than a quick look needs: ``--duration`` (default 60 s) and
``--damping-duration`` (default 60 s) shorten them, e.g. ``--duration 10 --damping-duration
20`` for the four reference policies on two classes in a few minutes on two cores
(``--jobs 2``). Policies are resolved as ``seat-env evaluate`` resolves them
(:func:`train.evaluate.resolve_policy`: a baseline name, ``sb3:PATH``, ``learned:NAME``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, Sequence

import numpy as np

__all__ = ["main", "run_episode", "run_episodes", "observation_layout", "check_fits_rig", "transmissibility_bands", "repeatability", "seat_test", "REPEATABILITY",
           "BANDS_PER_OCTAVE", "PASSIVE_POLICIES"]

#: ISO 10326-1's repeatability rule: every run's SEAT within this fraction of the runs' mean.
REPEATABILITY = 0.05
#: Resolution of the damping test's transmissibility (bands per octave).
BANDS_PER_OCTAVE = 12
#: Policies that leave the suspension passive: their damping test uses the 75 kg inert mass.
PASSIVE_POLICIES = ("passive", "locked")
_STANDARD_NOTE = ("ISO 10326-1 sets no pass/fail limit; the machine standards do, and their SEAT limits are not in "
                  "seat_env's sources, so this certificate shows values without pass/fail marks.")


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def observation_layout(pol: Any) -> str:
    """The rig's observation layout (``seat_env.envs.seat_test.RIG_OBSERVATIONS``) a resolved
    policy reads: ``"truck"`` for a model trained on a task of the truck model (its ``trained_on``,
    from its sidecar), the rig's own ``"rig"`` for every other (the references read entries by
    name). A model trained on another model's task (PaperSeat's seat-only model: other scales, a
    force command) is refused (``ValueError`` naming its env): the rig shows it no input it read."""
    import gymnasium as gym

    from seat_env.envs import make_config
    from seat_env.envs.seat_test import RIG_ID

    trained = getattr(pol, "trained_on", None)
    if not trained or trained == RIG_ID:
        return "rig"
    try:
        task = gym.spec(trained).kwargs
    except gym.error.Error as exc:
        raise ValueError(f"policy trained on {trained!r}: not a registered env ({exc})") from None
    model = make_config(**task).model if "task" in task else None
    if model != "truck":
        raise ValueError(f"policy trained on {trained!r} does not fit the rig: the rig shows the truck tasks' "
                         f"observation or its own, not that env's ({model or 'not a seat task'} model)")
    return "truck"


def _rig_with_policy(policy: Any, env_kwargs: dict[str, Any], num_envs: int | None = None) -> tuple[Any, Any]:
    """The rig (in the layout the policy reads) and the resolved policy: the single rig, or with
    ``num_envs`` the native vector rig of that many envs."""
    import gymnasium as gym

    import seat_env  # noqa: F401  (registers the rig)

    from .evaluate import resolve_policy

    def rig(**kwargs: Any) -> Any:
        if num_envs is None:
            return gym.make("SeatEnv/SeatTest-v0", **kwargs)
        return gym.make_vec("SeatEnv/SeatTest-v0", num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs)

    env = rig(**env_kwargs)
    pol = resolve_policy(policy, env)
    layout = observation_layout(pol)
    if layout != env.unwrapped.observation:
        env.close()
        env = rig(**{**env_kwargs, "observation": layout})
    return env, pol


def check_fits_rig(policy: Any, env_kwargs: dict[str, Any] | None = None) -> str:
    """Refuse (``ValueError`` naming it) a policy that does not fit the rig's spaces: one action
    from a batch of one of the rig's first observation (as :func:`run_episodes` feeds it), in the
    layout it reads. Returns that layout."""
    env, pol = _rig_with_policy(policy, {"input_class": "EM6", "episode_duration": 2.0, **dict(env_kwargs or {})})
    obs, info = env.reset(seed=0)
    names = env.unwrapped.observation_names
    try:
        pol.reset(info["nominal_params"], 1)
        action, _ = pol.predict(obs[None, :], deterministic=True)
    except (ValueError, RuntimeError, IndexError, KeyError) as exc:
        raise ValueError(f"policy {policy!r} does not fit the rig: it cannot act on the rig's observation "
                         f"({len(names)} entries {names}): {type(exc).__name__}: {exc}") from None
    finally:
        env.close()
    if np.size(action) != 1:
        raise ValueError(f"policy {policy!r} does not fit the rig: it gives an action of shape {np.shape(action)}, "
                         f"the rig takes one spool command per env, shape (1, 1) for a batch of one")
    return env.unwrapped.observation


def run_episodes(policy: Any, env_kwargs: dict[str, Any], seeds: Sequence[int],
                 keep_records: bool = False) -> list[dict[str, Any]]:
    """One episode per record seed of ``policy`` (a name or a policy object) on the rig, in the
    observation layout it reads (:func:`observation_layout`), all in one
    ``SeatTestVectorEnv`` (env ``i`` steps as the single rig with ``seeds[i]``): per seed its
    episode metrics and, with ``keep_records``, the platform and cushion acceleration records (m/s²)."""
    from seat_env.envs import unbatch_info

    n = len(seeds)
    venv, pol = _rig_with_policy(policy, env_kwargs, num_envs=n)
    rigs = venv.unwrapped._rigs
    obs, info = venv.reset(seed=list(seeds))
    pol.reset(venv.unwrapped.nominal_params(), n)
    out: list[dict[str, Any] | None] = [None] * n
    pending = np.ones(n, dtype=bool)  # envs whose first episode has not ended
    while pending.any():
        action, _ = pol.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = venv.step(np.asarray(action).reshape(n, 1))
        ended = (terminated | truncated) & pending
        pending &= ~ended
        for i in np.flatnonzero(ended):
            res = {"metrics": {k: float(v) for k, v in unbatch_info(info["episode_metrics"], i).items()},
                   "terminated": bool(terminated[i]), "seed": int(seeds[i])}
            if keep_records:  # this step's records: the vector env resets env i at the next step
                res["platform_accel"] = rigs.platform_accel[i].copy()
                res["cushion_accel"] = rigs.cushion[i].copy()
            out[i] = res
    venv.close()
    return out  # type: ignore[return-value]


def run_episode(policy: Any, env_kwargs: dict[str, Any], seed: int, keep_records: bool = False) -> dict[str, Any]:
    """:func:`run_episodes` for one seed."""
    return run_episodes(policy, env_kwargs, [seed], keep_records)[0]


def transmissibility_bands(platform: np.ndarray, cushion: np.ndarray, fs: float, band: tuple[float, float],
                           per_octave: int = BANDS_PER_OCTAVE) -> tuple[np.ndarray, np.ndarray]:
    """``(centre frequencies Hz, |H|)`` over fractional-octave bands of ``band``: the square root
    of the cushion's over the platform's spectral energy in each band (module docstring)."""
    p = np.fft.rfft(np.asarray(platform, dtype=float))
    c = np.fft.rfft(np.asarray(cushion, dtype=float))
    f = np.fft.rfftfreq(len(platform), 1.0 / fs)
    n = int(math.floor(per_octave * math.log2(band[1] / band[0])))
    edges = band[0] * 2.0 ** (np.arange(n + 1) / per_octave)
    centres, mags = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = (f >= lo) & (f < hi)
        ep = float(np.sum(np.abs(p[inside]) ** 2))
        if inside.any() and ep > 0:
            centres.append(math.sqrt(lo * hi))
            mags.append(math.sqrt(float(np.sum(np.abs(c[inside]) ** 2)) / ep))
    return np.array(centres), np.array(mags)


def repeatability(values: Sequence[float]) -> dict[str, Any]:
    """Mean, largest relative deviation from it and whether every value is within ±5 %."""
    v = np.asarray(values, dtype=float)
    mean = float(np.mean(v))
    dev = float(np.max(np.abs(v - mean)) / mean) if mean > 0 else math.inf
    return {"mean": mean, "max_deviation": dev, "within": bool(dev <= REPEATABILITY)}


def _job(args: tuple) -> list[dict[str, Any]]:
    policy, kwargs, seeds, keep = args
    return run_episodes(policy, kwargs, seeds, keep)


def seat_test(policy: str, classes: Sequence[str], loads: Sequence[str], seeds: Sequence[int], duration: float,
              damping_duration: float, damping_load: str | None = None, jobs: int = 1) -> dict[str, Any]:
    """The whole procedure (module docstring) as a JSON-able dict: the runs of each class and load
    in one vector env (one job), the damping sweep in another."""
    from seat_env.envs.seat_test import RIG_LOADS, SWEEP, SWEEP_BAND_HZ, _load_mass
    from seat_env.params import ModelParams
    from seat_env.road.shaker import input_class

    for c in classes:
        input_class(c)  # unknown classes fail before any run, naming the class
    masses = {ld: _load_mass(ld, ModelParams()) for ld in loads}
    if damping_load is None:
        damping_load = "rigid_75" if policy in PASSIVE_POLICIES else "rigid_60"
    damping_mass = _load_mass(damping_load, ModelParams())
    layout = check_fits_rig(policy)  # before any run
    todo = [(c, ld) for c in classes for ld in loads]
    tasks = [(policy, {"input_class": c, "load": ld, "episode_duration": duration}, list(seeds), False) for c, ld in todo]
    tasks.append((policy, {"input_class": SWEEP, "load": damping_load, "episode_duration": damping_duration}, [0], True))
    t0 = time.perf_counter()
    results: list[list[dict[str, Any]]] = []

    def progress(k: int, res: list[dict[str, Any]]) -> None:
        label = "damping sweep" if k == len(todo) else f"{todo[k][0]} {todo[k][1]} seeds {list(seeds)}"
        extra = "" if k == len(todo) else " SEAT " + ", ".join(f"{r['metrics']['seat_value']:.3f}" for r in res)
        _log(f"[seat-test {policy}] {k + 1}/{len(tasks)} {label}{extra} ({time.perf_counter() - t0:.0f} s)")

    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            for k, res in enumerate(pool.map(_job, tasks)):
                progress(k, res)
                results.append(res)
    else:
        for k, task in enumerate(tasks):
            res = _job(task)
            progress(k, res)
            results.append(res)

    rows = []
    for c in classes:
        for ld in loads:
            runs = results[todo.index((c, ld))]
            seat = [r["metrics"]["seat_value"] for r in runs]
            rows.append({"class": c, "load": ld, "load_mass_kg": masses[ld], "seeds": list(seeds),
                         "seat_values": seat, **{f"seat_{k}": v for k, v in repeatability(seat).items()},
                         "end_stop_hits": [r["metrics"]["end_stop_hits"] for r in runs],
                         "max_stroke_m": [r["metrics"]["max_stroke"] for r in runs],
                         "awk_platform": [r["metrics"]["awk_platform"] for r in runs],
                         "awk_seat": [r["metrics"]["awk_seat"] for r in runs],
                         "terminated": any(r["terminated"] for r in runs)})
    sweep = results[-1][0]
    f, h = transmissibility_bands(sweep["platform_accel"], sweep["cushion_accel"], 1000.0, SWEEP_BAND_HZ)
    k = int(np.argmax(h))
    return {"policy": policy, "env_id": "SeatEnv/SeatTest-v0", "observation": layout,
            "record_duration_s": duration, "seeds": list(seeds),
            "repeatability_rule": REPEATABILITY, "runs": rows,
            "damping": {"load": damping_load, "load_mass_kg": damping_mass, "band_hz": list(SWEEP_BAND_HZ),
                        "duration_s": damping_duration, "frequency_hz": f.tolist(), "transmissibility": h.tolist(),
                        "resonance_hz": float(f[k]), "peak": float(h[k]),
                        "end_stop_hits": sweep["metrics"]["end_stop_hits"],
                        "max_stroke_m": sweep["metrics"]["max_stroke"]},
            "note": _STANDARD_NOTE, "loads_kg": {**RIG_LOADS}}


def _markdown(cert: dict[str, Any]) -> str:
    d = cert["damping"]
    lines = [f"# Seat test certificate: `{cert['policy']}` on `{cert['env_id']}`", "",
             f"Laboratory method after ISO 10326-1 on seat_env's rig (docs/seat-test.md). Records of "
             f"{cert['record_duration_s']:g} s, seeds {', '.join(map(str, cert['seeds']))}; SEAT = a_wS/a_wP (W_k, "
             f"ISO 2631-1).", "", cert["note"], "",
             "## SEAT per input class and load", "",
             "| class | load | SEAT per run | mean | max deviation | within ±5 % of the mean | end-stop hits | "
             "max stroke (mm) |", "|---|---|---|---|---|---|---|---|"]
    for r in cert["runs"]:
        lines.append(f"| {r['class']} | {r['load']} ({r['load_mass_kg']:g} kg) | "
                     f"{', '.join(f'{v:.3f}' for v in r['seat_values'])} | {r['seat_mean']:.3f} | "
                     f"{100 * r['seat_max_deviation']:.1f} % | {'yes' if r['seat_within'] else 'no'} | "
                     f"{', '.join(f'{int(v)}' for v in r['end_stop_hits'])} | "
                     f"{max(r['max_stroke_m']) * 1e3:.1f} |")
    lines += ["", "## Damping test", "",
              f"Swept sine {d['band_hz'][0]:g}–{d['band_hz'][1]:g} Hz over {d['duration_s']:g} s with the "
              f"{d['load_mass_kg']:g} kg inert mass ({d['load']}); transmissibility in 1/{BANDS_PER_OCTAVE}-octave "
              f"bands.", "",
              f"* resonance frequency: **{d['resonance_hz']:.2f} Hz**"
              + (" (the band's edge: the largest |H| lies there, no resonance inside the band)"
                 if d["resonance_hz"] in (d["frequency_hz"][0], d["frequency_hz"][-1]) else ""),
              f"* peak transmissibility: **{d['peak']:.2f}**",
              f"* end-stop hits during the sweep: {int(d['end_stop_hits'])}, max stroke {1e3 * d['max_stroke_m']:.1f} mm",
              "", "![transmissibility](transmissibility.png)", ""]
    return "\n".join(lines)


def _plot(cert: dict[str, Any], path: Path) -> None:
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = cert["damping"]
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.semilogx(d["frequency_hz"], d["transmissibility"], "o-", ms=3, label=cert["policy"])
    ax.plot([d["resonance_hz"]], [d["peak"]], "rv", ms=9,
            label=f"resonance {d['resonance_hz']:.2f} Hz, peak {d['peak']:.2f}")
    ax.axhline(1.0, color="0.6", lw=0.8)
    ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|cushion / platform acceleration|")
    ax.set_title(f"Damping test, {d['load_mass_kg']:g} kg inert mass")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _csv(text: str, name: str) -> list[str]:
    items = [x.strip() for x in text.split(",") if x.strip()]
    if not items:
        raise argparse.ArgumentTypeError(f"{name}: give a comma-separated list, got {text!r}")
    return items


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="seat-env seat-test", description=__doc__.split("\n\n")[0])
    parser.add_argument("--policy", required=True, help="baseline name, sb3:PATH or learned:NAME")
    parser.add_argument("--classes", default="EM6", help="comma-separated input classes (default EM6)")
    parser.add_argument("--loads", default="rigid_75,rigid_60", help="comma-separated loads (default both rigid)")
    parser.add_argument("--seeds", default="0,1,2", help="the runs' record seeds (default 0,1,2: three runs)")
    parser.add_argument("--duration", type=float, default=60.0, help="record length in s (default 60)")
    parser.add_argument("--damping-duration", type=float, default=60.0, help="damping sweep length in s (default 60)")
    parser.add_argument("--damping-load", default=None,
                        help="inert mass of the damping test (default rigid_75 for passive/locked, else rigid_60)")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    parser.add_argument("--out", required=True, help="directory for the certificate")
    args = parser.parse_args(argv)
    try:
        seeds = [int(s) for s in _csv(args.seeds, "--seeds")]
    except ValueError:
        parser.error(f"--seeds: integers, got {args.seeds!r}")
    if args.jobs < 1:
        parser.error(f"--jobs: >= 1, got {args.jobs}")
    try:
        cert = seat_test(args.policy, _csv(args.classes, "--classes"), _csv(args.loads, "--loads"), seeds,
                         args.duration, args.damping_duration, args.damping_load, args.jobs)
    except ValueError as exc:
        parser.error(str(exc))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from .evaluate import to_jsonable

    (out / "certificate.json").write_text(json.dumps(to_jsonable(cert), indent=1), encoding="utf-8")
    (out / "certificate.md").write_text(_markdown(cert), encoding="utf-8")
    _plot(cert, out / "transmissibility.png")
    _log(f"wrote {out / 'certificate.md'}, {out / 'transmissibility.png'}, {out / 'certificate.json'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
