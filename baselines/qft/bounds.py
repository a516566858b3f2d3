"""QFT design bounds on the nominal minimum-phase loop ``L_m0 = P_m0 G`` (chapter section 2.1).

Derivation of the chapter's eq. (7)–(8) (checked numerically in ``tests/test_qft_bounds.py``).
With ``P_0 = P_m0 P_a0`` and ``L_m0 = P_m0 G`` the loop of the plant ``P(λ)`` is
``L = P G = L_m0 / r`` where ``r = p e^{iθ} = P_0 / (P P_a0)`` (the chapter's definition after
eq. (7)); ``|P_a0(iω)| = 1`` gives ``|r| = |P_0 / P|``. Then ``S = r / (r + L_m0)``,
``T = L_m0 / (r + L_m0)`` and

    η = W₁|S| + W₂|T| ≤ 1  ⇔  |r + L_m0| − W₂|L_m0| ≥ W₁|r|          (eq. (7))

Both sides of ``|r + L_m0| ≥ W₁ p + W₂ q`` are non-negative, so squaring is an equivalence; with
``L_m0 = q e^{iφ}``, ``|r + L_m0|² = p² + q² + 2pq cos(θ − φ)`` and

    f(q) = (1 − W₂²) q² + 2p (cos(θ − φ) − W₁W₂) q + (1 − W₁²) p² ≥ 0   (eq. (8), as printed).

At each ``ω`` and phase ``φ`` the allowed set of ``q ≥ 0`` is solved per plant as this quadratic
inequality and intersected over the parameter sample. For ``W₂ < 1`` (``1 − W₂² > 0``) the forbidden
set lies between the roots, for ``W₂ > 1`` the allowed set does (chapter eq. (9) and after).

The classical QFT specifications are special cases or siblings (Horowitz, *Quantitative Feedback
Design Theory*, 1993; Houpis, Rasmussen & Garcia-Sanz, *Quantitative Feedback Theory*, 2nd ed.,
2006, ch. 3): robust stability margin ``|T| ≤ μ`` is eq. (8) with ``W₁ = 0, W₂ = 1/μ``; the
sensitivity bound ``|S| ≤ μ_S`` is ``W₁ = 1/μ_S, W₂ = 0``; robust tracking
``max_λ 20log|T| − min_λ 20log|T| ≤ δ(ω)`` dB is computed on a magnitude grid.

Phases are in degrees on ``[−360°, 0°]`` (the chapter's ``[−2π, 0]``), magnitudes in dB
(``20 log10 q``, chapter eq. (10)), frequencies in rad/s.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import control
import numpy as np

from .plant import UncertainPlant, freqresp

__all__ = [
    "Bound",
    "weight_magnitude",
    "quadratic_allowed_set",
    "eta_bounds",
    "stability_bounds",
    "sensitivity_bounds",
    "tracking_bounds",
    "intersect_bounds",
    "DEFAULT_PHASES_DEG",
]

DEFAULT_PHASES_DEG = np.arange(-360.0, 0.0 + 1e-9, 5.0)

Weight = "control.TransferFunction | float | Callable[[np.ndarray], np.ndarray] | None"
Interval = tuple[float, float]


def weight_magnitude(w, omega: np.ndarray | float) -> np.ndarray:
    """``|W(iω)|`` for a transfer function, a constant, a callable of ``ω`` (rad/s), or ``None`` (→ 0)."""
    omega = np.asarray(omega, float)
    if w is None:
        return np.zeros_like(omega)
    if isinstance(w, control.TransferFunction):
        return np.abs(freqresp(w, omega))
    if callable(w):
        return np.abs(np.asarray(w(omega), float)) * np.ones_like(omega)
    if np.isscalar(w):
        return np.abs(float(w)) * np.ones_like(omega)
    raise ValueError(f"weight: expected a TransferFunction, number, callable or None, got {type(w).__name__}")


def quadratic_allowed_set(a: float, b: float, c: float) -> list[Interval]:
    """Solve ``a q² + 2 b q + c ≥ 0`` for ``q ∈ [0, ∞)``; returns closed intervals (``hi`` may be ``inf``)."""
    inf = np.inf
    scale = max(abs(a), abs(b), abs(c), 1e-300)
    if abs(a) <= 1e-12 * scale:
        if abs(b) <= 1e-300:
            return [(0.0, inf)] if c >= 0 else []
        q0 = -c / (2 * b)
        if b > 0:
            return [(max(q0, 0.0), inf)]
        return [(0.0, q0)] if q0 >= 0 else []
    disc = b * b - a * c
    if disc <= 0:
        return [(0.0, inf)] if a > 0 else []
    sq = np.sqrt(disc)
    r1, r2 = sorted(((-b - sq) / a, (-b + sq) / a))
    if a > 0:  # allowed outside (r1, r2)
        out = []
        if r1 >= 0:
            out.append((0.0, r1))
        out.append((max(r2, 0.0), inf))
        return out
    if r2 < 0:  # a < 0: allowed on [r1, r2]
        return []
    return [(max(r1, 0.0), r2)]


def _intersect(a: list[Interval], b: list[Interval]) -> list[Interval]:
    out = []
    for lo1, hi1 in a:
        for lo2, hi2 in b:
            lo, hi = max(lo1, lo2), min(hi1, hi2)
            if lo <= hi:
                out.append((lo, hi))
    out.sort()
    return out


@dataclass
class Bound:
    """The allowed region of ``L_m0(iω) = q e^{iφ}`` at one frequency.

    Attributes
    ----------
    omega: frequency in rad/s.
    phases_deg: the phase grid ``φ`` in degrees.
    intervals: for each phase, the allowed magnitudes as a list of ``(q_lo, q_hi)`` (linear, ``q_hi`` may be
        ``inf``); the complement in ``[0, ∞)`` is forbidden.
    kind: a label (``"eta"``, ``"stability"``, ``"sensitivity"``, ``"tracking"``, or ``"a & b"``).
    margin_fn: exact pointwise test: ``margin_fn(L_m0) ≥ 0`` iff ``L_m0`` is allowed (for the ``eta``
        kinds it is ``1 − max_λ η``).
    """

    omega: float
    phases_deg: np.ndarray
    intervals: list[list[Interval]]
    kind: str
    margin_fn: Callable[[complex], float] = field(repr=False)

    def margin(self, l_m0: complex) -> float:
        """Exact margin of a loop value; ``≥ 0`` means allowed."""
        return float(self.margin_fn(complex(l_m0)))

    def contains(self, l_m0: complex) -> bool:
        """Whether ``L_m0(iω) = l_m0`` satisfies the specification for every plant of the sample."""
        return self.margin(l_m0) >= 0.0

    def allowed_db(self, i: int) -> list[tuple[float, float]]:
        """Allowed intervals at phase index ``i`` in dB."""
        with np.errstate(divide="ignore"):
            return [(20 * np.log10(lo) if lo > 0 else -np.inf, 20 * np.log10(hi)) for lo, hi in self.intervals[i]]

    def grid_contains(self, phase_deg: float, mag_db: float) -> bool:
        """Containment read off the stored interval table at the nearest phase grid point."""
        ph = np.mod(phase_deg, 360.0) - 360.0 if not (-360.0 <= phase_deg <= 0.0) else phase_deg
        i = int(np.argmin(np.abs(self.phases_deg - ph)))
        q = 10 ** (mag_db / 20)
        return any(lo <= q <= hi for lo, hi in self.intervals[i])

    def boundary_db(self) -> np.ndarray:
        """Finite interval end points, array ``(n_phase, k)`` in dB (NaN padded), sorted per phase; for plotting."""
        rows = []
        for i in range(len(self.phases_deg)):
            pts = sorted(x for iv in self.allowed_db(i) for x in iv if np.isfinite(x))
            rows.append(pts)
        k = max((len(r) for r in rows), default=0)
        out = np.full((len(rows), k), np.nan)
        for i, r in enumerate(rows):
            out[i, : len(r)] = r
        return out


def _sample(plant: UncertainPlant, n_grid, n_edge: int, params) -> list[dict[str, float]]:
    if params is None:
        params = plant.box.grid(n_grid) + (plant.box.edges(n_edge) if n_edge >= 2 else [])
    params = [dict(p) for p in params]
    if not params:
        raise ValueError("params: empty parameter sample")
    return params


def _check_omegas(omegas) -> np.ndarray:
    omegas = np.atleast_1d(np.asarray(omegas, float))
    if omegas.size == 0 or np.any(omegas <= 0) or not np.all(np.isfinite(omegas)):
        raise ValueError("omegas: need finite positive frequencies in rad/s")
    return omegas


def _r_values(plant: UncertainPlant, omegas: np.ndarray, params) -> np.ndarray:
    """``r = p e^{iθ} = P_0/(P P_a0)`` for every sampled plant and frequency, shape ``(n_params, n_omega)``."""
    _, pa0 = plant.nominal_split()
    p0 = freqresp(plant.p0, omegas)
    return p0[None, :] / (plant.response(omegas, params) * freqresp(pa0, omegas)[None, :])


def eta_bounds(
    plant: UncertainPlant,
    omegas: Sequence[float] | np.ndarray,
    w1=None,
    w2="plant",
    phases_deg: np.ndarray | None = None,
    n_grid: int | Mapping[str, int] = 5,
    n_edge: int = 0,
    params: Sequence[Mapping[str, float]] | None = None,
    kind: str = "eta",
) -> list[Bound]:
    """Bounds of the combined specification ``W₁|S| + W₂|T| ≤ 1`` (chapter eq. (4), (7)–(9)).

    ``w1``, ``w2``: weights (transfer functions, constants, callables of ``ω`` or ``None`` = 0);
    ``w2="plant"`` uses the family's unstructured-uncertainty weight ``plant.w2``. Returns one
    :class:`Bound` per frequency; the allowed set at each phase is the intersection over the parameter
    sample of the solution sets of the quadratic inequality eq. (8).
    """
    omegas = _check_omegas(omegas)
    if isinstance(w2, str):
        if w2 != "plant":
            raise ValueError(f"w2: unknown option {w2!r}")
        w2 = plant.w2
    phases = DEFAULT_PHASES_DEG if phases_deg is None else np.asarray(phases_deg, float)
    if phases.size == 0:
        raise ValueError("phases_deg: empty phase grid")
    params = _sample(plant, n_grid, n_edge, params)
    r = _r_values(plant, omegas, params)
    W1 = weight_magnitude(w1, omegas)
    W2 = weight_magnitude(w2, omegas)
    out = []
    for k, w in enumerate(omegas):
        p, th = np.abs(r[:, k]), np.angle(r[:, k])
        a = 1.0 - W2[k] ** 2
        ivs = []
        for phi in np.radians(phases):
            allowed: list[Interval] = [(0.0, np.inf)]
            bb = p * (np.cos(th - phi) - W1[k] * W2[k])
            cc = (1.0 - W1[k] ** 2) * p**2
            for j in range(len(p)):
                allowed = _intersect(allowed, quadratic_allowed_set(a, bb[j], cc[j]))
                if not allowed:
                    break
            ivs.append(allowed)

        def margin_fn(l, rk=r[:, k], w1k=W1[k], w2k=W2[k]):
            return 1.0 - float(np.max((w1k * np.abs(rk) + w2k * abs(l)) / np.maximum(np.abs(rk + l), 1e-300)))

        out.append(Bound(float(w), phases.copy(), ivs, kind, margin_fn))
    return out


def stability_bounds(plant: UncertainPlant, omegas, mu: float = 1.2, **kw) -> list[Bound]:
    """Robust-stability (margin) bounds ``|T(λ, iω)| ≤ μ`` — eq. (8) with ``W₁ = 0``, ``W₂ = 1/μ``.

    ``μ = 1.2`` (1.58 dB) corresponds to a phase margin ≥ 49.2° and gain margin ≥ 5.3 dB
    (standard QFT relations, e.g. Houpis et al. 2006: ``PM = 180° − 2 arccos(1/(2μ))``, ``GM = 20 log10(1 + 1/μ)``).
    """
    if not mu > 0:
        raise ValueError(f"mu: must be positive, got {mu}")
    return eta_bounds(plant, omegas, w1=None, w2=1.0 / mu, kind="stability", **kw)


def sensitivity_bounds(plant: UncertainPlant, omegas, mu_s=2.0, **kw) -> list[Bound]:
    """Sensitivity bounds ``|S(λ, iω)| ≤ μ_S(ω)`` — eq. (8) with ``W₁ = 1/μ_S``, ``W₂ = 0``.

    ``mu_s`` may be a constant, a callable of ``ω`` or a transfer function (its magnitude is used).
    """
    mags = weight_magnitude(mu_s, _check_omegas(omegas))
    if np.any(mags <= 0):
        raise ValueError("mu_s: must be positive")
    out = []
    for w, m in zip(np.atleast_1d(omegas), mags):
        out += eta_bounds(plant, [w], w1=1.0 / m, w2=None, kind="sensitivity", **kw)
    return out


def tracking_bounds(
    plant: UncertainPlant,
    omegas,
    delta_db,
    phases_deg: np.ndarray | None = None,
    mag_grid_db: np.ndarray | None = None,
    n_grid: int | Mapping[str, int] = 5,
    n_edge: int = 0,
    params=None,
) -> list[Bound]:
    """Robust tracking bounds: ``max_λ 20log10|T| − min_λ 20log10|T| ≤ δ(ω)`` dB (Horowitz 1993).

    ``delta_db``: the allowed spread ``δ(ω) = B_U − B_L`` of the closed-loop tracking specification in dB
    (a constant, a sequence matching ``omegas`` or a callable of ``ω``). The pre-filter then places the
    response between the tracking models. The allowed magnitude set is resolved on ``mag_grid_db``
    (default −60…100 dB in 0.25 dB steps); the pointwise test ``Bound.contains`` is exact.
    """
    omegas = _check_omegas(omegas)
    if callable(delta_db):
        deltas = np.asarray(delta_db(omegas), float) * np.ones_like(omegas)
    else:
        deltas = np.broadcast_to(np.asarray(delta_db, float), omegas.shape).copy()
    if np.any(deltas <= 0):
        raise ValueError("delta_db: the tracking tolerance must be positive")
    phases = DEFAULT_PHASES_DEG if phases_deg is None else np.asarray(phases_deg, float)
    mags = np.arange(-60.0, 100.0 + 1e-9, 0.25) if mag_grid_db is None else np.asarray(mag_grid_db, float)
    params = _sample(plant, n_grid, n_edge, params)
    r = _r_values(plant, omegas, params)
    q = 10 ** (mags / 20)
    step = np.diff(mags).min() / 2 if mags.size > 1 else 0.0
    out = []
    for k, w in enumerate(omegas):
        rk = r[:, k]
        ivs = []
        for phi in np.radians(phases):
            L = q[None, :] * np.exp(1j * phi)
            tdb = 20 * np.log10(q[None, :] / np.abs(rk[:, None] + L))
            ok = (tdb.max(0) - tdb.min(0)) <= deltas[k]
            ivs.append(_runs(ok, mags, step))

        def margin_fn(l, rk=rk, d=deltas[k]):
            t = 20 * np.log10(np.abs(l) / np.abs(rk + l))
            return float(d - (t.max() - t.min()))

        out.append(Bound(float(w), phases.copy(), ivs, "tracking", margin_fn))
    return out


def _runs(ok: np.ndarray, mags: np.ndarray, step: float) -> list[Interval]:
    """Convert a boolean mask on a dB grid into linear-magnitude intervals (open ends at the grid limits)."""
    out = []
    i, n = 0, len(ok)
    while i < n:
        if ok[i]:
            j = i
            while j + 1 < n and ok[j + 1]:
                j += 1
            lo = 0.0 if i == 0 else 10 ** ((mags[i] - step) / 20)
            hi = np.inf if j == n - 1 else 10 ** ((mags[j] + step) / 20)
            out.append((lo, hi))
            i = j + 1
        else:
            i += 1
    return out


def intersect_bounds(*bound_lists: Sequence[Bound]) -> list[Bound]:
    """Intersection of several specifications' bounds, frequency by frequency.

    All lists must share frequencies and phase grids. The margin of the result is the minimum of the
    margins (only its sign is meaningful across kinds).
    """
    if not bound_lists:
        raise ValueError("bound_lists: nothing to intersect")
    n = len(bound_lists[0])
    if any(len(b) != n for b in bound_lists):
        raise ValueError("bound_lists: all lists must have the same frequencies")
    out = []
    for k in range(n):
        group = [b[k] for b in bound_lists]
        w, ph = group[0].omega, group[0].phases_deg
        for b in group[1:]:
            if not np.isclose(b.omega, w) or b.phases_deg.shape != ph.shape or not np.allclose(b.phases_deg, ph):
                raise ValueError("bound_lists: frequencies or phase grids differ")
        ivs = []
        for i in range(len(ph)):
            cur: list[Interval] = [(0.0, np.inf)]
            for b in group:
                cur = _intersect(cur, b.intervals[i])
            ivs.append(cur)
        fns = [b.margin_fn for b in group]
        out.append(Bound(w, ph.copy(), ivs, " & ".join(b.kind for b in group), lambda l, fns=fns: min(f(l) for f in fns)))
    return out
