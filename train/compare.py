"""The standard benchmark suite: every baseline (and shipped learned agent) on every task.

Protocol (``docs/evaluation.md``):

* tasks :data:`TASKS` (their official ids, ``train.protocol.OFFICIAL_TASKS``), policies ``baselines.available()`` plus
  ``learned:NAME`` for every name of ``train.agents.available()``;
* seat masses :data:`MASSES` (kwarg ``seat_mass``; the controllers keep their nominal model).
  ``TruckSeatRandom`` draws the mass per episode, so it runs once, without the mass sweep;
* the same evaluation seeds :data:`EVAL_SEEDS` (``10_000 + i``) for every task, mass and
  policy (paired comparison); training uses seeds below 10 000, so the two never overlap;
* all seeds of one (task, mass, policy) run in one vector env; every episode goes to
  ``OUT/episodes.jsonl`` as soon as its batch ends, and a re-run resumes that file;
* per (task, mass, policy) and headline metric: mean ± 95 % Student-t CI over the episodes
  (``seat_env.metrics.mean_ci95``) and the ratio of the mean to :data:`REFERENCE`'s mean.

The runs are the protocol's quick split (``seat_env.benchmark.cells(task, "quick")``): 10 episodes,
70 kg on every task except TruckSeat (50/70/100 kg); ``full=True``: all masses on every task but
TruckSeatRandom.
"""

from __future__ import annotations

import csv
import io
import json
import math
import sys
import time
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

import baselines
import seat_env
from seat_env import benchmark
from seat_env.envs import config as _config
from seat_env.envs import parse_env_id
from seat_env.metrics import METRIC_UNITS, binned_transmissibility

from .evaluate import _tqdm, evaluate, summarize, to_jsonable
from .formatting import below_rounding, format_half_width, format_value
from .protocol import task_id

__all__ = ["TASKS", "MASSES", "EVAL_SEED_BASE", "EVAL_SEEDS", "HEADLINE_METRICS", "REFERENCE",
           "TASK_DESCRIPTIONS", "learned_agents", "default_policies", "plan_runs", "run_compare", "summarize_records",
           "markdown_tables", "rows_to_csv", "transmissibility", "make_plots"]

TASKS = tuple(benchmark.OFFICIAL_TASKS)
TASK_DESCRIPTIONS = _config.TASK_DESCRIPTIONS
#: Seat (driver-plus-seat) masses of the suite, kg (``seat_env.benchmark.QUICK_SEAT_MASSES``).
MASSES = benchmark.QUICK_SEAT_MASSES
#: Evaluation seeds: episode i of every run uses ``10_000 + i``, the benchmark's quick seed range
#: (training and its checkpoint selection use seeds below it, the protocol's splits above).
EVAL_SEED_BASE = benchmark.SEED_RANGES["quick"].start
EVAL_SEEDS = tuple(EVAL_SEED_BASE + i for i in range(1000))
REFERENCE = benchmark.REFERENCE
HEADLINE_METRICS = ("tracking_rms", "tracking_max", "peak_force", "chattering_energy", "awk_rms", "vdv",
                    "max_stroke", "compute_mean_us")
#: Defaults of the quick and the full suite.
#: Tasks whose one episode per policy is kept as time traces for the plots.
TRACE_TASKS = ("TruckSeat", "PaperSeat")
TRACE_MASS = 70.0


# --------------------------------------------------------------------------- policies and runs
def learned_agents() -> list[str]:
    """Names of the shipped learned agents (``train.agents.available()``)."""
    from . import agents

    return agents.available()


def default_policies() -> list[str]:
    """Every baseline and every shipped learned agent (as ``learned:NAME``)."""
    return list(baselines.available()) + [f"learned:{n}" for n in learned_agents()]


def _task_name(task: str) -> str:
    name = parse_env_id(task)[1]
    if name not in TASKS:
        raise ValueError(f"task {task!r} is not in the suite; suite tasks: {list(TASKS)}")
    return name


def plan_runs(tasks: Sequence[str], policies: Sequence[str], full: bool = False,
              masses: Sequence[float] | None = None) -> list[tuple[str, float | None, str]]:
    """The (task, seat_mass, policy) runs of the suite; ``seat_mass`` None = the task's own."""
    runs = []
    for task in tasks:
        if task == "TruckSeatRandom":
            task_masses: Sequence[float | None] = (None,)
        elif masses is not None:
            task_masses = tuple(masses)
        else:
            task_masses = tuple(benchmark.cell_key(c) for c in benchmark.cells(task, "quick", full=full))
        for m in task_masses:
            for p in policies:
                runs.append((task, m, p))
    return runs


def _mass_label(m: float | None) -> str:
    return "drawn 50-100 kg" if m is None else f"{m:g} kg"


# --------------------------------------------------------------------------- statistics
def summarize_records(records: Iterable[Mapping[str, Any]], metrics: Sequence[str] = HEADLINE_METRICS,
                      reference: str = REFERENCE) -> list[dict]:
    """Rows ``{task, env_id, seat_mass, policy, metric, unit, n, mean, ci95, ratio}``.

    Groups the episode records by (env_id, seat_mass, policy); ``mean, ci95 = mean_ci95`` of the
    finite episode values; ``ratio`` = mean / mean of ``reference`` in the same (task, mass)
    (NaN where that is missing or zero).
    """
    groups: dict[tuple, list[Mapping[str, Any]]] = {}
    for r in records:
        key = (r["env_id"], (r.get("env_kwargs") or {}).get("seat_mass"), r["policy"])
        groups.setdefault(key, []).append(r)
    stats = {key: summarize(recs, metrics) for key, recs in groups.items()}
    rows = []
    for (env_id, mass, pol), st in stats.items():
        ref = stats.get((env_id, mass, reference))
        for k in metrics:
            mean, half, n = st[k]
            ratio = math.nan
            if ref is not None:
                rm = ref[k][0]
                if math.isfinite(rm) and rm != 0 and math.isfinite(mean):
                    ratio = mean / rm
            rows.append({"task": _task_name(env_id), "env_id": env_id, "seat_mass": mass, "policy": pol, "metric": k,
                         "unit": METRIC_UNITS.get(k, ""), "n": n, "mean": mean, "ci95": half, "ratio": ratio})
    return rows


def markdown_tables(rows: Sequence[Mapping[str, Any]], reference: str = REFERENCE) -> str:
    """One Markdown table per (task, mass): policies × headline metrics, ``mean ± CI (ratio×)``."""
    metrics = list(dict.fromkeys(r["metric"] for r in rows))
    blocks: dict[tuple, dict[str, dict[str, Mapping]]] = {}
    for r in rows:
        blocks.setdefault((r["env_id"], r["seat_mass"]), {}).setdefault(r["policy"], {})[r["metric"]] = r
    order = {t: i for i, t in enumerate(TASKS)}
    out = []
    for (env_id, mass) in sorted(blocks, key=lambda k: (order.get(_task_name(k[0]), 99),
                                                        -1 if k[1] is None else k[1])):
        pols = blocks[(env_id, mass)]
        n = max((r["n"] for p in pols.values() for r in p.values()), default=0)
        finite = [r for p in pols.values() for r in p.values() if math.isfinite(r["mean"])]
        alike = n > 1 and all(below_rounding(r["mean"], r["ci95"]) for r in finite)
        note = "; every episode gives the same metrics to the digits shown (deterministic), so no ± is printed" \
            if alike else ""
        out.append(f"### {env_id}, seat mass {_mass_label(mass)} (n = {n} episodes{note})\n")
        head = "| policy | " + " | ".join(f"{m} ({METRIC_UNITS.get(m, '')})" for m in metrics) + " |"
        out.append(head)
        out.append("|" + " --- |" * (len(metrics) + 1))
        for pol, per in pols.items():
            cells = []
            for m in metrics:
                r = per.get(m)
                if r is None or not math.isfinite(r["mean"]):
                    cells.append("—")
                    continue
                c = format_value(r["mean"]) if alike else \
                    f"{format_value(r['mean'])} ± {format_half_width(r['mean'], r['ci95'])}"
                if math.isfinite(r["ratio"]):
                    c += f" ({r['ratio']:.3g}×)"
                cells.append(c)
            out.append(f"| {pol} | " + " | ".join(cells) + " |")
        out.append("")
    out.append(f"Cells: mean ± 95 % CI half width over the episodes (Student t); in parentheses the ratio of the "
               f"mean to {reference}'s mean on the same task and mass. ± 0: the half width is below the mean's last "
               f"printed digit. — : undefined (n = 1 for the CI, or no value).")
    return "\n".join(out) + "\n"


def rows_to_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    buf = io.StringIO()
    cols = ["task", "env_id", "seat_mass", "policy", "metric", "unit", "n", "mean", "ci95", "ratio"]
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({c: ("" if r[c] is None or (isinstance(r[c], float) and not math.isfinite(r[c])) else r[c])
                    for c in cols})
    return buf.getvalue()


# --------------------------------------------------------------------------- transmissibility and plots
def transmissibility(trace: Mapping[str, np.ndarray], edges: np.ndarray | None = None,
                     t_min: float = 1.0) -> dict[str, np.ndarray]:
    """:func:`seat_env.metrics.binned_transmissibility` of an evaluation trace (:data:`train.evaluate.TRACE_KEYS`)."""
    return binned_transmissibility(trace["t"], trace["excitation_freq_hz"], trace["seat_accel"], trace["floor_accel"],
                                   edges=edges, t_min=t_min)


def make_plots(rows: Sequence[Mapping[str, Any]], traces: Mapping[tuple[str, str], Mapping[str, np.ndarray]],
               out_dir: str | Path, trace_mass: Mapping[str, float | None] | None = None) -> list[Path]:
    """Bar charts per task, time traces (TruckSeat, PaperSeat) and the TruckSeat transmissibility."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []
    trace_mass = dict(trace_mass or {})
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    colors = {p: plt.get_cmap("tab10")(i % 10) for i, p in enumerate(policies)}
    metrics = list(dict.fromkeys(r["metric"] for r in rows))

    # bars: one figure per task at the trace mass (or the task's only mass)
    by_task: dict[str, dict[Any, list[Mapping]]] = {}
    for r in rows:
        by_task.setdefault(r["task"], {}).setdefault(r["seat_mass"], []).append(r)
    for task, per_mass in by_task.items():
        mass = TRACE_MASS if TRACE_MASS in per_mass else next(iter(per_mass))
        sel = per_mass[mass]
        ncol = 4
        nrow = math.ceil(len(metrics) / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(4 * ncol, 3.2 * nrow), squeeze=False)
        for ax, m in zip(axes.flat, metrics):
            rs = [r for r in sel if r["metric"] == m]
            names = [r["policy"] for r in rs]
            means = np.array([r["mean"] for r in rs], dtype=float)
            cis = np.array([r["ci95"] for r in rs], dtype=float)
            cis = np.where(np.isfinite(cis), cis, 0.0)
            x = np.arange(len(rs))
            ax.bar(x, np.where(np.isfinite(means), means, 0.0), yerr=cis, capsize=3,
                   color=[colors[n] for n in names])
            pos = means[np.isfinite(means) & (means > 0)]
            if pos.size >= 2 and pos.max() / pos.min() > 100:  # spans decades (zero bars then not drawn)
                ax.set_yscale("log")
                ax.set_ylim(bottom=pos.min() / 3)
            ax.set_xticks(x, names, rotation=45, ha="right", fontsize=8)
            ax.set_title(f"{m} [{METRIC_UNITS.get(m, '')}]", fontsize=9)
        for ax in list(axes.flat)[len(metrics):]:
            ax.axis("off")
        fig.suptitle(f"{task_id(task)}, seat mass {_mass_label(mass)}: mean ± 95 % CI")
        fig.tight_layout()
        p = out / f"bars_{task}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(p)

    # time traces
    for task in TRACE_TASKS:
        tr = {pol: trace for (t, pol), trace in traces.items() if t == task}
        if not tr:
            continue
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
        for pol, trace in tr.items():
            a1.plot(trace["t"], 1e3 * trace["tracking_error"], lw=0.8, color=colors.get(pol), label=pol)
            a2.plot(trace["t"], trace["actuator_force"], lw=0.8, color=colors.get(pol), label=pol)
        a1.set_ylabel("tracking error x_h - x_hd [mm]")
        a2.set_ylabel("actuator force [N]")
        a2.set_xlabel("t [s]")
        a1.legend(fontsize=8, ncol=3)
        a1.set_title(f"{task_id(task)}, seat mass {_mass_label(trace_mass.get(task, TRACE_MASS))}, "
                     f"seed {EVAL_SEED_BASE}")
        fig.tight_layout()
        p = out / f"traces_{task}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(p)

    # transmissibility on TruckSeat
    tr = {pol: trace for (t, pol), trace in traces.items() if t == "TruckSeat"}
    if tr:
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for pol, trace in tr.items():
            T = transmissibility(trace)
            ax.plot(T["f_center"], T["ratio"], marker="o", color=colors.get(pol), label=pol)
        ax.axhline(1.0, color="k", lw=0.6, ls="--")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("excitation frequency [Hz]")
        ax.set_ylabel("RMS seat accel / RMS floor accel")
        ax.set_title(f"Transmissibility on {task_id('TruckSeat')} (sweep), "
                     f"{_mass_label(trace_mass.get('TruckSeat', TRACE_MASS))}")
        ax.legend(fontsize=8)
        fig.tight_layout()
        p = out / "transmissibility_TruckSeat.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(p)
    return files


# --------------------------------------------------------------------------- the suite
def run_compare(out_dir: str | Path | None = "compare_out", *, full: bool = False, episodes: int | None = None,
                tasks: Sequence[str] | None = None, policies: Sequence[str] | None = None,
                masses: Sequence[float] | None = None, episode_duration: float | None = None,
                fmt: str = "md", plots: bool = True, progress: bool = True, reference: str = REFERENCE,
                num_envs: int | None = None, overwrite: bool = False, trust_pickle: bool = False) -> dict[str, Any]:
    """Run the suite; write ``episodes.jsonl``, ``summary.md`` (+ ``summary.csv``/``.json``) and plots.

    An ``OUT/episodes.jsonl`` left by an earlier (interrupted) run is resumed: the episodes it
    holds are read back, not run again (:func:`train.evaluate.evaluate`); ``overwrite=True``
    starts it afresh. Returns ``{"records", "rows", "markdown", "files", "runtime_s",
    "skipped"}``. ``out_dir=None`` writes nothing.
    """
    if fmt not in ("md", "csv", "json"):
        raise ValueError(f"format must be 'md', 'csv' or 'json', got {fmt!r}")
    tasks = [_task_name(t) for t in (tasks or TASKS)]
    if policies is None:
        policies = default_policies()
    policies = list(policies)
    known = set(baselines.available())
    for p in policies:
        if p not in known and not p.startswith(("learned:", "sb3:")) and not p.endswith(".zip"):
            raise ValueError(f"unknown policy {p!r}; baselines: {baselines.available()}, learned agents: "
                             f"{learned_agents()} (or 'sb3:PATH')")
    n_ep = int(episodes if episodes is not None else benchmark.QUICK_EPISODES)
    if n_ep < 1:
        raise ValueError(f"episodes must be >= 1, got {n_ep}")
    if n_ep > len(EVAL_SEEDS):
        raise ValueError(f"at most {len(EVAL_SEEDS)} evaluation episodes")
    runs = plan_runs(tasks, policies, full=full, masses=masses)
    if any(p not in baselines.available() for _, _, p in runs):  # learned agents: one torch thread per batched predict
        import torch

        torch.set_num_threads(1)
    out = Path(out_dir) if out_dir is not None else None
    episodes_file = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        episodes_file = out / "episodes.jsonl"
        if overwrite and episodes_file.exists():
            episodes_file.unlink()
    tqdm = _tqdm()
    tty = progress and sys.stderr.isatty() and tqdm is not None
    bar = None
    if tty:
        bar = tqdm(total=len(runs), unit="run", desc="compare", file=sys.stderr)
    trace_mass: dict[str, float | None] = {}
    for task, mass, _ in runs:
        if task not in trace_mass or mass == TRACE_MASS:
            trace_mass[task] = mass
    records: list[dict] = []
    traces: dict[tuple[str, str], dict[str, np.ndarray]] = {}
    skipped: list[str] = []
    t_start = time.perf_counter()
    try:
        for k, (task, mass, pol) in enumerate(runs):
            kwargs: dict[str, Any] = {}
            if mass is not None:
                kwargs["seat_mass"] = float(mass)
            if episode_duration is not None:
                kwargs["episode_duration"] = float(episode_duration)
                if episode_duration < 2.0:  # keep a metric window in short (smoke-test) episodes
                    kwargs["t_reach"] = float(episode_duration) / 2
            want_trace = plots and task in TRACE_TASKS and mass == trace_mass.get(task)
            if bar is not None:
                bar.set_postfix_str(f"{task} {_mass_label(mass)} {pol}")
            t0 = time.perf_counter()
            try:
                recs = evaluate(task_id(task), pol, n_ep, EVAL_SEED_BASE, env_kwargs=kwargs,
                                out=episodes_file, num_envs=num_envs, progress=False, record_trace=want_trace,
                                extra={"task": task, "suite": "full" if full else "quick"},
                                trust_pickle=trust_pickle)
            except Exception as exc:  # noqa: BLE001 - a learned agent may not fit every task
                if not pol.startswith(("learned:", "sb3:")) and not pol.endswith(".zip"):
                    raise
                skipped.append(f"{pol} on {task} ({_mass_label(mass)}): {type(exc).__name__}: {exc}")
                print(f"compare: skipped {skipped[-1]}", file=sys.stderr)
                continue
            finally:
                if bar is not None:
                    bar.update(1)
            if progress and not tty:
                print(f"[{k + 1}/{len(runs)}] {task} {_mass_label(mass)} {pol}: {time.perf_counter() - t0:.1f} s",
                      file=sys.stderr, flush=True)
            if want_trace and "trace" in recs[0]:
                traces[(task, pol)] = recs[0].pop("trace")
            records.extend(recs)
    finally:
        if bar is not None:
            bar.close()
    runtime = time.perf_counter() - t_start
    rows = summarize_records(records, HEADLINE_METRICS, reference=reference)
    md_tables = markdown_tables(rows, reference=reference)
    seeds = f"{EVAL_SEED_BASE}–{EVAL_SEED_BASE + n_ep - 1}" if n_ep > 1 else str(EVAL_SEED_BASE)
    header = [
        f"# seat_env benchmark comparison ({'full' if full else 'quick'} suite)\n",
        f"- package version: {seat_env.__version__}",
        f"- episodes per (task, mass, policy): {n_ep}, evaluation seeds {seeds} (training uses seeds < 10 000)",
        f"- tasks: {', '.join(tasks)}; policies: {', '.join(policies)}",
        "- seat masses: " + "; ".join(
            f"{t}: {', '.join(_mass_label(m) for m in dict.fromkeys(m for (tt, m, _) in runs if tt == t))}"
            for t in tasks),
        f"- episode duration: {'task default' if episode_duration is None else f'{episode_duration:g} s'}",
        f"- runtime: {runtime:.1f} s",
        "",
    ]
    if skipped:
        header += ["Skipped runs:", *[f"- {s}" for s in skipped], ""]
    markdown = "\n".join(header) + "\n" + md_tables
    files: list[Path] = []
    if out is not None:
        files.append(out / "episodes.jsonl")
        if plots and rows:
            pngs = make_plots(rows, traces, out, trace_mass=trace_mass)
            files.extend(pngs)
            markdown += "\n## Plots\n\n" + "\n".join(f"![{p.stem}]({p.name})" for p in pngs) + "\n"
        if any(t == "TruckSeat" for (t, _) in traces):
            trans_rows = []
            for (t, pol), trace in traces.items():
                if t != "TruckSeat":
                    continue
                T = transmissibility(trace)
                for b in range(len(T["ratio"])):
                    trans_rows.append({"policy": pol, "f_lo": T["f_lo"][b], "f_hi": T["f_hi"][b],
                                       "ratio": T["ratio"][b], "count": int(T["count"][b])})
            with open(out / "transmissibility_TruckSeat.csv", "w", encoding="utf-8", newline="") as tf:
                w = csv.DictWriter(tf, fieldnames=["policy", "f_lo", "f_hi", "ratio", "count"], lineterminator="\n")
                w.writeheader()
                w.writerows(trans_rows)
            files.append(out / "transmissibility_TruckSeat.csv")
        (out / "summary.md").write_text(markdown, encoding="utf-8")
        files.append(out / "summary.md")
        if fmt == "csv":
            (out / "summary.csv").write_text(rows_to_csv(rows), encoding="utf-8")
            files.append(out / "summary.csv")
        elif fmt == "json":
            meta = {"package_version": seat_env.__version__, "episodes": n_ep, "seeds": list(EVAL_SEEDS[:n_ep]),
                    "reference": reference, "suite": "full" if full else "quick", "runtime_s": runtime,
                    "skipped": skipped}
            (out / "summary.json").write_text(json.dumps(to_jsonable({"meta": meta, "rows": rows}), indent=1),
                                              encoding="utf-8")
            files.append(out / "summary.json")
    return {"records": records, "rows": rows, "markdown": markdown, "tables": md_tables, "files": files,
            "runtime_s": runtime, "skipped": skipped}
