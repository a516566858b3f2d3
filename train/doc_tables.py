"""``seat-env docs [--check]``: the tables of the README and ``docs/`` that restate the code or the results.

A generated region of a Markdown file is written between two comment lines (indented alike
inside a list item, and then so is what is generated)::

    <!-- generated: NAME ARG... (seat-env docs) -->
    ...what GENERATORS[NAME](*ARGS) returns...
    <!-- end generated -->

``seat-env docs`` rewrites every such region of ``README.md`` and ``docs/*.md`` from its source (the
task declarations, the observation schema, the shipped agents' sidecars, the shipped results files
and their reports); ``--check`` writes nothing and exits 1 naming each stale region. A default
test runs the check, so a doc cannot drift from what it restates.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

__all__ = ["ROOT", "GENERATORS", "doc_files", "render", "stale_regions", "main"]

ROOT = Path(__file__).resolve().parents[1]
_REGION = re.compile(r"^(?P<open>(?P<indent>[ \t]*)<!-- generated: (?P<spec>[^()>]*?) \(seat-env docs\) -->\n)"
                     r"(?P<body>.*?)(?P<close>^(?P=indent)<!-- end generated -->)", re.S | re.M)


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix() if path.is_relative_to(ROOT) else str(path)


# --------------------------------------------------------------------------- the tasks and their ids
def task_ids() -> str:
    """Every task: its official id (the protocol's), every registered id, what it is."""
    from seat_env.benchmark import OFFICIAL_TASKS
    from seat_env.envs import REGISTERED_IDS
    from seat_env.envs.config import TASK_DESCRIPTIONS

    rows = ["| task | official id | registered ids | what it is |", "| --- | --- | --- | --- |"]
    for task, official in OFFICIAL_TASKS.items():
        ids = sorted((i for i in REGISTERED_IDS if i.rsplit("-v", 1)[0] == f"SeatEnv/{task}"),
                     key=lambda i: int(i.rsplit("-v", 1)[1]))
        rows.append(f"| {task} | `{official}` | {', '.join(f'`{i}`' for i in ids)} | {TASK_DESCRIPTIONS[task]} |")
    return "\n".join(rows)


def episode_draws() -> str:
    """Per official task: what each episode draws from its seed (the ranges the reference's and the
    excitation's ``episode_shift_range()`` give, the road, the parameters) and its episodes per cell."""
    from seat_env.benchmark import EPISODES, OFFICIAL_TASKS
    from seat_env.envs import make_config
    from seat_env.road import Excitation, make_excitation, make_reference

    def span(lo: float, hi: float) -> str:
        return f"U[{lo:g}, {hi:g}) s"

    rows = ["| task | official id | reference | excitation | also drawn | episodes per cell |",
            "| --- | --- | --- | --- | --- | --- |"]
    for task, official in OFFICIAL_TASKS.items():
        cfg = make_config(task, version=int(official.rsplit("-v", 1)[1]))
        ref = make_reference(cfg.reference, **cfg.reference_kwargs)
        exc = make_excitation(cfg.excitation, **cfg.excitation_arguments())
        r_lo, r_hi = ref.episode_shift_range() if cfg.random_phase else (0.0, 0.0)
        e_lo, e_hi = exc.episode_shift_range() if cfg.random_phase else (0.0, 0.0)
        reference = f"phase: shift {span(r_lo, r_hi)}" if r_hi > r_lo else "none (x_hd = 0)"
        if e_hi > e_lo:
            excitation = f"time shift {span(e_lo, e_hi)}"
        elif type(exc).resample is not Excitation.resample:
            excitation = "a new profile (its own draw)"
        else:
            excitation = "none"
        also = [x for x, on in (("model parameters (randomisation box)", cfg.randomize),
                                ("sensor noise", cfg.sensor_noise is not None)) if on]
        rows.append(f"| {task} | `{official}` | {reference} | {excitation} | {', '.join(also) or '—'} | "
                    f"{EPISODES[task]} |")
    return "\n".join(rows)


def _field_meanings(cls: type) -> dict[str, str]:
    """``{attribute: meaning}`` from a class docstring's numpydoc ``Attributes`` section, in Markdown."""
    doc = cls.__doc__.split("----------\n", 1)[1]
    found: dict[str, str] = {}
    name = None
    for line in doc.splitlines():
        m = re.match(r"    (\w+) : (.*)", line)
        if m:
            name, found[m[1]] = m[1], m[2]
        elif name and line.startswith("        "):
            found[name] += " " + line.strip()
    return {k: _cell_text(re.sub(r":\w+:`~?([^`]+)`", r"`\1`", v).replace("``", "`")) for k, v in found.items()}


def _cell_text(text: str) -> str:
    """``text`` as a Markdown table cell (its pipes escaped)."""
    return text.replace("|", "\\|")


def _show(value) -> str:
    """A config value as a user would write it: a dataclass by the fields that differ from its defaults."""
    import dataclasses

    if dataclasses.is_dataclass(value):
        base = type(value)()
        diff = [f"{f.name}={getattr(value, f.name)!r}" for f in dataclasses.fields(value)
                if getattr(value, f.name) != getattr(base, f.name)]
        return f"{type(value).__name__}({', '.join(diff)})"
    if isinstance(value, dict):
        return json.dumps(value)
    return json.dumps(value) if isinstance(value, str) else repr(value)


def task_options() -> str:
    """Every option (``TaskConfig`` field): its meaning (the class's docstring) and its default in
    the official version of each task."""
    import dataclasses

    from seat_env.envs import SensorNoise, TaskConfig, make_config

    from seat_env.benchmark import OFFICIAL_TASKS

    configs = {t: make_config(t, version=int(i.rsplit("-v", 1)[1])) for t, i in OFFICIAL_TASKS.items()}
    meanings = _field_meanings(TaskConfig)
    out = ["| kwarg | meaning | " + " | ".join(f"{t} (`-v{i.rsplit('-v', 1)[1]}`)" for t, i in OFFICIAL_TASKS.items()) + " |",
           "|---|---|" + "---|" * len(configs)]
    for f in dataclasses.fields(TaskConfig):
        cells = []
        for cfg in configs.values():
            v = getattr(cfg, f.name)
            if f.name == "sensor_noise":  # stored as None or the noise levels; written as the kwarg
                v = False if v is None else (True if v == SensorNoise() else v)
            cells.append(f"`{_show(v)}`")
        out.append(f"| `{f.name}` | {meanings[f.name]} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def official_ids() -> str:
    """The official ids as one line of text."""
    from seat_env.benchmark import OFFICIAL_TASKS

    return ", ".join(f"`{i}`" for i in OFFICIAL_TASKS.values())


def observations(task: str) -> str:
    """The observation rows of ``task`` in full-state mode, marking where the measured rows end."""
    from seat_env.envs import make_config, observation_table

    measured = len(observation_table(make_config(task)))
    rows = observation_table(make_config(task, observation_mode="full_state"))
    extra = (f"row {measured}" if len(rows) == measured + 1 else f"rows {measured}–{len(rows) - 1}")
    out = [f"Measured: rows 0–{measured - 1}; `observation_mode=\"full_state\"` adds {extra}.", "",
           "| index | name | unit | scale | description |", "|---|---|---|---|---|"]
    out += [f"| {r['index']} | `{r['name']}` | {r['unit']} | {r['scale']:g} | {r['description']} |" for r in rows]
    return "\n".join(out)


# --------------------------------------------------------------------------- model parameters
def parameters() -> str:
    """Every model parameter with its value, unit and provenance (``seat_env.params.parameter_table``)."""
    from seat_env.params import parameter_table

    out = ["| group | field | value | unit | source |", "|---|---|---|---|---|"]
    out += [f"| {r['group']} | `{r['name']}` | {r['value']:g} | {r['unit']} | {_cell_text(r['source'])} |"
            for r in parameter_table()]
    return "\n".join(out)


def randomization() -> str:
    """The per-episode randomisation box (``seat_env.params.RANDOMIZATION``)."""
    from seat_env.params import RANDOMIZATION

    kinds = {"abs": "absolute", "rel": "factor on nominal"}
    out = ["| randomised | kind | low | high |", "|---|---|---|---|"]
    out += [f"| `{group}.{name}` | {kinds[kind]} | {lo:g} | {hi:g} |" for (group, name), (kind, lo, hi) in RANDOMIZATION.items()]
    return "\n".join(out)


def input_classes() -> str:
    """The seat test's platform input classes (``seat_env.road.shaker.INPUT_CLASSES``)."""
    from seat_env.road.shaker import INPUT_CLASSES

    out = ["| class | high-pass Hz / poles | low-pass Hz / poles | G0 (m/s²)²/Hz | r.m.s. m/s² | band Hz | source |",
           "|---|---|---|---|---|---|---|"]
    out += [f"| {c.name} | {c.hp_hz:g} / {c.hp_poles} | {c.lp_hz:g} / {c.lp_poles} | {c.g0:g} | {c.rms:g} | "
            f"{c.band[0]:g}–{c.band[1]:g} | {_cell_text(c.source)} |" for c in INPUT_CLASSES.values()]
    return "\n".join(out)


def seat_certificates(folder: str) -> str:
    """One row per certificate under ``folder`` (``<policy>/certificate.json``, written by
    ``seat-env seat-test``): SEAT per class and load (the mean of its runs), whether every set of
    runs lies within the repeatability rule, end-stop hits, the largest stroke and the damping test."""
    from .formatting import format_value

    certs = [json.loads(f.read_text(encoding="utf-8")) for f in sorted((ROOT / folder).glob("*/certificate.json"))]
    if not certs:
        raise ValueError(f"no */certificate.json under {folder}")
    cols = [(r["class"], r["load"]) for r in certs[0]["runs"]]
    out = ["| policy | " + " | ".join(f"{c} {certs[0]['loads_kg'][load]:g} kg" for c, load in cols)
           + " | ±5 % (all) | end-stop hits | max stroke (mm) | damping: mass, resonance, peak |",
           "|---|" + "---|" * len(cols) + "---|---|---|---|"]
    for c in sorted(certs, key=lambda c: c["policy"]):
        runs = {(r["class"], r["load"]): r for r in c["runs"]}
        d = c["damping"]
        within = all(r["seat_within"] for r in c["runs"])
        hits = int(sum(sum(r["end_stop_hits"]) for r in c["runs"]) + d["end_stop_hits"])
        stroke = 1e3 * max([max(r["max_stroke_m"]) for r in c["runs"]] + [d["max_stroke_m"]])
        out.append(f"| `{c['policy']}` | " + " | ".join(f"{runs[k]['seat_mean']:.3f}" for k in cols)
                   + f" | {'yes' if within else 'no'} | {hits} | {stroke:.1f} | {d['load_mass_kg']:g} kg, "
                   f"{format_value(d['resonance_hz'])} Hz, {d['peak']:.2f} |")
    return "\n".join(out)


# --------------------------------------------------------------------------- shipped agents
def shipped_agents() -> str:
    """One row per shipped agent, from its sidecar: the run it is, and the seeds it was picked from."""
    from . import agents
    from .formatting import format_value

    out = ["| name | task | method (sweep) | chosen seed | validation scores of the seeds | its test score | "
           "test IQM of the seeds [95 % CI] |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for name in agents.available():
        meta = json.loads(agents.resolve(name).with_suffix(".json").read_text(encoding="utf-8"))
        sel, sweep = meta["selection"], meta["sweep"]
        per = sorted(sel["per_seed"], key=lambda s: s["seed"])
        val = ", ".join(f"**{s['validation_score']:.3f}**" if s["seed"] == sel["chosen_seed"]
                        else f"{s['validation_score']:.3f}" for s in per)
        iqm = sel["test_score_across_seeds"]["IQM"]
        out.append(f"| `{name}` | `{meta['env_id']}` | `{sweep['algorithm']}` (`{sweep['dir']}`) | {sel['chosen_seed']} "
                   f"| {val} (seeds {per[0]['seed']}–{per[-1]['seed']}) | {sel['test_score_of_chosen']:.3f} "
                   f"| {format_value(iqm[0])} [{format_value(iqm[1])}, {format_value(iqm[2])}] |")
    return "\n".join(out)


def _tuned_table(tasks: Mapping[str, Mapping[str, Any]], policies: Sequence[str], label: Callable[[str], str],
                 space: Mapping[str, Any] | None = None) -> str:
    """The table of shipped tuning choices (``tasks``: a shipped file's ``tasks``) of ``policies``:
    per task, the chosen options, those at an edge of their range (``train.tuning.at_edge``, in
    the declared space or ``space``) and the search's validation scores."""
    from seat_env.benchmark import OFFICIAL_TASKS

    from .tuning import at_edge

    def shown(v: Any) -> str:
        if not isinstance(v, float):
            return str(v)
        digits = 3  # more where three would print a discount of 0.9995 as 1
        while float(f"{v:.{digits}g}") == round(v) != v and digits < 8:
            digits += 1
        return f"{v:.{digits}g}"

    out = ["| task | policy | chosen options | at an edge of its range | validation score | its defaults' | "
           "trials: median score, failed |",
           "| --- | --- | --- | --- | --- | --- | --- |"]
    for task in [t for t in OFFICIAL_TASKS if t in tasks]:
        for policy in [p for p in policies if p in tasks[task]]:
            e = tasks[task][policy]
            opts = ", ".join(f"{k} {shown(v)}" for k, v in sorted(e["config"].items())) or "its defaults"
            edges = ", ".join(f"{k} ({edge})" for k, v in sorted(e["config"].items())
                              if (edge := at_edge(policy, k, v, space)) is not None) or "—"
            scores = sorted(r["score"] for r in e["rows"])
            failed = sum(bool(r["failed"]) for r in e["rows"])
            out.append(f"| {task} | `{label(policy)}` | {opts} | {edges} | {e['validation_score']:.3f} | "
                       f"{e['default']['score']:.3f} | {len(e['rows'])}: {scores[len(scores) // 2]:.3f}, {failed} |")
    return "\n".join(out)


def tuned_references() -> str:
    """Per task and tuned reference, the chosen options, those at an edge of their range, and the
    validation scores of the search (``baselines/data/tuned.json``, written by ``python -m
    train.tuning --ship``)."""
    import baselines

    from .tuning import SEARCH_SPACES

    return _tuned_table(baselines.tuned_entries(), list(SEARCH_SPACES), lambda p: f"{p}{baselines.TUNED_SUFFIX}")


def tuned_learners() -> str:
    """:func:`tuned_references` of the learners (``train/configs/tuned_learners.json``, which a
    sweep entry's ``tuned:`` reads); a sentence while none is shipped."""
    from .tuning import LEARNER_SPACES, LEARNERS_TUNED_PATH

    if not LEARNERS_TUNED_PATH.is_file():
        return "No learner's choices are shipped yet."
    tasks = json.loads(LEARNERS_TUNED_PATH.read_text(encoding="utf-8"))["tasks"]
    return _tuned_table(tasks, list(LEARNER_SPACES), lambda p: p)


def tuning_progress(folder: str) -> str:
    """:func:`tuned_references` of a learner tuning kept unfinished in ``docs/results/tuning/FOLDER``
    (its ``tuned.json``, the tasks whose search and defaults are done), edges in the folder's
    ``space.yaml`` if it has one; a sentence while no task is done."""
    from .tuning import done_entries, load_space

    where = ROOT / "docs" / "results" / "tuning" / folder
    tasks = done_entries(where)
    if not tasks:
        return f"No task of `docs/results/tuning/{folder}` is done yet."
    own = where / "space.yaml"
    policies = sorted({p for per in tasks.values() for p in per})
    return _tuned_table(tasks, policies, lambda p: p, load_space(own) if own.is_file() else None)


def tuning_cost() -> str:
    """What each learner tuning kept in ``docs/results/tuning`` has cost so far: its tasks done,
    its trials (the defaults and the searched, every task) and their training time summed, from
    its ``trial_results.jsonl`` (a trial's ``wall_time_s``: the training alone, one core)."""
    from .tuning import TRIAL_RESULTS, done_entries, recorded_trials

    out = ["| tuning | tasks done | trials | training, h of one core |", "| --- | --- | --- | --- |"]
    hours = trials = 0
    for path in sorted((ROOT / "docs" / "results" / "tuning").glob(f"*/{TRIAL_RESULTS}")):
        rows = recorded_trials(path.parent).values()
        spent = sum(r["wall_time_s"] for r in rows) / 3600
        out.append(f"| `{path.parent.name}` | {len(done_entries(path.parent))} | {len(rows)} | {spent:.1f} |")
        hours, trials = hours + spent, trials + len(rows)
    out.append(f"| all | | {trials} | {hours:.1f} |")
    return "\n".join(out)


# --------------------------------------------------------------------------- shipped results
def _report_section(folder: str, heading: str) -> list[str]:
    """The lines of one section of a shipped report (``DIR/report/report.md``, itself tested to be
    what its results file gives), without its heading and blank edges."""
    text = (ROOT / folder / "report" / "report.md").read_text(encoding="utf-8")
    m = re.search(rf"^## {re.escape(heading)}\n(.*?)(?=^## |\Z)", text, re.S | re.M)
    if m is None:
        raise ValueError(f"{folder}/report/report.md has no section {heading!r}")
    return m.group(1).strip("\n").splitlines()


def _table_rows(lines: Sequence[str]) -> list[list[str]]:
    """The body rows of the first Markdown table in ``lines``, as lists of stripped cells."""
    rows = [[c.strip() for c in line.strip().strip("|").split("|")] for line in lines if line.startswith("|")]
    return rows[2:]


def _keyed_rows(lines: Sequence[str]) -> dict[str, dict[str, str]]:
    """The first Markdown table in ``lines`` as ``{first cell: {column name: cell}}``, in its order."""
    head = next(x for x in lines if x.startswith("|"))
    names = [c.strip() for c in head.strip().strip("|").split("|")][1:]
    return {r[0]: dict(zip(names, r[1:])) for r in _table_rows(lines)}


def _report(folder: str) -> tuple[dict[str, dict[str, str]], dict[str, dict[str, dict[str, str]]]]:
    """A shipped report as ``(aggregate, per_task)``: ``aggregate[algo]`` its aggregate row and
    ``per_task[task][algo]`` its task row, each by the report's own column names."""
    from seat_env.benchmark import OFFICIAL_TASKS

    path = f"docs/results/{folder}"
    return (_keyed_rows(_report_section(path, "Aggregate over tasks and seeds")),
            {task: _keyed_rows(_report_section(path, task)) for task in OFFICIAL_TASKS})


def _with_episode_noise(row: Mapping[str, str], iqm: str, noise: str) -> str:
    """Cell ``iqm`` (``"1.03 [1.03, 1.03]"``) with the interval of column ``noise`` instead, the
    seeds' and the test episodes' uncertainty together, where the report has it: one run of a
    deterministic reference has no spread over seeds, only over its episodes."""
    return f"{row[iqm].partition(' [')[0]} {row[noise]}" if noise in row else row[iqm]


def _columns(specs: Sequence[str]) -> list[tuple[str, str, str]]:
    """``FOLDER:ALGO`` arguments (FOLDER under docs/results/) as ``(folder, algo, label)``; the label
    names the folder only where the columns come from more than one."""
    cols = []
    for spec in specs:
        folder, sep, algo = spec.partition(":")
        if not sep or not folder or not algo:
            raise ValueError(f"column {spec!r}: expected FOLDER:ALGORITHM, e.g. short:ppo_residual")
        cols.append((folder, algo))
    several = len({f for f, _ in cols}) > 1
    return [(f, a, f"`{a}` ({f})" if several else f"`{a}`") for f, a in cols]


def _cell(row: Mapping[str, str] | None, better_key: str) -> str:
    from .report import TASK_EPISODE_NOISE_COLUMN

    if row is None:
        return "—"
    seeds, failed = row["seeds"], int(row["failed"])
    fail = f"; {failed} of {seeds} fail" if failed else ""
    return f"{_with_episode_noise(row, 'score IQM [95 % CI]', TASK_EPISODE_NOISE_COLUMN)}, {row[better_key]}{fail}"


def per_task(*specs: str) -> str:
    """Per task, the score IQM [95 % CI] of each ``FOLDER:ALGO`` over its seeds (and its test episodes,
    where the report has them), how many of the seeds beat the reference on all four target metrics,
    and failed runs; then the aggregate row."""
    from seat_env.benchmark import OFFICIAL_TASKS, REFERENCE

    from .report import EPISODE_NOISE_COLUMN, TASK_EPISODE_NOISE_COLUMN

    cols = _columns(specs)
    reports = {f: _report(f) for f in {f for f, _, _ in cols}}
    better = f"seeds better than {REFERENCE} on all four"
    noisy = {TASK_EPISODE_NOISE_COLUMN in row for f in reports for per in reports[f][1].values() for row in per.values()}
    ci = {frozenset([True]): "95 % CI: seeds and test episodes", frozenset([False]): "95 % CI over the seeds"}.get(
        frozenset(noisy), "95 % CI over the seeds, and the test episodes where the folder recorded them")
    out = [f"Each cell: the score's IQM over the training seeds [{ci}], how many seeds beat `{REFERENCE}` on "
           f"all four target metrics, and failed runs; the last row aggregates over the five tasks.", "",
           "| task | " + " | ".join(label for _, _, label in cols) + " |", "| --- |" + " --- |" * len(cols)]
    for task in OFFICIAL_TASKS:
        out.append(f"| {task} | " + " | ".join(_cell(reports[f][1][task].get(a), better) for f, a, _ in cols) + " |")
    agg = [reports[f][0].get(a) for f, a, _ in cols]
    out.append("| **all five** | " + " | ".join(
        "—" if r is None else f"IQM {_with_episode_noise(r, 'IQM', EPISODE_NOISE_COLUMN)}, mean {r['mean']}, "
                              f"P(improvement) {r[f'P(improvement over {REFERENCE})']}" for r in agg) + " |")
    return "\n".join(out)


def task_ratios(spec: str) -> str:
    """Per task, one ``FOLDER:ALGO``'s score IQM and its per-metric ratios to the reference (geometric
    mean over the seeds with its 95 % CI; > 1 is better than the reference)."""
    from seat_env.benchmark import OFFICIAL_TASKS, REFERENCE, SCORE_METRICS

    (folder, algo, _), = _columns([spec])
    _, tasks = _report(folder)
    better = f"seeds better than {REFERENCE} on all four"
    out = ["| task | score IQM [95 % CI] | " + " | ".join(SCORE_METRICS) + " | seeds better on all four |",
           "| --- | --- |" + " --- |" * len(SCORE_METRICS) + " --- |"]
    for task in OFFICIAL_TASKS:
        row = tasks[task].get(algo)
        if row is not None:
            out.append(f"| {task} | {row['score IQM [95 % CI]']} | "
                       + " | ".join(row[f"{k} ratio"] for k in SCORE_METRICS) + f" | {row[better]} |")
    return "\n".join(out)


def aggregate(*specs: str) -> str:
    """The aggregate rows of some ``FOLDER:ALGO`` (IQM, mean, median, P(improvement) over tasks and seeds)."""
    from seat_env.benchmark import REFERENCE

    cols = _columns(specs)
    out = [f"| method | runs | IQM | mean | median | P(improvement over {REFERENCE}) |",
           "| --- | --- | --- | --- | --- | --- |"]
    for f, a, label in cols:
        r = _report(f)[0].get(a)
        if r is None:
            raise ValueError(f"docs/results/{f}: no aggregate row for {a!r}")
        out.append(f"| {label} | " + " | ".join(r[k] for k in ("runs", "IQM", "mean", "median",
                                                                f"P(improvement over {REFERENCE})")) + " |")
    return "\n".join(out)


def results_aggregate(folder: str) -> str:
    """The aggregate table of a shipped sweep's report: IQM, mean, median and P(improvement)."""
    return "\n".join(line for line in _report_section(folder, "Aggregate over tasks and seeds"))


def results_per_metric(folder: str) -> str:
    """The per-metric table of a shipped sweep's report: each target metric's ratio to the
    reference, geometric mean over (seed, task) with its CI."""
    return "\n".join(_report_section(folder, "Per metric over tasks and seeds"))


def results_against_bar(folder: str) -> str:
    """A shipped report's section against the protocol's bar (:func:`train.protocol.bar_reference`):
    every algorithm's P(improvement over it), the IQM difference and the per-metric ratios to it."""
    from .protocol import bar_reference

    return "\n".join(_report_section(folder, f"Against {bar_reference()}"))


def results_summary(folder: str) -> str:
    """The README's short form of a sweep's aggregate: runs, IQM and P(improvement) per method, the
    IQM's interval the one with the test episodes' noise beside the seeds' (a deterministic
    reference's seeds alone give a point)."""
    from seat_env.benchmark import REFERENCE

    from .report import EPISODE_NOISE_COLUMN

    out = [f"| method | runs | score IQM [95 % CI: seeds and test episodes] | P(run scores above `{REFERENCE}`) [95 % CI] |",
           "| --- | --- | --- | --- |"]
    for algo, row in _keyed_rows(_report_section(folder, "Aggregate over tasks and seeds")).items():
        if EPISODE_NOISE_COLUMN not in row:
            raise ValueError(f"{folder}/report/report.md: its aggregate has no {EPISODE_NOISE_COLUMN!r} column")
        out.append(f"| `{algo}` | {row['runs']} | {_with_episode_noise(row, 'IQM', EPISODE_NOISE_COLUMN)} | "
                   f"{row[f'P(improvement over {REFERENCE})']} |")
    return "\n".join(out)


def sizing(*folders: str) -> str:
    """``seat-env size``'s tables of shipped sizing sweeps (their results files, pooled)."""
    from .sizing import size_tier, table
    from .sweep import pooled_results

    return "\n".join(table(size_tier(pooled_results([ROOT / f for f in folders]))))


def run_times(folder: str) -> str:
    """Wall time per run of each method of a shipped sweep, from its results file."""
    from .report import score_table
    from .sweep import read_results

    _, table = score_table(read_results(ROOT / folder))
    out = ["| method | runs | s per run: min–max (mean) | all runs, h of one worker |", "| --- | --- | --- | --- |"]
    runs = hours = 0
    for algo, per in sorted(table.items()):
        walls = [r["wall_time_s"] for recs in per.values() for r in recs
                 if r.get("wall_time_s") is not None and r.get("wall_time_complete", True)]
        n = sum(len(recs) for recs in per.values())
        runs += n
        if not walls:
            out.append(f"| `{algo}` | {n} | — | — |")
            continue
        gone = n - len(walls)
        left_out = f" ({gone} resumed run{'s' * (gone > 1)} without a complete time left out)" if gone else ""
        out.append(f"| `{algo}` | {n} | {min(walls):.0f}–{max(walls):.0f} ({sum(walls) / len(walls):.0f}){left_out} "
                   f"| {sum(walls) / 3600:.2f} |")
        hours += sum(walls) / 3600
    out.append(f"| all | {runs} | | {hours:.1f} |")
    return "\n".join(out)


def v2_rescored(folder: str) -> str:
    """A shipped sweep's v1 results (protocol version 1's tasks) re-scored with the v2 score, as a check
    of the formula: per method and task the scores of its seeds, low–high; not v2 results."""
    from seat_env import benchmark

    from .report import score_table
    from .sweep import line_cells, read_results

    tasks, table = score_table(read_results(ROOT / folder))
    order = [t for t in benchmark.PROTOCOL_TASKS[1] if t in tasks]
    out = ["| method (v1 runs) | " + " | ".join(order) + " |", "|---|" + "---|" * len(order)]
    rows = []
    for algo, per in table.items():
        spans = []
        for task in order:
            scores = sorted(benchmark.task_score_v2(task, line_cells(r), failed=r["failed"], version=1)["score"] for r in per.get(task, []))
            lo, hi = (f"{round(x, 2) + 0.0:.2f}" for x in (scores[0], scores[-1])) if scores else ("—", "—")
            spans.append(lo if lo == hi else f"{lo} – {hi}")
        rows.append((algo, f"| `{algo}` | " + " | ".join(spans) + " |"))
    return "\n".join(out + [row for _, row in sorted(rows)])


#: What a region may ask for, by name; each returns the region's Markdown from its source.
GENERATORS: dict[str, Callable[..., str]] = {
    "task_ids": task_ids,
    "episode_draws": episode_draws,
    "official_ids": official_ids,
    "task_options": task_options,
    "observations": observations,
    "parameters": parameters,
    "randomization": randomization,
    "input_classes": input_classes,
    "seat_certificates": seat_certificates,
    "shipped_agents": shipped_agents,
    "tuned_references": tuned_references,
    "tuned_learners": tuned_learners,
    "results_aggregate": results_aggregate,
    "results_per_metric": results_per_metric,
    "results_against_bar": results_against_bar,
    "tuning_progress": tuning_progress,
    "tuning_cost": tuning_cost,
    "results_summary": results_summary,
    "run_times": run_times,
    "sizing": sizing,
    "per_task": per_task,
    "task_ratios": task_ratios,
    "aggregate": aggregate,
    "v2_rescored": v2_rescored,
}


def doc_files() -> list[Path]:
    """The Markdown files whose regions ``seat-env docs`` keeps: the README and ``docs/*.md``."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def render(text: str, where: str = "<text>") -> str:
    """``text`` with every generated region rewritten from its source; an unknown generator or a
    wrong argument raises ``ValueError`` naming the file and the region."""
    def fill(m: re.Match) -> str:
        name, *args = m["spec"].split()
        if name not in GENERATORS:
            raise ValueError(f"{where}: unknown generated region {name!r}; known: {sorted(GENERATORS)}")
        try:
            body = GENERATORS[name](*args)
        except (TypeError, ValueError, OSError, KeyError) as exc:
            raise ValueError(f"{where}: region {m['spec']!r}: {exc}") from exc
        body = "\n".join(m["indent"] + line if line else line for line in body.split("\n"))
        return f"{m['open']}{body}\n{m['close']}"

    opened = [m.start() for m in re.finditer(r"<!-- generated:", text)]
    matched = [m.start("open") + len(m["indent"]) for m in _REGION.finditer(text)]
    for at in sorted(set(opened) - set(matched)):
        raise ValueError(f"{where}:{text.count(chr(10), 0, at) + 1}: a generated region without its closing "
                         f"'<!-- end generated -->' at the same indentation, or a malformed opening line "
                         f"(expected '<!-- generated: NAME ARG... (seat-env docs) -->')")
    return _REGION.sub(fill, text)


def stale_regions(path: Path) -> list[str]:
    """The specs of the regions of ``path`` whose text differs from what their source gives."""
    text = path.read_text(encoding="utf-8")
    fresh = render(text, _rel(path))
    if fresh == text:
        return []
    now = {m["spec"]: m["body"] for m in _REGION.finditer(fresh)}
    return [m["spec"] for m in _REGION.finditer(text) if now.get(m["spec"]) != m["body"]]


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="seat-env docs", description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 naming every stale region")
    args = ap.parse_args(argv)
    stale = []
    try:
        for path in doc_files():
            regions = stale_regions(path)
            if not regions:
                continue
            stale += [f"{_rel(path)}: {spec}" for spec in regions]
            if not args.check:
                path.write_text(render(path.read_text(encoding="utf-8"), _rel(path)), encoding="utf-8")
    except ValueError as exc:
        print(f"seat-env docs: error: {exc}", file=sys.stderr)
        return 2
    verb = "stale" if args.check else "rewritten"
    for s in stale:
        print(f"{verb}: {s}")
    print(f"seat-env docs: {len(stale)} region(s) {verb}" if stale else "seat-env docs: every generated region is current")
    return 1 if stale and args.check else 0


if __name__ == "__main__":
    sys.exit(main())
