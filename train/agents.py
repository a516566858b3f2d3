"""Registry of shipped learned agents (``learned:NAME`` policies).

Shipped agents live in ``train/agents/NAME.zip`` with ``NAME.json`` (how it was trained: command,
config, steps, wall time, machine, and how to rebuild the policy: decimation, residual,
normalisation) and ``NAME_vecnormalize.npz`` (observation normalisation statistics). They load
with no unpickling at all (``train.loading``).

>>> from train import agents
>>> agents.available()                       # doctest: +SKIP
['PaperSeat', 'TruckSeat', 'TruckSeatRandom', 'TruckSeatRoad']
>>> policy = agents.load_path("runs/x/best_model.zip")   # a trained run   # doctest: +SKIP
>>> from train.evaluate import evaluate
>>> evaluate("SeatEnv/TruckSeat-v0", policy, episodes=4, seed=10_000)      # doctest: +SKIP
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .loading import load_sb3, read_sidecar

__all__ = ["AGENT_DIR", "available", "resolve", "load", "load_path", "metadata"]

AGENT_DIR = Path(__file__).resolve().parent / "agents"


def available() -> list[str]:
    """Names of the shipped agents (``train/agents/NAME.zip``), sorted."""
    if not AGENT_DIR.is_dir():
        return []
    return sorted(p.stem for p in AGENT_DIR.glob("*.zip"))


def resolve(name: str) -> Path:
    """Path of the shipped agent ``name``'s model zip; ``ValueError`` listing the shipped ones."""
    p = AGENT_DIR / f"{name}.zip"
    if not p.is_file() or "/" in name or "\\" in name:
        shipped = available()
        raise ValueError(f"unknown learned agent {name!r}; shipped: {shipped if shipped else 'none'}")
    return p


def metadata(name: str) -> dict[str, Any]:
    """The ``NAME.json`` record of a shipped agent."""
    return read_sidecar(resolve(name))


def load_path(path: str | os.PathLike, name: str | None = None, *, trust_pickle: bool = False) -> Any:
    """A policy (``reset``/``predict``) from a trained model zip and the files beside it.

    Reads the decimation / frame stack / residual / normalisation settings with
    :func:`train.loading.read_sidecar` and the normalisation statistics from
    ``<stem>_vecnormalize.npz``; see :func:`train.loading.load_sb3` for ``trust_pickle``.
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"model file {str(p)!r} does not exist")
    return load_sb3(p, name=name or f"learned:{p.stem}", trust_pickle=trust_pickle)


def load(name: str) -> Any:
    """The shipped agent ``name`` as a policy object (SB3 model + normalisation + residual)."""
    return load_path(resolve(name), name=f"learned:{name}")
