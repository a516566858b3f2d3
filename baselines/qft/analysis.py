"""Robust analysis of a QFT controller over a plant family (chapter section 2.1, eqs. (1), (3)–(4)).

* ``η(ω, λ, G) = W₁(ω)|S(λ, iω)| + W₂(ω)|T(λ, iω)|`` with ``S = 1/(1 + PG)``, ``T = PG/(1 + PG)``
  (chapter, the display after eq. (2)), and its worst case ``η̄(ω, G) = max_λ η`` (eq. (4)).
* Robust stability: closed-loop characteristic polynomial ``den_P den_G + num_P num_G`` of every
  sampled plant (grid and box edges) must be Hurwitz. With ``η̄ ≤ 1`` this also covers the
  unstructured part ``|Δ| < W₂`` (``W₂|T| < 1``, small-gain theorem).
* Information content ``I_c = ∫_0^{ω_G} log|G(iω)| dω`` (eq. (1)). The chapter fixes neither the base
  of ``log`` nor ``ω_G`` ("the gain crossover frequency or effective bandwidth"); :func:`ic_readings`
  tabulates the readings.

Frequencies in rad/s.
"""
from __future__ import annotations

from dataclasses import dataclass, asdict
from typing import Mapping, Sequence

import control
import numpy as np
from scipy import integrate, optimize

from .bounds import weight_magnitude
from .plant import UncertainPlant, _numden, as_tf, freqresp

__all__ = [
    "DEFAULT_OMEGA",
    "WorstCase",
    "StabilityReport",
    "eta_values",
    "worst_case_eta",
    "closed_loop_poles",
    "robust_stability",
    "loop_margins",
    "information_content",
    "information_content_band",
    "crossover_frequencies",
    "closed_loop_bandwidth",
    "ic_readings",
]

#: Default analysis grid: 1e-3 … 1e3 rad/s, 2001 log-spaced points (W₁ ~ 1/s is unbounded at 0,
#: W₂ grows without bound at high frequency, so the check is necessarily over a finite range).
DEFAULT_OMEGA = np.logspace(-3, 3, 2001)

_LOG = {"e": np.log, "10": np.log10, "2": np.log2, "dB": lambda x: 20.0 * np.log10(x)}


def _resolve_w2(plant: UncertainPlant, w2):
    if isinstance(w2, str):
        if w2 != "plant":
            raise ValueError(f"w2: unknown option {w2!r}")
        return plant.w2
    return w2


def eta_values(
    plant: UncertainPlant,
    G: control.TransferFunction,
    omega: np.ndarray,
    params: Sequence[Mapping[str, float]],
    w1=None,
    w2="plant",
) -> np.ndarray:
    """``η(ω_k, λ_j, G)`` for every sampled plant ``j`` and frequency ``k``; shape ``(n_params, n_omega)``."""
    omega = np.atleast_1d(np.asarray(omega, float))
    L = plant.response(omega, params) * freqresp(G, omega)[None, :]
    W1 = weight_magnitude(w1, omega)
    W2 = weight_magnitude(_resolve_w2(plant, w2), omega)
    den = np.abs(1.0 + L)
    with np.errstate(divide="ignore", invalid="ignore"):
        return (W1[None, :] + W2[None, :] * np.abs(L)) / den


@dataclass
class WorstCase:
    """Worst case ``η̄(ω) = max_λ η`` (chapter eq. (4)).

    ``omega`` (rad/s) and ``eta_bar`` are on the analysis grid; ``eta_max``, ``omega_at_max`` and
    ``params_at_max`` are after local refinement (when enabled); ``meets_spec`` is ``eta_max ≤ 1``
    (over the family and the frequency range ``omega``).
    """

    omega: np.ndarray
    eta_bar: np.ndarray
    argmax_params: list[dict[str, float]]
    eta_max: float
    omega_at_max: float
    params_at_max: dict[str, float]
    meets_spec: bool
    refined: bool
    n_plants: int
    violation_band: tuple[float, float] | None

    def summary(self) -> dict:
        """JSON-friendly summary (no arrays)."""
        return {
            "eta_max": float(self.eta_max),
            "omega_at_eta_max": float(self.omega_at_max),
            "params_at_eta_max": {k: float(v) for k, v in self.params_at_max.items()},
            "meets_spec": bool(self.meets_spec),
            "eta_bar_grid_max": float(np.max(self.eta_bar)),
            "violation_band_rad_s": None if self.violation_band is None else [float(x) for x in self.violation_band],
            "omega_range_rad_s": [float(self.omega[0]), float(self.omega[-1])],
            "n_omega": int(self.omega.size),
            "n_plants": int(self.n_plants),
            "refined": bool(self.refined),
        }


def worst_case_eta(
    plant: UncertainPlant,
    G: control.TransferFunction,
    w1=None,
    w2="plant",
    omega: np.ndarray | None = None,
    n_grid: int | Mapping[str, int] = 5,
    n_edge: int = 5,
    refine: bool = True,
    n_peaks: int = 3,
) -> WorstCase:
    """Worst case ``η̄(ω, G)`` over the family (chapter eq. (4)).

    The family is sampled on the tensor grid (``n_grid`` per axis) plus ``n_edge`` points on every box
    edge. With ``refine``, at the ``n_peaks`` highest local maxima of ``η̄`` on the frequency grid, ``η`` is
    maximised locally over ``(λ, log ω)`` with bounded L-BFGS-B (``scipy.optimize.minimize``) from the worst
    grid point, λ kept in the box and ``ω`` between the neighbouring grid frequencies.
    """
    omega = DEFAULT_OMEGA if omega is None else np.atleast_1d(np.asarray(omega, float))
    if omega.size == 0 or np.any(omega <= 0):
        raise ValueError("omega: need positive frequencies in rad/s")
    G = as_tf(G)
    params = plant.box.grid(n_grid) + (plant.box.edges(n_edge) if n_edge >= 2 else [])
    eta = eta_values(plant, G, omega, params, w1, w2)
    jmax = np.nanargmax(eta, axis=0)
    eta_bar = eta[jmax, np.arange(omega.size)]
    kbest = int(np.nanargmax(eta_bar))
    best = (float(eta_bar[kbest]), float(omega[kbest]), dict(params[jmax[kbest]]))
    w2r = _resolve_w2(plant, w2)
    if refine:
        # local maxima of eta_bar on the grid, highest first
        peaks = [k for k in range(omega.size) if (k == 0 or eta_bar[k] >= eta_bar[k - 1]) and (k == omega.size - 1 or eta_bar[k] >= eta_bar[k + 1])]
        peaks = sorted(peaks, key=lambda k: -eta_bar[k])[: max(1, n_peaks)]
        box = plant.box
        for k in peaks:
            lo_w = np.log(omega[max(k - 1, 0)])
            hi_w = np.log(omega[min(k + 1, omega.size - 1)])

            def neg_eta(x):
                p = box.from_unit(x[:-1])
                w = np.exp(x[-1])
                L = freqresp(plant.plant(p), w) * freqresp(G, w)
                val = (weight_magnitude(w1, w) + weight_magnitude(w2r, w) * abs(L)) / abs(1 + L)
                return -float(val) if np.isfinite(val) else 0.0

            x0 = np.concatenate([box.to_unit(params[jmax[k]]), [np.log(omega[k])]])
            bnds = [(0.0, 1.0)] * len(box.names) + [(min(lo_w, hi_w), max(lo_w, hi_w))]
            try:
                res = optimize.minimize(neg_eta, x0, method="L-BFGS-B", bounds=bnds, options={"maxiter": 60})
                if -res.fun > best[0]:
                    best = (float(-res.fun), float(np.exp(res.x[-1])), box.from_unit(res.x[:-1]))
            except (ValueError, FloatingPointError):  # pragma: no cover - keep the grid value
                pass
    bad = np.nonzero(eta_bar > 1.0)[0]
    band = None if bad.size == 0 else (float(omega[bad[0]]), float(omega[bad[-1]]))
    return WorstCase(
        omega=omega,
        eta_bar=eta_bar,
        argmax_params=[dict(params[j]) for j in jmax],
        eta_max=best[0],
        omega_at_max=best[1],
        params_at_max=best[2],
        meets_spec=bool(best[0] <= 1.0),
        refined=refine,
        n_plants=len(params),
        violation_band=band,
    )


def closed_loop_poles(P: control.TransferFunction, G: control.TransferFunction) -> np.ndarray:
    """Roots of the unity-feedback characteristic polynomial ``den_P den_G + num_P num_G``."""
    nP, dP = _numden(P)
    nG, dG = _numden(G)
    return np.roots(np.polyadd(np.polymul(dP, dG), np.polymul(nP, nG)))


@dataclass
class StabilityReport:
    """Robust closed-loop stability over a sample of the family.

    ``robustly_stable``: every sampled closed loop is Hurwitz (``max Re(pole) < -tol``);
    ``max_real_part`` (1/s) and ``worst_params`` locate the least stable sampled plant.
    This is a sampled check (grid + box edges), not a proof: the coefficients of the chapter's
    family are multilinear in ``λ``, so the edge theorem (Bartlett, Hollot & Huang 1988) does not apply.
    """

    robustly_stable: bool
    max_real_part: float
    worst_params: dict[str, float]
    n_checked: int

    def summary(self) -> dict:
        return asdict(self)


def robust_stability(
    plant: UncertainPlant,
    G: control.TransferFunction,
    n_grid: int | Mapping[str, int] = 5,
    n_edge: int = 9,
    tol: float = 1e-9,
) -> StabilityReport:
    """Closed-loop poles of every grid plant and of ``n_edge`` points on each box edge."""
    params = plant.box.grid(n_grid) + (plant.box.edges(n_edge) if n_edge >= 2 else [])
    worst, wp = -np.inf, params[0]
    for p in params:
        poles = closed_loop_poles(plant.plant(p), G)
        m = float(np.max(poles.real)) if poles.size else -np.inf
        if m > worst:
            worst, wp = m, dict(p)
    return StabilityReport(bool(worst < -tol), worst, wp, len(params))


def loop_margins(plant: UncertainPlant, G: control.TransferFunction, n_grid: int | Mapping[str, int] = 3) -> dict:
    """Gain margin (dB), phase margin (deg) and crossovers (rad/s) of the nominal loop ``P_0 G`` and the
    worst (smallest) margins over the grid (``control.stability_margins``)."""

    def one(P):
        gm, pm, _sm, wcg, wcp, _wms = control.stability_margins(P * G)  # wcg: phase crossover, wcp: gain crossover
        gm_db = float(20 * np.log10(gm)) if np.isfinite(gm) and gm > 0 else float("inf")
        return gm_db, float(pm), float(wcg), float(wcp)

    gm0, pm0, wcg0, wcp0 = one(plant.p0)
    gms, pms = [], []
    for p in plant.box.grid(n_grid):
        gm, pm, _, _ = one(plant.plant(p))
        gms.append(gm)
        pms.append(pm)
    return {
        "nominal_gain_margin_db": gm0,
        "nominal_phase_margin_deg": pm0,
        "nominal_phase_crossover_rad_s": wcg0,
        "nominal_gain_crossover_rad_s": wcp0,
        "worst_gain_margin_db": float(np.min(gms)),
        "worst_phase_margin_deg": float(np.nanmin(pms)),
    }


def information_content(G: control.TransferFunction, omega_g: float, base: str = "e") -> float:
    """``I_c = ∫_0^{ω_G} log|G(iω)| dω`` (chapter eq. (1)); ``base`` ∈ {``"e"``, ``"10"``, ``"2"``, ``"dB"``}
    (``"dB"`` integrates ``20 log10|G|``). Units: (log units)·rad/s. Computed with ``scipy.integrate.quad``."""
    if base not in _LOG:
        raise ValueError(f"base: expected one of {sorted(_LOG)}, got {base!r}")
    if not (np.isfinite(omega_g) and omega_g >= 0):
        raise ValueError(f"omega_g: must be a finite non-negative frequency, got {omega_g}")
    if omega_g == 0:
        return 0.0
    f = _LOG[base]
    G = as_tf(G)
    val, _ = integrate.quad(lambda w: float(f(abs(freqresp(G, w)))), 0.0, float(omega_g), limit=400)
    return float(val)


def information_content_band(G: control.TransferFunction, base: str = "dB", omega_max: float = 1e4) -> float:
    """``I_c`` read as ``∫ log|G(iω)| dω`` over the band where ``|G(iω)| > 1`` (between gain crossovers of ``G``).

    Equivalently ``∫_0^{ω_G} max(0, log|G|) dω`` with ``ω_G`` the last gain crossover of ``G``; it is 0 when
    ``|G(iω)| ≤ 1`` at every frequency (no gain crossover). With ``base="dB"`` this is the reading of
    chapter eq. (1) that reproduces the printed ``I_c = 206`` (for ``G``) and ``I_c = 0`` (for ``Ḡ``); see
    docs/qft.md. Crossovers are searched on ``[1e-4, omega_max]`` rad/s (plus ``ω → 0``).
    """
    if base not in _LOG:
        raise ValueError(f"base: expected one of {sorted(_LOG)}, got {base!r}")
    G = as_tf(G)
    grid = np.logspace(-4, np.log10(omega_max), 4001)
    cx = crossover_frequencies(G, grid)
    edges = [0.0] + cx + [float(omega_max)]
    f = _LOG[base]
    total = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        mid = np.sqrt(max(a, 1e-6) * b) if a > 0 else b / 2
        if abs(freqresp(G, mid)) > 1.0:
            total += integrate.quad(lambda w: float(f(abs(freqresp(G, w)))), a, b, limit=400)[0]
    return float(total)


def crossover_frequencies(L: control.TransferFunction, omega: np.ndarray | None = None, level: float = 1.0) -> list[float]:
    """All frequencies (rad/s) in the grid range where ``|L(iω)|`` crosses ``level``, refined with ``brentq``."""
    omega = np.logspace(-4, 4, 4001) if omega is None else np.asarray(omega, float)
    L = as_tf(L)
    g = np.log(np.abs(freqresp(L, omega))) - np.log(level)
    out = []
    for k in np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)[0]:
        h = lambda lw: float(np.log(abs(freqresp(L, np.exp(lw)))) - np.log(level))
        out.append(float(np.exp(optimize.brentq(h, np.log(omega[k]), np.log(omega[k + 1])))))
    return out


def closed_loop_bandwidth(L: control.TransferFunction, omega: np.ndarray | None = None) -> float | None:
    """First frequency (rad/s) where ``|T| = |L/(1+L)|`` falls below ``|T(0)|/√2`` (−3 dB); ``T(0)`` taken at the
    grid's lowest frequency. ``None`` if it never does within the grid."""
    omega = np.logspace(-4, 4, 4001) if omega is None else np.asarray(omega, float)
    L = as_tf(L)

    def tmag(w):
        l = freqresp(L, w)
        return np.abs(l / (1 + l))

    t = tmag(omega)
    lvl = t[0] / np.sqrt(2)
    idx = np.nonzero(t < lvl)[0]
    if idx.size == 0:
        return None
    k = idx[0]
    if k == 0:
        return float(omega[0])
    return float(np.exp(optimize.brentq(lambda lw: float(tmag(np.exp(lw)) - lvl), np.log(omega[k - 1]), np.log(omega[k]))))


def ic_readings(G: control.TransferFunction, P0: control.TransferFunction) -> list[dict]:
    """Table of ``I_c`` (eq. (1)) under every reading of the log base and of ``ω_G``.

    Crossover readings: ``G_band`` — integral over the band where ``|G| > 1`` (0 if none; see
    :func:`information_content_band`); ``G_first``/``G_last`` — lowest/highest frequency with ``|G(iω)| = 1``;
    ``L0_first``/``L0_last`` — same for the nominal loop ``L_0 = P_0 G``; ``bandwidth_T0`` — −3 dB
    bandwidth of the nominal closed loop ``T_0 = L_0/(1 + L_0)``. Bases: ``e``, ``10``, ``2``, ``dB``.
    """
    G = as_tf(G)
    L0 = as_tf(P0) * G
    cg = crossover_frequencies(G)
    cl = crossover_frequencies(L0)
    wcs = {
        "G_first": cg[0] if cg else None,
        "G_last": cg[-1] if cg else None,
        "L0_first": cl[0] if cl else None,
        "L0_last": cl[-1] if cl else None,
        "bandwidth_T0": closed_loop_bandwidth(L0),
    }
    rows = [
        {
            "crossover": "G_band",
            "omega_G": float(cg[-1]) if cg else None,
            "base": base,
            "I_c": information_content_band(G, base),
        }
        for base in ("e", "10", "2", "dB")
    ]
    for name, wc in wcs.items():
        for base in ("e", "10", "2", "dB"):
            rows.append(
                {
                    "crossover": name,
                    "omega_G": None if wc is None else float(wc),
                    "base": base,
                    "I_c": None if wc is None else information_content(G, wc, base),
                }
            )
    return rows
