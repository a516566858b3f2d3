"""train.tuning: every method's search space is checked before a trial starts, the objective sees
the validation split only, and the untuned reference's objective is exactly 1."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from train import tuning


@pytest.mark.parametrize("policy", [*tuning.SEARCH_SPACES, *tuning.LEARNER_SPACES])
def test_every_declared_space_names_options_of_its_method(policy):
    if policy.startswith("sbx_"):
        if importlib.util.find_spec("sbx") is None:
            pytest.skip("needs the sbx extra")
        # in a process of its own: JAX's threads would make this worker's later forks (Ray) unsafe
        code = f"from train import tuning; assert tuning.check_space({policy!r})"
        subprocess.run([sys.executable, "-c", code], check=True, cwd=Path(__file__).resolve().parents[1])
        return
    assert tuning.check_space(policy)


@pytest.mark.parametrize("space, error", [
    ({"algo_kwargs.learning_rat": (1e-4, 1e-3)}, "'algo_kwargs.learning_rat' is not a key of its training config"),
    ({"decimation": [1, 0]}, "decimation = 0"),
    ({"decimation": []}, "decimation has no choices"),
    ({"algo_kwargs.tau": (0.05, 0.001)}, "tau range must be 0 < low < high"),
])
def test_a_bad_learner_space_is_refused_naming_it(space, error):
    with pytest.raises(ValueError, match=error):
        tuning.check_space("sac", space)


def _declared(policy):
    return tuning.recorded_space({**tuning.SEARCH_SPACES, **tuning.LEARNER_SPACES}[policy])


def test_a_space_file_gives_ranges_and_choices_and_a_bad_one_is_refused_naming_it(tmp_path, capsys):
    good = tmp_path / "space.yaml"
    good.write_text("algo_kwargs.learning_rate: {low: 3.0e-5, high: 3.0e-3}\ndecimation: [1, 2, 5, 10, 20]\n")
    space = tuning.load_space(good)
    assert space == {"algo_kwargs.learning_rate": (3e-5, 3e-3), "decimation": [1, 2, 5, 10, 20]}
    assert tuning.check_space("ppo", space) == space
    for text, error in (("decimation: 5\n", r"decimation must be \{low: a, high: b\}"),
                        ("[1, 2]\n", "expected a mapping"), ("gamma: {low: 0.9}\n", "gamma must be")):
        (tmp_path / "bad.yaml").write_text(text)
        with pytest.raises(ValueError, match=error):
            tuning.load_space(tmp_path / "bad.yaml")
    (tmp_path / "bad.yaml").write_text("algo_kwargs.learning_rat: {low: 1.0e-4, high: 1.0e-3}\n")
    assert tuning.main(["--policy", "ppo", "--space", str(tmp_path / "bad.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "'algo_kwargs.learning_rat' is not a key of its training config" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_every_from_scratch_learner_searches_the_references_force_interface_beside_its_own():
    """The action interface the references command through is on offer to every learner trained
    from scratch, as a searched choice; a residual corrects a spool command, so it has none (and
    the training config refuses the two together)."""
    for policy, space in tuning.LEARNER_SPACES.items():
        residual = policy.endswith("_residual")
        assert space.get("interface.type") == (None if residual else ["native", "force"]), policy
    with pytest.raises(ValueError, match="interface.type 'force' with residual.enabled"):
        tuning.check_space("ppo_residual", {**tuning.LEARNER_SPACES["ppo_residual"], "interface.type": ["force"]})


def test_a_learner_tuning_needs_somewhere_to_train():
    with pytest.raises(ValueError, match="give out="):
        tuning.tune_policy("ppo", "PaperSeat", 1)


@pytest.mark.parametrize("policy, space, error", [
    ("smc_qft", {"lambda": (1.0, 2.0)}, r"\['lambda'\] are not options"),
    ("smc_qft", {"lam": (2.0, 1.0)}, "lam range must be 0 < low < high"),
    ("passive", None, "no search space for 'passive'"),
])
def test_a_bad_space_is_refused_naming_it(policy, space, error):
    with pytest.raises(ValueError, match=error):
        tuning.check_space(policy, space)


def test_tuning_refuses_the_test_split_and_a_bad_budget_before_anything_runs():
    with pytest.raises(ValueError, match="may only see the 'validation' split"):
        tuning.tune_policy("smc_qft", "TruckSeat", 2, split="test")
    with pytest.raises(ValueError, match="trials must be an int >= 1"):
        tuning.tune_policy("smc_qft", "TruckSeat", 0)


def test_the_untuned_reference_s_objective_is_one():
    from train.sweep import anchors_of, reference_cells

    kw = {"episode_duration": 2.0, "t_reach": 0.5}
    anchors = anchors_of(reference_cells("TruckSeat", "validation", kw))
    assert tuning.validation_score("smc_qft", "TruckSeat", {}, anchors, kw)["score"] == 1.0
    other = tuning.validation_score("smc_qft", "TruckSeat", {"lam": 40.0}, anchors, kw)
    assert other["score"] != 1.0 and not other["failed"]


def test_a_tuning_run_shows_each_trial_as_it_ends_and_writes_its_best_configuration(tmp_path, capsys):
    pytest.importorskip("ray")
    kw = {"episode_duration": 2.0, "t_reach": 0.5}
    best = tuning.tune_policy("skyhook", "TruckSeat", 2, num_cpus=1, env_kwargs=kw, out=tmp_path, progress=True)
    err = capsys.readouterr().err
    assert all(f"[tune] skyhook on TruckSeat: trial {k}/2 score " in err for k in (1, 2))
    assert len(best["rows"]) == 2
    # the defaults are a candidate beside the trials: the better on validation is kept
    top = max(r["score"] for r in best["rows"])
    assert best["validation_score"] == max(top, best["default"]["score"])
    assert (best["chosen"], best["config"] == {}) == (("default", True) if best["default"]["score"] >= top
                                                      else ("search", False))
    lo, hi = tuning.SEARCH_SPACES["skyhook"]["natural_frequency_hz"]
    chosen = best["config"] or best["search_best"]["config"]
    assert lo <= chosen["natural_frequency_hz"] <= hi
    written = json.loads((tmp_path / tuning.TUNED).read_text())["TruckSeat"]["skyhook"]
    assert written == json.loads(json.dumps(best, default=float)) and written["split"] == "validation"
    # run again on the same OUT, budget and space: the entry is kept and said to be, nothing is tuned again
    again = tuning.tune_policy("skyhook", "TruckSeat", 2, num_cpus=1, env_kwargs=kw, out=tmp_path, progress=True)
    assert again == written
    assert "searched already in" in capsys.readouterr().err


def test_a_tuned_reference_is_its_base_with_the_shipped_options(tmp_path, monkeypatch):
    import gymnasium as gym

    import baselines
    import seat_env  # noqa: F401

    out = tmp_path / "runs"
    out.mkdir()
    entry = {"config": {"lam": 30.0, "eta": 0.05, "alpha_fraction": 0.3}, "validation_score": 1.01, "trials": 2,
             "space": _declared("smc_qft"), "rows": [], "split": "validation", "protocol_version": 2,
             "default": {"score": 1.0, "failed": False}, "chosen": "search", "search": "tpe"}
    (out / tuning.TUNED).write_text(json.dumps({"TruckSeat": {"smc_qft": entry}}))
    monkeypatch.setattr(baselines, "TUNED_PATH", tmp_path / "tuned.json")
    baselines._tuned.cache_clear()
    try:
        tuning.ship(out)
        assert "smc_qft_tuned" in baselines.available() and "skyhook_tuned" not in baselines.available()
        env = gym.make("SeatEnv/TruckSeat-v2")
        pol = baselines.make("smc_qft_tuned", env)
        assert (pol.name, pol.lam, pol.eta, pol.alpha_fraction) == ("smc_qft_tuned", 30.0, 0.05, 0.3)
        assert baselines.make("smc_qft_tuned", task="TruckSeat").lam == 30.0
        with pytest.raises(ValueError, match="not tuned on|no tuned references for task 'PaperSeat'"):
            baselines.make("smc_qft_tuned", task="PaperSeat")
        with pytest.raises(ValueError, match=r"fixes \['lam'\]"):
            baselines.make("smc_qft_tuned", env, lam=5.0)
        with pytest.raises(ValueError, match="give task="):
            baselines.make("smc_qft_tuned")
        with pytest.raises(ValueError, match="unknown baseline 'skyhook_tuned'"):
            baselines.make("skyhook_tuned", env)
        old = {k: v for k, v in entry.items() if k != "default"}
        (out / tuning.TUNED).write_text(json.dumps({"TruckSeat": {"smc_qft": old}}))
        with pytest.raises(ValueError, match=r"lacks \['default'\] \(tuned by an older train.tuning.*again"):
            tuning.ship(out)
        bad = {**entry, "split": "test"}
        (out / tuning.TUNED).write_text(json.dumps({"TruckSeat": {"smc_qft": bad}}))
        with pytest.raises(ValueError, match="not tuned on protocol 2's validation split"):
            tuning.ship(out)
    finally:
        baselines._tuned.cache_clear()


def test_a_learner_s_choice_ships_for_the_sweeps_and_a_sweep_entry_trains_it(tmp_path):
    from train import sweep

    out = tmp_path / "runs"
    out.mkdir()
    entry = {"config": {"algo_kwargs.learning_rate": 1e-4, "decimation": 5}, "validation_score": 0.4, "trials": 2,
             "space": _declared("ppo"), "rows": [], "split": "validation", "protocol_version": 2,
             "default": {"score": 0.3, "failed": False}, "chosen": "search", "search": "tpe"}
    (out / tuning.TUNED).write_text(json.dumps({"PaperSeat": {"ppo": entry}}))
    refs, learners = tmp_path / "refs.json", tmp_path / "learners.json"
    compared = {**entry, "space": {**entry["space"], "decimation": [1, 2, 5, 10]}}  # a comparison's narrower range
    (out / tuning.TUNED).write_text(json.dumps({"PaperSeat": {"ppo": compared}}))
    with pytest.raises(ValueError, match="ppo on PaperSeat was searched in another space than its declared one"):
        tuning.ship(out, dest=refs, learner_dest=learners)
    assert not learners.exists()
    (out / tuning.TUNED).write_text(json.dumps({"PaperSeat": {"ppo": entry}}))
    assert tuning.ship(out, dest=refs, learner_dest=learners) == [learners] and not refs.exists()
    shipped = json.loads(learners.read_text())
    assert shipped["split"] == "validation" and shipped["tasks"]["PaperSeat"]["ppo"]["config"] == entry["config"]
    (tmp_path / "s.yaml").write_text(f"tasks: [PaperSeat]\nseeds: [0]\nbudget: 40.96\nalgorithms:\n"
                                     f"  - {{name: ppo, tuned: {learners}}}\n")
    (trial,) = sweep.plan_trials(sweep.load_sweep(tmp_path / "s.yaml"))
    assert (trial["chosen_on"], trial["chosen_by"]) == ("validation", str(learners))
    assert trial["overrides"]["decimation"] == 5 and trial["overrides"]["algo_kwargs.learning_rate"] == 1e-4


@pytest.mark.slow
def test_a_learner_tuning_trains_each_trial_and_a_sweep_entry_takes_its_choice(tmp_path):
    pytest.importorskip("ray")
    from train import sweep
    from train.training import source_revision

    kw = {"episode_duration": 0.5, "t_reach": 0.25}
    small = {"num_envs": 4, "env_kwargs.episode_duration": 0.5, "algo_kwargs.n_steps": 250,
             "algo_kwargs.batch_size": 250, "algo_kwargs.n_epochs": 1, "eval.freq": 1000, "eval.episodes": 1,
             "eval.env_kwargs.episode_duration": 0.5, "checkpoint.freq": 1000, "log_formats": ["csv"]}
    space = {"algo_kwargs.learning_rate": (1e-4, 1e-3), "policy_kwargs.log_std_init": [-2.0, -1.0]}
    best = tuning.tune_policy("ppo", "PaperSeat", 2, space=space, num_cpus=1, env_kwargs=kw, out=tmp_path,
                              progress=False, train_set=small, budget_seconds=1.0)
    assert len(best["rows"]) == 2 and set(best["config"] or best["search_best"]["config"]) == set(space)
    assert len(list((tmp_path / "trials" / "PaperSeat" / "ppo").glob("*/best_model.zip"))) == 3  # + the default
    for cand in (*best["rows"], best["default"]):  # what each trial cost: 1 s at 1 kHz, 4 PPO updates of 1 epoch
        assert cand["decisions"] == 1000 and cand["simulated_seconds"] == pytest.approx(1.0, rel=1e-12)
        assert cand["gradient_steps"] == 4 and cand["wall_time_s"] > 0
        assert cand["source"] == source_revision()  # the commit each trial trained on, as a sweep's lines record
    # another machine with the trial results alone (no models, no tuned.json) replays the same search, training nothing
    moved = tmp_path / "moved"
    moved.mkdir()
    (moved / tuning.TRIAL_RESULTS).write_bytes((tmp_path / tuning.TRIAL_RESULTS).read_bytes())
    again = tuning.tune_policy("ppo", "PaperSeat", 2, space=space, num_cpus=1, env_kwargs=kw, out=moved,
                               progress=False, train_set=small, budget_seconds=1.0)
    assert again == json.loads(json.dumps(best, default=float)) and not (moved / "trials").exists()
    text = (f"tasks: [PaperSeat]\nseeds: [0]\nbudget: 40.96\nalgorithms:\n"
            f"  - {{name: ppo, tuned: {tmp_path / tuning.TUNED}}}\n")
    (tmp_path / "s.yaml").write_text(text)
    (trial,) = sweep.plan_trials(sweep.load_sweep(tmp_path / "s.yaml"))
    assert trial["chosen_on"] == "validation" and trial["chosen_by"] == str(tmp_path / tuning.TUNED)
    assert {k: trial["overrides"][k] for k in best["config"]} == best["config"]
    (tmp_path / "t.yaml").write_text(text.replace("[PaperSeat]", "[PaperSeat, TruckSeat]"))
    with pytest.raises(sweep.SweepError, match=r"holds no tuned 'ppo' for \['TruckSeat'\]"):
        sweep.load_sweep(tmp_path / "t.yaml")


def test_a_trial_s_result_is_recorded_once_and_read_back_whatever_a_crash_left(tmp_path):
    import numpy as np

    key = {"task": "PaperSeat", "policy": "ppo", "digest": "d", "budget_seconds": 250.0, "protocol_version": 2,
           "env_kwargs": {}}
    tuning._record_trial(tmp_path, key, {"decimation": 5}, {"score": np.float64(0.25), "failed": np.bool_(False),
                                                           "decisions": np.int64(49152)})
    with open(tmp_path / tuning.TRIAL_RESULTS, "a") as fh:
        fh.write('{"key": {"task": "PaperSeat", "policy": "ppo", "dig')  # a line a crash cut short
    later = {**key, "digest": "e"}
    tuning._record_trial(tmp_path, later, {"decimation": 2}, {"score": -0.5, "failed": True})
    found = tuning.recorded_trials(tmp_path)
    assert found == {tuning._trial_key(key): {"score": 0.25, "failed": False, "decisions": 49152},
                     tuning._trial_key(later): {"score": -0.5, "failed": True}}
    assert found[tuning._trial_key(key)]["failed"] is False
    # another budget (or task, method, configuration, episodes) is another trial
    assert tuning._trial_key({**key, "budget_seconds": 40.96}) not in found
    assert tuning.recorded_trials(tmp_path / "none") == {}


def test_a_choice_at_an_edge_of_its_range_is_named():
    space = {"f": (0.5, 8.0), "d": [1, 2, 5, 10], "z": [False, True], "u": [0.9, 0.5]}
    assert tuning.at_edge("skyhook", "f", 7.94, space) == "high"
    assert tuning.at_edge("skyhook", "f", 0.51, space) == "low"
    assert tuning.at_edge("skyhook", "f", 2.0, space) is None
    # an ordered list of numbers has ends (a decision interval of 10 may want 20); yes/no and unordered lists not
    assert [tuning.at_edge("ppo", "d", d, space) for d in (1, 2, 5, 10)] == ["low", None, None, "high"]
    assert tuning.at_edge("ppo", "z", True, space) is None and tuning.at_edge("ppo", "u", 0.5, space) is None
    assert tuning.at_edge("smc_qft", "alpha_fraction", 0.949) is None  # short of the stability limit by design
    assert tuning.at_edge("smc_qft", "alpha_fraction", 0.0201) == "low"


@pytest.mark.parametrize("task", ["PaperSeat", "TruckSeat"])
def test_smc_sat_reaching_gain_above_the_actuators_authority_acts_only_through_its_ratio_to_the_layer(task):
    """The plant edge of ``smc_sat``'s η (PLANT_EDGES): at PaperSeat's choice (η 171 m/s², above
    the actuator's authority), halving η and the boundary layer together leaves an episode's
    metrics as they were, so the range's top does not cut the search short."""
    import gymnasium as gym
    import numpy as np

    import baselines
    import seat_env  # noqa: F401  (registers the tasks)

    def episode(eta, phi):
        env = gym.make(f"SeatEnv/{task}-v2", episode_duration=3.0)
        policy = baselines.make("smc_sat", env, lam=60.2, eta=eta, boundary_layer=phi)
        obs, info = env.reset(seed=3)
        policy.reset(info["nominal_params"], 1)
        done = False
        while not done:
            action, _ = policy.predict(obs[None], deterministic=True)
            obs, _, term, trunc, info = env.step(np.asarray(action, dtype=np.float32).reshape(1))
            done = term or trunc
        return info["episode_metrics"]

    assert tuning.SEARCH_SPACES["smc_sat"]["eta"][1] > 69.0 and tuning.at_edge("smc_sat", "eta", 171.0) is None
    chosen, halved = episode(170.9, 0.2471), episode(170.9 / 2, 0.2471 / 2)
    for metric in ("awk_rms", "peak_force", "chattering_energy", "tracking_rms"):
        assert halved[metric] == pytest.approx(chosen[metric], rel=1e-2), metric
    below = episode(170.9 / 10, 0.2471)  # below the authority, η matters by itself
    assert any(abs(below[m] / chosen[m] - 1) > 1e-2 for m in ("awk_rms", "peak_force", "chattering_energy"))


def _shipped_choices():
    import baselines

    files = [baselines.TUNED_PATH, tuning.LEARNERS_TUNED_PATH]
    for path in (f for f in files if f.is_file()):
        for task, per in json.loads(path.read_text(encoding="utf-8"))["tasks"].items():
            for policy, entry in per.items():
                yield path.name, task, policy, entry


def test_every_shipped_choice_was_searched_in_its_declared_space_and_its_edges_are_shown():
    """Each shipped choice is the declared search's in the declared space; a choice at an edge of
    its range (which the range may have cut short) is named in docs/protocol.md's table."""
    from train import doc_tables

    choices = list(_shipped_choices())
    assert choices
    lines = doc_tables.tuned_references().splitlines()[2:] + doc_tables.tuned_learners().splitlines()[2:]
    table = {(cells[0], cells[1]): cells[3] for cells in (row.strip("| ").split(" | ") for row in lines)}
    for name, task, policy, entry in choices:
        declared = {**tuning.SEARCH_SPACES, **tuning.LEARNER_SPACES}[policy]
        assert entry["space"] == tuning.recorded_space(declared), (name, task, policy)
        assert len(entry["rows"]) == entry["trials"] == tuning.TUNING_TRIALS
        assert entry["search"] == tuning.TUNING_SEARCH, (name, task, policy)
        assert tuning.ranked_alike(entry), (name, task, policy)  # no failed trial outranked a finished one
        edges = [k for k, v in entry["config"].items() if tuning.at_edge(policy, k, v)]
        shown = table[(task, f"`{policy}_tuned`" if policy in tuning.SEARCH_SPACES else f"`{policy}`")]
        assert all(k in shown for k in edges) and (edges or shown == "—"), (task, policy, shown)


def test_every_kept_unfinished_tuning_trial_is_the_declared_search_s_at_this_protocol():
    """docs/results/tuning/<method>/ keeps an unfinished learner tuning across machines
    (docs/protocol.md): each recorded trial is the method's, at the tuning budget and protocol, on
    the official episodes, its digest that of its overrides, and each searched value in the
    method's declared space (or the folder's space.yaml, a comparison of ranges); nothing but the
    space, the run schedule and the held spans is set."""
    from train import protocol
    from train.algorithms import MissingExtraError
    from train.choices import config_hash

    kept = sorted((Path(__file__).resolve().parent.parent / "docs" / "results" / "tuning").glob("*/" + tuning.TRIAL_RESULTS))
    assert kept
    fixed = {*protocol.run_schedule(1), *protocol.EXPERIENCE_SPANS}
    for path in kept:
        rows = [json.loads(line) for line in path.read_text().splitlines()]
        policy = rows[0]["key"]["policy"]  # a folder with a space.yaml compares another space of its method
        own = path.parent / "space.yaml"
        assert path.parent.name == policy or own.is_file(), path
        space = tuning.load_space(own) if own.is_file() else tuning.LEARNER_SPACES[policy]
        if own.is_file():
            try:  # its keys checked against the method's training config where the method's engine is installed
                space = tuning.check_space(policy, space)
            except MissingExtraError:
                pass
        assert rows and tuning.recorded_trials(path.parent).keys() == {tuning._trial_key(r["key"]) for r in rows}
        for row in rows:
            key, over = row["key"], row["overrides"]
            assert (key["policy"], key["protocol_version"], key["env_kwargs"]) == (policy, protocol.PROTOCOL_VERSION, {})
            assert key["budget_seconds"] == tuning.benchmark.budget_seconds(tuning.LEARNER_TIER)
            assert key["digest"] == config_hash(over) and set(over) <= set(space) | fixed, (path, over)
            assert set(space) <= set(over) or not set(space) & set(over), (path, over)  # a trial, or the defaults
            for name, value in over.items():
                spec = space.get(name)
                assert spec is None or (value in spec if isinstance(spec, list) else spec[0] <= value <= spec[1]), \
                    (path, name, value)
            assert {"score", "failed", *tuning.TRIAL_COST} <= set(row["result"]), path
        # a task done: its entry is the search of this space, its rows and defaults the recorded trials
        scored = {r["result"]["score"] for r in rows}
        tuned = path.with_name(tuning.TUNED)
        for task, per in json.loads(tuned.read_text()).items() if tuned.is_file() else ():
            entry = per[policy]
            assert entry["space"] == tuning.recorded_space(space) and entry["trials"] == tuning.TUNING_TRIALS
            # the search stored, its defaults still training (a rerun evaluates them): nothing chosen yet
            assert ("default" in entry) == ("chosen" in entry), (path, task)
            defaults = [entry["default"]] if "default" in entry else []
            assert all(c["score"] in scored for c in (*entry["rows"], *defaults)), (path, task)


def _entry(rows, default, **extra):
    return {"rows": [{"config": {"x": i}, "score": sc, "failed": f} for i, (sc, f) in enumerate(rows)],
            "default": {"score": default[0], "failed": default[1]}, **extra}


def test_a_failed_trial_ranks_below_every_finished_one():
    """A failure scores at most 0 (0 with undefined metrics); a finished run worse than no control
    scores below 0. The search and the choice rank the finished run first (seat_env.benchmark.rank_key)."""
    from seat_env.benchmark import rank_key

    failed, finished = {"score": 0.0, "failed": True}, {"score": -2.5, "failed": False}
    assert rank_key(finished) > rank_key(failed) and rank_key({"score": 0.1, "failed": False}) > rank_key(finished)
    assert tuning.search_objective(failed) == float("-inf") and tuning.search_objective(finished) == -2.5
    # entries searched on the score alone: kept where that order was the same, searched again where not
    assert tuning.ranked_alike(_entry([(1.1, False), (0.0, True)], (1.0, False)))
    assert tuning.ranked_alike(_entry([(1.1, False), (-0.4, False)], (1.0, False)))
    assert not tuning.ranked_alike(_entry([(-0.3, False), (0.0, True)], (0.5, False)))
    assert not tuning.ranked_alike(_entry([(-0.2, False)], (0.0, True)))  # failed defaults above a trial
    assert not tuning.ranked_alike(_entry([(0.0, True)], (0.0, True)))  # TPE saw scores, not -inf
    assert tuning.ranked_alike(_entry([(0.0, True)], (0.0, True), ranking=tuning.TUNING_RANKING))
    assert not tuning.ranked_alike(_entry([(1.0, False)], (0.0, False), ranking="score"))


def test_an_entry_searched_with_failures_ranked_above_finished_trials_is_searched_again_and_not_shipped(tmp_path):
    space = tuning.recorded_space(tuning.SEARCH_SPACES["skyhook"])
    base = {"config": {}, "validation_score": 0.0, "trials": 2, "space": space, "chosen": "default", "split": "validation",
            "protocol_version": tuning.protocol.PROTOCOL_VERSION, "search": tuning.TUNING_SEARCH}
    stale = {**base, **_entry([(-0.3, False), (0.0, True)], (0.0, True))}
    (tmp_path / tuning.TUNED).write_text(json.dumps({"TruckSeat": {"skyhook": stale}}))
    assert tuning._finished(tmp_path, "TruckSeat", "skyhook", 2, tuning.SEARCH_SPACES["skyhook"]) is None
    with pytest.raises(ValueError, match="skyhook on TruckSeat was not searched as 'finished first, then score' ranks"):
        tuning.ship(tmp_path, dest=tmp_path / "refs.json", learner_dest=tmp_path / "learners.json")
    assert not (tmp_path / "refs.json").exists()
    kept = {**base, **_entry([(0.4, False), (0.0, True)], (0.3, False))}
    (tmp_path / tuning.TUNED).write_text(json.dumps({"TruckSeat": {"skyhook": kept}}))
    assert tuning._finished(tmp_path, "TruckSeat", "skyhook", 2, tuning.SEARCH_SPACES["skyhook"]) == kept


def test_the_learners_table_shows_each_shipped_choice_and_its_edges(tmp_path, monkeypatch):
    from train import doc_tables

    monkeypatch.setattr(tuning, "LEARNERS_TUNED_PATH", tmp_path / "none.json")
    assert doc_tables.tuned_learners() == "No learner's choices are shipped yet."
    space = tuning.LEARNER_SPACES["ppo_residual"]
    rate, interval = 0.97 * space["algo_kwargs.learning_rate"][1], space["decimation"][-1]  # both at the top
    entry = {**_entry([(0.5, False), (0.0, True)], (0.0, True)), "validation_score": 0.5,
             "config": {"algo_kwargs.learning_rate": rate, "decimation": interval, "zero_init": True}}
    path = tmp_path / "tuned_learners.json"
    path.write_text(json.dumps({"tasks": {"TruckSeat": {"ppo_residual": entry}}}))
    monkeypatch.setattr(tuning, "LEARNERS_TUNED_PATH", path)
    row = doc_tables.tuned_learners().splitlines()[2]
    assert row == (f"| TruckSeat | `ppo_residual` | algo_kwargs.learning_rate {rate:.3g}, decimation {interval}, zero_init True | "
                   "algo_kwargs.learning_rate (high), decimation (high) | 0.500 | 0.000 | 2: 0.500, 1 |")



def test_the_range_rule_keeps_a_wider_space_only_where_it_scores_as_well_across_the_tasks(tmp_path, capsys):
    narrow_space = tuning.recorded_space({"algo_kwargs.learning_rate": (3e-5, 3e-3), "algo_kwargs.gamma": [0.99, 0.999],
                                          "policy_kwargs.log_std_init": [-3.0, -2.0, -1.0]})
    wide_space = tuning.recorded_space({"algo_kwargs.learning_rate": (1e-5, 3e-3), "algo_kwargs.gamma": [0.99, 0.999, 0.9995],
                                        "policy_kwargs.log_std_init": [-4.0, -3.0, -2.0, -1.0]})

    def write(folder, space, scores):
        folder.mkdir()
        per = {t: {"ppo": {"space": space, "validation_score": sc, **({"chosen": "search"} if done else {})}}
               for t, (sc, done) in scores.items()}
        (folder / tuning.TUNED).write_text(json.dumps(per))
        return folder

    wide = write(tmp_path / "wide", wide_space, {"PaperSeat": (0.14, True), "TruckSeat": (0.10, True),
                                                 "TruckSeatRoad": (0.9, False)})  # its defaults still training
    narrow = write(tmp_path / "narrow", narrow_space, {"PaperSeat": (0.10, True), "TruckSeat": (0.12, True),
                                                       "TruckSeatBump": (0.5, True)})
    cmp = tuning.compare_spaces(wide, narrow, "ppo")
    assert cmp["tasks"] == {"PaperSeat": {"wide": 0.14, "narrow": 0.10}, "TruckSeat": {"wide": 0.10, "narrow": 0.12}}
    assert cmp["mean"] == pytest.approx({"wide": 0.12, "narrow": 0.11}) and cmp["keep"] == "wide"
    assert cmp["only"] == ["TruckSeatBump"]
    # the wider space loses once its mean falls below the narrower's
    (wide / tuning.TUNED).write_text((wide / tuning.TUNED).read_text().replace("0.14", "0.11"))
    assert tuning.compare_spaces(wide, narrow, "ppo")["keep"] == "narrow"
    assert tuning.main(["--policy", "ppo", "--out", str(wide), "--against", str(narrow)]) == 0
    out = capsys.readouterr().out
    assert "| TruckSeat | 0.1 | 0.12 |" in out and f"range rule: keep {narrow}'s space" in out
    # the narrower space given as the wider one is refused, naming every key it does not hold
    with pytest.raises(ValueError, match=r"does not contain .* at \['algo_kwargs.gamma', 'algo_kwargs.learning_rate', "
                                         r"'policy_kwargs.log_std_init'\]"):
        tuning.compare_spaces(narrow, wide, "ppo")
    with pytest.raises(ValueError, match="no finished tuning of 'sac'"):
        tuning.compare_spaces(wide, narrow, "sac")
    alone = write(tmp_path / "alone", narrow_space, {"TruckSeatRandom": (0.5, True)})
    with pytest.raises(ValueError, match="no task of 'ppo' both finished"):
        tuning.compare_spaces(wide, alone, "ppo")
    assert tuning.main(["--policy", "ppo", "--out", str(tmp_path / "none"), "--against", str(narrow)]) == 2
    with pytest.raises(SystemExit):  # which method's tunings: refused before anything is read
        tuning.main(["--ship", "--out", str(wide), "--against", str(narrow)])
    assert "--against compares two tunings of one method: give --policy" in capsys.readouterr().err
