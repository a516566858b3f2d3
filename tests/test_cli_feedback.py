"""Feedback on long waits (first-use compile notice, progress lines) and the small CLI fixes."""

from __future__ import annotations

import importlib.util
import logging
import sys
from pathlib import Path

import pytest

from seat_env import _jit
from train.cli import main
from train.evaluate import evaluate

KERNEL = "from numba import njit\n\n\n@njit(cache=True)\ndef f(x):\n    return x + {}\n"


def load(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_cold_cache_detection(tmp_path):
    src = tmp_path / "kern.py"
    src.write_text(KERNEL.format(1))
    first = load(src, "kern_a").f
    assert _jit.is_cold(first)  # nothing compiled, no cache on disk
    assert first(1) == 2
    assert not _jit.is_cold(first)  # compiled in this process
    assert not _jit.is_cold(load(src, "kern_b").f)  # a fresh dispatcher finds numba's cache index
    src.write_text(KERNEL.format(10))  # edited source: the cached code is stale
    assert _jit.is_cold(load(src, "kern_c").f)


def test_compile_notice_said_once(tmp_path, monkeypatch, caplog):
    src = tmp_path / "kern2.py"
    src.write_text(KERNEL.format(2))
    cold = load(src, "kern2").f
    monkeypatch.setattr(_jit, "_announced", False)
    with caplog.at_level(logging.WARNING, logger="seat_env"):
        _jit.announce_compile(cold)
        _jit.announce_compile(cold)
    notes = [r.getMessage() for r in caplog.records if r.name == "seat_env"]
    assert len(notes) == 1 and notes[0].startswith("compiling seat_env kernels (first use only, ~")


def test_no_notice_once_compiled(monkeypatch, caplog):
    import gymnasium as gym
    import numpy as np

    from seat_env.envs import _shell

    env = gym.make("SeatEnv/TruckSeat-v2", episode_duration=0.002)
    env.reset(seed=0)
    env.step(np.zeros(1, np.float32))  # compiled now (its own notice, on a cold cache, is not what is tested)
    caplog.clear()
    monkeypatch.setattr(_jit, "_announced", False)
    with caplog.at_level(logging.WARNING, logger="seat_env"):
        _jit.announce_compile(_shell.step_kernel("truck", 1, False), _shell.RESET_KERNELS["truck"])
        gym.make("SeatEnv/TruckSeat-v2")
    assert not [r for r in caplog.records if r.name == "seat_env"]


def test_evaluate_prints_a_line_per_chunk_when_not_a_tty(capsys):
    assert not sys.stderr.isatty()
    evaluate("SeatEnv/TruckSeat-v2", "passive", episodes=3, seed=10_000, num_envs=2,
             env_kwargs={"episode_duration": 0.01, "t_reach": 0.0})
    err = capsys.readouterr().err.splitlines()
    assert err == [
        "evaluate: passive on SeatEnv/TruckSeat-v2: episodes 0..1 of 3 ...",
        err[1],
        "evaluate: passive on SeatEnv/TruckSeat-v2: episodes 2..2 of 3 ...",
        err[3],
    ]
    assert err[1].startswith("evaluate: [1/2] 2 episodes done, ") and err[3].startswith("evaluate: [2/2] 1 episodes")


def test_qft_usage_names_the_command(capsys):
    assert main(["qft", "--help"]) == 0
    assert capsys.readouterr().out.startswith("usage: seat-env qft")


def test_demo_help_and_out(tmp_path, monkeypatch, capsys):
    pytest.importorskip("matplotlib")
    with pytest.raises(SystemExit):
        main(["--help"])
    top = capsys.readouterr().out
    assert "demo" in top and "interactive" not in top and "animated" not in top
    monkeypatch.chdir(tmp_path)
    assert main(["demo", "--out", "figs/passive.png", "--duration", "1.5"]) == 0
    out = capsys.readouterr().out
    png = tmp_path / "figs" / "passive.png"
    assert png.is_file() and f"plot: {png}" in out
    assert main(["demo", "--out", "folder", "--duration", "1.5"]) == 0
    assert (tmp_path / "folder" / "passive_seat.png").is_file()
    assert f"plot: {tmp_path / 'folder' / 'passive_seat.png'}" in capsys.readouterr().out
