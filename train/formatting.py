"""How the command line prints an estimate: a value at a few significant digits, and a CI half
width that says ``0`` where it is below the value's last printed digit (floating-point noise is
no interval)."""

from __future__ import annotations

import math

__all__ = ["format_value", "format_interval", "below_rounding", "format_half_width"]


def format_value(v: float | None, digits: int = 3) -> str:
    """``v`` at ``digits`` significant digits; ``—`` for a missing or non-finite value."""
    return "—" if v is None or not math.isfinite(v) else f"{v:.{digits}g}"


def format_interval(estimate: tuple[float, float, float] | None, digits: int = 3) -> str:
    """A ``(point, low, high)`` estimate as ``point [low, high]``; ``—`` for none."""
    if estimate is None:
        return "—"
    p, lo, hi = estimate
    return f"{format_value(p, digits)} [{format_value(lo, digits)}, {format_value(hi, digits)}]"


def below_rounding(mean: float, half: float, digits: int = 3) -> bool:
    """Whether a CI half width is smaller than half the last digit ``mean`` prints with at
    ``digits`` significant digits: the episodes agree to the digits shown, and what is left of
    the interval is floating-point noise (a deterministic task's 10 episodes give 1e-19)."""
    if not (math.isfinite(mean) and math.isfinite(half)):
        return False
    if mean == 0.0:
        return half == 0.0
    last_digit = 10.0 ** (math.floor(math.log10(abs(float(f"{mean:.{digits}g}")))) - digits + 1)
    return half < 0.5 * last_digit


def format_half_width(mean: float, half: float, digits: int = 3) -> str:
    """A CI half width as printed beside ``mean``: ``0`` where :func:`below_rounding`, ``—``
    where undefined (n = 1), else ``half`` at ``digits`` significant digits."""
    return "0" if below_rounding(mean, half, digits) else format_value(half, digits)
