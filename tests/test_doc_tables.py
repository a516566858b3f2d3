"""The docs cannot drift: every table of the README and ``docs/`` that restates the code or the
results is a generated region (``seat-env docs``, ``train.doc_tables``), and a committed doc that
differs from what its source gives fails here. Also the front door's own rules: the README is a
newcomer's page (short, no work history)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from train import doc_tables
from train.cli import main

ROOT = Path(__file__).resolve().parents[1]
DOCS = doc_tables.doc_files()


@pytest.mark.parametrize("path", DOCS, ids=[p.relative_to(ROOT).as_posix() for p in DOCS])
def test_every_generated_region_is_current(path):
    assert doc_tables.stale_regions(path) == [], "run `seat-env docs` and commit what it rewrites"


def test_the_tables_that_restate_the_code_and_results_are_generated():
    specs = {m["spec"].split()[0] for p in DOCS for m in doc_tables._REGION.finditer(p.read_text(encoding="utf-8"))}
    assert specs == set(doc_tables.GENERATORS)  # every generator is used, none is dead
    text = {p.name: p.read_text(encoding="utf-8") for p in DOCS}
    for name, spec in (("environments.md", "observations PaperSeat"), ("environments.md", "observations TruckSeat"),
                       ("training.md", "shipped_agents"), ("README.md", "task_ids"),
                       ("results.md", "run_times docs/results/standard"), ("results.md", "run_times docs/results/short")):
        assert f"<!-- generated: {spec} (seat-env docs) -->" in text[name], (name, spec)


def test_a_stale_region_is_named_and_rewritten(tmp_path):
    doc = tmp_path / "x.md"
    body = doc_tables.official_ids()
    doc.write_text("Tasks:\n  <!-- generated: official_ids (seat-env docs) -->\n  stale text\n"
                   "  <!-- end generated -->\nafter\n", encoding="utf-8")
    assert doc_tables.stale_regions(doc) == ["official_ids"]
    fresh = doc_tables.render(doc.read_text(encoding="utf-8"))
    assert fresh == f"Tasks:\n  <!-- generated: official_ids (seat-env docs) -->\n  {body}\n  <!-- end generated -->\nafter\n"
    doc.write_text(fresh, encoding="utf-8")
    assert doc_tables.stale_regions(doc) == []


def test_the_observation_tables_are_the_schema_s():
    from seat_env.envs import make_config, observation_table

    for task in ("PaperSeat", "TruckSeat"):
        rows = observation_table(make_config(task, observation_mode="full_state"))
        table = doc_tables.observations(task)
        assert len([line for line in table.splitlines() if re.match(r"\| \d+ \|", line)]) == len(rows)
        assert f"| {len(rows) - 1} | `{rows[-1]['name']}` | {rows[-1]['unit']} |" in table


def test_the_shipped_agents_table_has_every_agent():
    from train import agents

    table = doc_tables.shipped_agents()
    assert [re.match(r"\| `(\w+)` \|", line)[1] for line in table.splitlines()[2:]] == agents.available()


@pytest.mark.parametrize("text, error", [
    ("<!-- generated: no_such_table (seat-env docs) -->\n<!-- end generated -->\n", "unknown generated region 'no_such_table'"),
    ("a\n<!-- generated: official_ids (seat-env docs) -->\nno end\n", r"x.md:2: a generated region without its closing"),
    ("  <!-- generated: official_ids (seat-env docs) -->\n<!-- end generated -->\n", "x.md:1: a generated region without"),
    ("<!-- generated: observations NoSuchTask (seat-env docs) -->\n<!-- end generated -->\n",
     "region 'observations NoSuchTask': unknown task 'NoSuchTask'"),
    ("<!-- generated: per_task short (seat-env docs) -->\n<!-- end generated -->\n", "column 'short': expected FOLDER:ALGORITHM"),
])
def test_a_bad_region_is_refused_naming_it(text, error):
    with pytest.raises(ValueError, match=error):
        doc_tables.render(text, "x.md")


def test_seat_env_docs_check_passes_on_the_committed_docs(capsys):
    assert main(["docs", "--check"]) == 0
    assert "every generated region is current" in capsys.readouterr().out


def test_the_shipped_results_keep_their_sweep_file():
    """Every shipped results folder keeps the sweep file it ran from (for protocol 1's folders,
    ``train/sweeps`` now holds protocol 2's files, which left out the configurations chosen on
    test and say so), and that file, read under its results' protocol, plans exactly their trials
    of the algorithms they hold (a part of a sweep, ``--algorithms``, holds some of the file's)."""
    from seat_env.benchmark import protocol_version_of
    from train import sweep

    stamps = sorted((ROOT / "docs" / "results").glob("*/sweep.yaml"))
    assert stamps
    for stamp in stamps:
        lines = sweep.read_results(stamp.parent)
        (version,) = {protocol_version_of(r) for r in lines}
        held = {sweep.algorithm_label(r) for r in lines}
        planned = {t["trial"] for t in sweep.plan_trials(sweep.load_sweep(stamp, version=version))
                   if sweep.algorithm_label(t) in held}
        assert planned == {r["trial"] for r in lines}, stamp.parent.name


def test_the_readme_is_a_front_door():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= 160
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = path.read_text(encoding="utf-8")
        history = re.findall(r"\bissue *#?\d+|\bsessions?\b", text, re.I)
        assert not history, (path.name, history[:3])


def test_the_readme_s_results_carry_the_test_episodes_noise():
    # a deterministic reference's seeds alone give a point; the episodes' interval is not one
    rows = {line.split("|")[1].strip(" `"): line.split("|")[3].strip()
            for line in doc_tables.results_summary("docs/results/references").splitlines()[2:]}
    iqm, interval = rows["smc"].split(" [")
    low, high = (float(v) for v in interval.rstrip("]").split(", "))
    assert low < float(iqm) < high



def test_per_task_cells_carry_the_test_episodes_noise():
    # the same in the per-task tables: smc's one run on the randomised task, and its row over the five
    rows = doc_tables.per_task("references:smc", "references:smc_qft").splitlines()
    assert "[95 % CI: seeds and test episodes]" in rows[0]
    cells = {line.split("|")[1].strip(): line.split("|")[2].strip() for line in rows[4:]}
    for task in ("TruckSeatRandom", "**all five**"):
        iqm, low, high = (float(v) for v in re.match(r"(?:IQM )?(\S+) \[(\S+), (\S+)\]", cells[task]).groups())
        assert low < iqm < high, cells[task]


def test_the_tuning_cost_table_has_every_kept_tuning_and_its_trials():
    from train import tuning

    rows = doc_tables._table_rows(doc_tables.tuning_cost().splitlines())
    kept = sorted(p.parent for p in (ROOT / "docs" / "results" / "tuning").glob(f"*/{tuning.TRIAL_RESULTS}"))
    assert [r[0] for r in rows[:-1]] == [f"`{p.name}`" for p in kept]
    counts = [len(tuning.recorded_trials(p)) for p in kept]
    assert [int(r[2]) for r in rows[:-1]] == counts and rows[-1][:3] == ["all", "", str(sum(counts))]
    assert all(int(r[1]) == len(tuning.done_entries(p)) for r, p in zip(rows, kept))
    assert float(rows[-1][3]) == pytest.approx(sum(float(r[3]) for r in rows[:-1]), abs=0.05 * len(kept))
