"""Registry of shipped learned agents (``learned:NAME`` policies) and a loader for trained runs.

Shipped agents live in ``train/agents/NAME.zip`` with ``NAME.json`` (how it was trained: command,
config, steps, wall time, machine, and how to rebuild the policy: decimation, residual,
normalisation) and optionally ``NAME_vecnormalize.pkl``.

.. warning::
   Loading a model file **runs pickled code** (SB3 zips hold pickled objects; VecNormalize
   statistics are a pickle). This module only loads the files shipped in ``train/agents/`` or
   a path the caller gives explicitly — only load files you trust.

>>> from train import agents
>>> agents.available()                       # doctest: +SKIP
[]
>>> policy = agents.load_path("runs/x/best_model.zip")   # a trained run   # doctest: +SKIP
>>> from train.evaluate import evaluate
>>> evaluate("SeatEnv/TruckSeat-v0", policy, episodes=4, seed=10_000)      # doctest: +SKIP
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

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


def _sidecar(model_path: Path) -> dict[str, Any]:
    """The policy description beside a model: ``<stem>.json`` (shipped / best_model.json) or config.yaml."""
    for cand in (model_path.with_suffix(".json"), model_path.parent / "best_model.json"):
        if cand.is_file():
            return json.loads(cand.read_text(encoding="utf-8"))
    cfg = model_path.parent / "config.yaml"
    if cfg.is_file():
        import yaml

        rec = yaml.safe_load(cfg.read_text(encoding="utf-8")) or {}
        from .training import _policy_meta

        return _policy_meta(rec["algo"], rec["env_id"], rec["config"])
    return {}


def metadata(name: str) -> dict[str, Any]:
    """The ``NAME.json`` record of a shipped agent."""
    return _sidecar(resolve(name))


def load_path(path: str | os.PathLike, name: str | None = None) -> Any:
    """A policy (``reset``/``predict``) from a trained model zip and the files beside it.

    Reads the decimation / frame stack / residual / normalisation settings from ``<stem>.json``,
    ``best_model.json`` or the run's ``config.yaml`` (none: a plain SB3 policy), and the
    VecNormalize statistics from ``<stem>_vecnormalize.pkl``. **Unpickles both files.**
    """
    from .evaluate import load_sb3

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"model file {str(p)!r} does not exist")
    return load_sb3(p, name=name or f"learned:{p.stem}", meta=_sidecar(p))


def load(name: str) -> Any:
    """The shipped agent ``name`` as a policy object (SB3 model + VecNormalize + residual)."""
    return load_path(resolve(name), name=f"learned:{name}")
