"""The ``--set KEY=VALUE`` grammar shared by ``seat-env evaluate``, ``compare`` and ``train``.

``KEY`` is a name or a dotted path (``reward_weights.chattering``, ``eval.freq``); ``VALUE`` is
one YAML scalar or flow collection, read with ``yaml.safe_load``: ``true`` / ``false`` /
``True`` / ``no`` / ``off`` are booleans, ``100`` an int, ``0.5`` and ``1e3`` floats (YAML 1.2
reading of exponents without a dot), ``null`` None, ``[64, 64]`` a list, ``{speed: 5}`` a
mapping, anything else a string. An empty VALUE is the empty string. Types are not checked
here: the option that receives the value refuses what its type does not accept
(``TaskConfig`` for env kwargs, ``train.training``'s checks for a training config).

>>> parse_set(["randomize=no", "seat_mass=1e2", "reward_weights.chattering=20"])
{'randomize': False, 'seat_mass': 100.0, 'reward_weights': {'chattering': 20}}
"""

from __future__ import annotations

import copy
import re
from typing import Any, Mapping, Sequence

__all__ = ["parse_value", "parse_overrides", "apply_overrides", "lookup", "parse_set"]

_EXPONENT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


def parse_value(raw: str) -> Any:
    """One ``--set`` VALUE (see the module docstring)."""
    import yaml

    if not raw.strip():
        return ""
    if _EXPONENT.fullmatch(raw.strip()):
        return float(raw)
    try:
        return yaml.safe_load(raw)
    except yaml.YAMLError:
        return raw


def parse_overrides(items: Sequence[str] | Mapping[str, Any] | None) -> dict[str, Any]:
    """``["a.b=1", "c=[64, 64]"]`` → ``{"a.b": 1, "c": [64, 64]}``; a mapping is returned as is."""
    if items is None:
        return {}
    if isinstance(items, Mapping):
        return dict(items)
    out: dict[str, Any] = {}
    for item in items:
        if not isinstance(item, str) or "=" not in item:
            raise ValueError(f"--set expects key=value, got {item!r}")
        key, raw = item.split("=", 1)
        key = key.strip()
        if not key or any(not part for part in key.split(".")):
            raise ValueError(f"--set expects key=value with a (dotted) key, got {item!r}")
        out[key] = parse_value(raw)
    return out


def apply_overrides(config: Mapping[str, Any], overrides: Sequence[str] | Mapping[str, Any] | None) -> dict[str, Any]:
    """A copy of ``config`` with the dotted-key overrides set (intermediate mappings created)."""
    out = copy.deepcopy(dict(config))
    for key, val in parse_overrides(overrides).items():
        node = out
        parts = key.split(".")
        for p in parts[:-1]:
            if not isinstance(node.get(p), dict):
                if node.get(p) is not None:
                    raise ValueError(f"--set {key}: {p!r} is not a mapping (it is {node[p]!r})")
                node[p] = {}
            node = node[p]
        node[parts[-1]] = val
    return out


def lookup(config: Mapping[str, Any], key: str, default: Any = None) -> Any:
    """The value at dotted ``key`` of a nested ``config`` (``"algo_kwargs.gamma"``), or ``default``
    where a part of the path is missing or not a mapping."""
    node: Any = config
    for part in key.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return default
        node = node[part]
    return node


def parse_set(items: Sequence[str] | None) -> dict[str, Any]:
    """``--set`` items as a nested mapping (dotted keys become nested dicts)."""
    return apply_overrides({}, items)
