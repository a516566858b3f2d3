"""Argument checks shared by the parameter classes, the excitation library and the envs' actions."""

from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np

__all__ = ["check_finite", "action_array", "spool_commands", "lean_action"]


def check_finite(name: str, value: Any) -> float:
    """Return ``value`` as a float; raise ``ValueError`` naming ``name`` if it is not finite.

    Booleans and strings are refused (``True`` is not a mass, ``"0.2"`` not a height): no
    silent coercion.
    """
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def action_array(action: Any, n_envs: int) -> np.ndarray:
    """The numpy value of an action, for the envs' checks (``SeatSimulation.validate_actions``,
    which then checks its shape and finiteness and clips it): a plain real-valued ``np.ndarray``
    as it is, and

    * a torch tensor: its value detached from autograd and on the CPU,
      ``tensor.numpy(force=True)`` (what ``.detach().cpu().numpy()`` gives, as SB3 does) — the
      simulator is not differentiable, so a tensor with ``requires_grad`` steps as its value;
    * a numpy masked array: its data, unless an entry is masked (``ValueError``: a missing
      value, refused like NaN); other ndarray subclasses (``np.matrix``): their base ndarray;
    * anything else (lists, tuples, scalars, jax arrays, objects with ``__array__``):
      ``np.asarray(action)``.

    A value whose numpy value is not real-valued (a string, ``None``, a dict, an object, a
    bool or complex array) or that numpy cannot convert (a ragged list, a torch ``bfloat16``
    tensor, an ``__array__`` that raises, a jax tracer) raises ``TypeError`` naming the action as
    given and the expected shape (``(1,)`` for one env, else ``(n_envs, 1)``), chained to the
    converter's own error if there was one. Shape and finiteness are left to the caller.
    """
    if type(action) is np.ndarray and action.dtype.kind in "iuf":
        return action
    expected = "(1,)" if n_envs == 1 else f"({n_envs}, 1)"
    if isinstance(action, np.ma.MaskedArray) and np.ma.getmaskarray(action).any():
        masked = np.flatnonzero(np.ma.getmaskarray(action)).tolist()
        raise ValueError(f"action must not have masked (missing) entries; got a {type(action).__name__} of shape "
                         f"{np.shape(action)} masked at flat index {masked} (the state is unchanged)")
    try:
        torch = sys.modules.get("torch")  # a torch tensor exists only once torch is imported
        if torch is not None and isinstance(action, torch.Tensor):
            a = action.numpy(force=True)
        else:
            a = np.asarray(action)  # an ndarray subclass: its base ndarray (a masked array: its data)
    except Exception as exc:  # the array-like's own conversion error (numpy's, torch's, jax's, __array__'s)
        raise TypeError(_not_real(action, expected, getattr(action, "dtype", None),
                                  f"; not convertible to a numpy array: {type(exc).__name__}: {exc}")) from exc
    if a.dtype.kind not in "iuf":  # refused here to name the action as given, not its numpy value
        raise TypeError(_not_real(action, expected, a.dtype))
    return a


def spool_commands(action: Any, n_envs: int) -> tuple[np.ndarray, np.ndarray]:
    """The actions of ``n_envs`` envs as finite commands clipped to [-1, 1] (a new float64 array
    of ``n_envs``: the caller's is never written) and which of them were clipped.

    The action is read by :func:`action_array` (a ``TypeError`` naming a non-numeric one); its
    shape must be ``(n_envs, 1)`` or ``(n_envs,)``, and a wrong shape, a masked entry or a
    non-finite value raises ``ValueError`` naming it and the expected shape (the state unchanged).
    """
    expected = "(1,)" if n_envs == 1 else f"({n_envs}, 1)"
    a = action_array(action, n_envs).astype(np.float64, copy=False)
    if a.shape not in ((n_envs, 1), (n_envs,)):
        raise ValueError(f"action must have shape {expected}, got {np.shape(action)}")
    a = a.reshape(n_envs)
    applied = np.minimum(np.maximum(a, -1.0), 1.0)
    clipped = applied != a  # NaN included (NaN != NaN); it is refused below
    if np.count_nonzero(clipped) and not np.isfinite(a).all():  # count_nonzero: cheaper than .any()
        bad = np.flatnonzero(~np.isfinite(a))
        raise ValueError(f"action must be finite; got {a[bad].tolist()} in env(s) {bad.tolist()} "
                         "(the state is unchanged)")
    return applied, clipped


def _not_real(action: Any, expected: str, dtype: Any, why: str = "") -> str:
    """The message of the ``TypeError`` of an action that is not a real-valued array."""
    return (f"action must be a real-valued array of shape {expected}, got {action!r:.200} "
            f"({type(action).__name__}{'' if dtype is None else ', dtype ' + str(dtype)}{why})")


def lean_action(action: Any) -> tuple[float, bool] | None:
    """A single env's action checked without a numpy call (its step's lean path):
    ``(value, clipped)`` for a ``(1,)`` float ``np.ndarray`` holding a finite value, clipped to
    [-1, 1]; ``None`` for anything else (NaN and infinities included), which the env's full
    check then converts, or refuses naming it."""
    if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
        v = action.item()
        if -1.0 <= v <= 1.0:  # NaN fails both comparisons
            return v, False
        if math.isfinite(v):
            return (1.0 if v > 0.0 else -1.0), True
    return None
