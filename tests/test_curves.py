"""train.curves: a run's checkpoints scored on the validation cells against simulated seconds."""

import json

import pytest

from train import curves, protocol

SHORT = {"episode_duration": 0.5, "t_reach": 0.25}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    pytest.importorskip("stable_baselines3")
    from train.training import train

    out = tmp_path_factory.mktemp("run")
    train("ppo", "SeatEnv/PaperSeat-v2", None, seed=0, simulated_seconds=2.0, out_dir=out, progress=False, verbose=0,
          overrides={"num_envs": 2, "env_kwargs.episode_duration": 0.5, "algo_kwargs.n_steps": 250,
                     "algo_kwargs.batch_size": 250, "algo_kwargs.n_epochs": 1, "eval.freq": 1000, "eval.episodes": 1,
                     "eval.env_kwargs.episode_duration": 0.5, "checkpoint.freq": 1000, "log_formats": ["csv"]})
    return out


def test_each_checkpoint_is_scored_against_anchors_on_the_same_episodes(run, monkeypatch):
    from train.loading import load_sb3
    from train.training import checkpoints

    c = curves.validation_curve(run, "PaperSeat", episodes=1, progress=False, env_kwargs=SHORT)
    steps = sorted(s for _, s in checkpoints(run))
    assert c["decisions"] == steps and len(steps) >= 2
    assert c["simulated_seconds"] == pytest.approx([s * 1e-3 for s in steps], rel=1e-12)  # 1 kHz, no decimation
    # the last point, recomputed here: the checkpoint and the anchors on the same validation episodes
    path = run / "checkpoints" / f"model_{steps[-1]}_steps.zip"
    norm = path.with_name(f"model_vecnormalize_{steps[-1]}_steps.npz")
    pol = load_sb3(path, vecnormalize=norm if norm.is_file() else None)
    recs = protocol.evaluate_task("PaperSeat", pol, "validation", episodes=1, env_kwargs=SHORT)
    ref = protocol.evaluate_task("PaperSeat", protocol.REFERENCE, "validation", episodes=1, env_kwargs=SHORT)
    none = protocol.evaluate_task("PaperSeat", protocol.NO_CONTROL, "validation", episodes=1, env_kwargs=SHORT)
    assert c["score"][-1] == pytest.approx(protocol.score_cells("PaperSeat", recs, ref, none)["score"], rel=1e-9)
    # a rerun scores nothing again
    monkeypatch.setattr(protocol, "evaluate_task", lambda *a, **k: pytest.fail("scored again"))
    assert curves.validation_curve(run, "PaperSeat", episodes=1, progress=False, env_kwargs=SHORT) == c
    stored = json.loads((run / curves.CURVE_FILE).read_text())
    assert len(next(iter(stored.values()))["points"]) == len(steps)


def test_a_folder_that_is_not_a_run_or_a_bad_stride_is_refused(run, tmp_path):
    with pytest.raises(ValueError, match="not a seat-env train --out"):
        curves.validation_curve(tmp_path, "PaperSeat")
    with pytest.raises(ValueError, match="every must be an int >= 1"):
        curves.validation_curve(run, "PaperSeat", every=0)
    assert curves.main([str(tmp_path), "--task", "PaperSeat"]) == 2


def test_runs_that_need_the_anchors_together_evaluate_them_once(tmp_path, monkeypatch):
    """Two trials of a task that end together: the second waits for the first's anchors rather than
    evaluate them again, and a third task's anchors written meanwhile are kept beside them."""
    import threading
    import time

    calls = []

    def slow_anchor_cells(task, split, env_kwargs, episodes):
        calls.append(task)
        time.sleep(0.3)  # long enough for the others to arrive while it evaluates
        return {"reference": {"null": {"task": task}}, "no_control": {"null": {}}}

    monkeypatch.setattr(protocol, "anchor_cells", slow_anchor_cells)
    got = []
    threads = [threading.Thread(target=lambda t=t: got.append(curves.curve_anchors(tmp_path, t, episodes=2)))
               for t in ("PaperSeat", "PaperSeat", "TruckSeat", "PaperSeat")]
    for th in threads:
        th.start()
        time.sleep(0.02)
    for th in threads:
        th.join()
    assert sorted(calls) == ["PaperSeat", "TruckSeat"]
    assert sorted(g["reference"]["null"]["task"] for g in got) == ["PaperSeat"] * 3 + ["TruckSeat"]
    stored = json.loads((tmp_path / "curve_anchors.json").read_text())
    assert sorted(stored) == ["PaperSeat/validation/x2", "TruckSeat/validation/x2"]
