"""Systematic loop-shaping design (chapter section 2.2, steps 1–8).

1. Design frequencies ``ω_1 … ω_N`` (log-spaced, default 1e-3 … 1e3 rad/s).
2. Bounds of ``W₁|S| + W₂|T| ≤ 1`` at each ``ω_i`` (eq. (8), :func:`~baselines.qft.bounds.eta_bounds`).
3. Fixed order ``n_G``: fit ``L_m0 = P_m0 G`` to lie on the allowed side of every bound — minimise the
   sum of squared dB distances of ``L_m0(iω_i)`` to the allowed magnitude set at its own phase
   (Nelder–Mead, several seeded starts), with nominal closed-loop stability.
4. If feasible go on, else raise ``n_G`` (step 7).
   Then the minimax ``γ = max_i η̄(ω_i)`` is minimised (SLSQP); the order is feasible iff ``γ ≤ 1``.
5. Minimise ``I_c`` (eq. (1)) by nonlinear programming (SLSQP) subject to ``L_m0(iω_i)`` staying in
   every bound (constraint ``1 − η̄_sample(ω_i) ≥ 0``, identical to the bound test) and closed-loop
   stability of the box vertices.
6. ``C_r`` is not defined in the chapter, so step 6 is skipped (see docs/qft.md).
7. ``n_G ← n_G + 1``, back to 3.
8. End: the best controller with a certificate (dense-grid worst case ``η̄`` with local refinement and a
   sampled robust-stability check). If the certificate fails between design frequencies, the worst
   frequency and plant are added to the design sets and steps 3/5 are repeated (at most ``max_cuts``).

Controller structure of order ``n_G``: ``G(s) = K Π_{i<n_G}(s + z_i) / Π_{j≤n_G}(s + p_j)`` with real
positive ``z_i, p_j`` (rad/s): strictly proper with relative degree 1, like the chapter's ``G`` and ``Ḡ``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np
from scipy import optimize

from .analysis import WorstCase, StabilityReport, robust_stability, worst_case_eta, information_content_band
from .bounds import eta_bounds, weight_magnitude
from .plant import UncertainPlant, freqresp

__all__ = ["DesignResult", "controller_from_params", "loop_shape"]

_LOG_RANGE = (-3.0, 3.0)  # log10 of pole/zero locations, rad/s
_LOGK_RANGE = (-3.0, 4.0)


def controller_from_params(x: np.ndarray, order: int) -> control.TransferFunction:
    """``G`` from ``x = [log10 K, log10 z_1 … z_{n−1}, log10 p_1 … p_n]`` (see module docstring)."""
    x = np.asarray(x, float)
    if order < 1 or x.size != 2 * order:
        raise ValueError(f"x: expected {2 * order} parameters for order {order}, got {x.size}")
    K = 10 ** x[0]
    z = 10 ** x[1:order]
    p = 10 ** x[order:]
    return control.tf(K * np.poly(-z) if z.size else np.array([K]), np.poly(-p))


@dataclass
class DesignResult:
    """Result of :func:`loop_shape`.

    ``controller``: best ``G`` found; ``order``; ``I_c`` (dB reading over ``|G|>1``, see
    :func:`~baselines.qft.analysis.information_content_band`); ``worst_case``/``stability``: its
    certificate; ``feasible``: ``η̄ ≤ 1`` on the analysis grid and robustly stable; ``history``: one entry
    per order tried; ``design_omegas`` (rad/s).
    """

    controller: control.TransferFunction
    order: int
    I_c: float
    worst_case: WorstCase
    stability: StabilityReport
    feasible: bool
    history: list[dict] = field(default_factory=list)
    design_omegas: np.ndarray | None = None
    message: str = ""

    def zpk(self) -> dict:
        """Gain, zeros and poles of the controller (rad/s)."""
        num = np.asarray(self.controller.num[0][0], float)
        den = np.asarray(self.controller.den[0][0], float)
        return {
            "gain": float(num[0] / den[0]),
            "zeros": sorted(float(-z.real) for z in np.roots(num)),
            "poles": sorted(float(-p.real) for p in np.roots(den)),
        }


def _order_of(G: control.TransferFunction) -> int:
    return len(np.trim_zeros(np.asarray(G.den[0][0], float), "f")) - 1


def _params_of(G: control.TransferFunction, order: int) -> np.ndarray:
    """Inverse of :func:`controller_from_params` for a controller with real LHP poles/zeros."""
    num = np.trim_zeros(np.asarray(G.num[0][0], float), "f")
    den = np.trim_zeros(np.asarray(G.den[0][0], float), "f")
    z = np.sort(-np.roots(num).real) if num.size > 1 else np.array([])
    p = np.sort(-np.roots(den).real)
    if z.size != order - 1 or p.size != order or np.any(z <= 0) or np.any(p <= 0):
        raise ValueError("initial_controllers: need real LHP poles/zeros with relative degree 1")
    return np.concatenate([[np.log10(num[0] / den[0])], np.log10(z), np.log10(p)])


class _Problem:
    """Precomputed responses at the design frequencies for a fixed plant sample."""

    def __init__(self, plant, w1, w2, omegas, params, ic_omega):
        self.plant = plant
        self.omegas = np.asarray(omegas, float)
        self.params = [dict(p) for p in params]
        self.W1 = weight_magnitude(w1, self.omegas)
        self.W2 = weight_magnitude(w2, self.omegas)
        self.R = plant.response(self.omegas, self.params)  # P(λ_j, iω_i)
        pm0, _ = plant.nominal_split()
        self.Pm0 = freqresp(pm0, self.omegas)
        self.bounds = eta_bounds(plant, self.omegas, w1, w2, params=self.params, phases_deg=np.array([-360.0, 0.0]))
        self.verts = [plant.plant(p) for p in plant.box.vertices()] + [plant.p0]
        self.vert_nd = [(np.asarray(P.num[0][0], float), np.asarray(P.den[0][0], float)) for P in self.verts]
        self.ic_omega = ic_omega
        # r = P0/(P Pa0) for the exact allowed-set computation at any phase (eq. (8))
        _, pa0 = plant.nominal_split()
        p0 = freqresp(plant.p0, self.omegas)
        self.r = p0[None, :] / (self.R * freqresp(pa0, self.omegas)[None, :])

    def margins(self, G) -> np.ndarray:
        """``1 − η̄_sample(ω_i)``: ≥ 0 iff ``L_m0(iω_i)`` lies in the bound (eq. (7)/(8))."""
        L = self.R * freqresp(G, self.omegas)[None, :]
        eta = (self.W1[None, :] + self.W2[None, :] * np.abs(L)) / np.maximum(np.abs(1 + L), 1e-300)
        return 1.0 - eta.max(axis=0)

    def bound_distance_db(self, G) -> np.ndarray:
        """dB distance of ``L_m0(iω_i)`` to the allowed magnitude set of eq. (8) at its own phase."""
        from .bounds import _intersect, quadratic_allowed_set

        Lm0 = self.Pm0 * freqresp(G, self.omegas)
        out = np.empty(self.omegas.size)
        for i, l in enumerate(Lm0):
            q, phi = abs(l), np.angle(l)
            p, th = np.abs(self.r[:, i]), np.angle(self.r[:, i])
            a = 1 - self.W2[i] ** 2
            allowed = [(0.0, np.inf)]
            for j in range(p.size):
                allowed = _intersect(allowed, quadratic_allowed_set(a, p[j] * (np.cos(th[j] - phi) - self.W1[i] * self.W2[i]), (1 - self.W1[i] ** 2) * p[j] ** 2))
                if not allowed:
                    break
            if not allowed:
                out[i] = 40.0 + 20 * np.log10(max(1.0 - self.margins(G)[i], 1.0))
                continue
            mdb = 20 * np.log10(max(q, 1e-300))
            d = np.inf
            for lo, hi in allowed:
                lo_db = 20 * np.log10(lo) if lo > 0 else -np.inf
                hi_db = 20 * np.log10(hi) if np.isfinite(hi) else np.inf
                d = min(d, 0.0 if lo_db <= mdb <= hi_db else min(abs(mdb - lo_db), abs(mdb - hi_db)))
            out[i] = d
        return out

    def stability_margin(self, G) -> float:
        """``−max Re(closed-loop pole)`` over the box vertices and the nominal plant (1/s)."""
        nG, dG = np.asarray(G.num[0][0], float), np.asarray(G.den[0][0], float)
        worst = -np.inf
        for nP, dP in self.vert_nd:
            worst = max(worst, float(np.max(np.roots(np.polyadd(np.polymul(dP, dG), np.polymul(nP, nG))).real)))
        return -worst

    def ic(self, G) -> float:
        """Fast ``I_c`` (dB reading over ``|G| > 1``) by the trapezoid rule on a fixed grid."""
        m = 20 * np.log10(np.abs(freqresp(G, self.ic_omega)))
        return float(np.trapezoid(np.maximum(m, 0.0), self.ic_omega))


def _bounds_vec(order: int) -> list[tuple[float, float]]:
    return [_LOGK_RANGE] + [_LOG_RANGE] * (2 * order - 1)


def _fit(prob: _Problem, order: int, rng: np.random.Generator, n_starts: int, x_init=None, maxiter: int = 400, extra=()):
    """Step 3: minimise squared dB distance to the bounds plus a stability penalty."""
    lb = np.array([b[0] for b in _bounds_vec(order)])
    ub = np.array([b[1] for b in _bounds_vec(order)])

    def obj(x):
        x = np.clip(x, lb, ub)
        G = controller_from_params(x, order)
        d = prob.bound_distance_db(G)
        st = prob.stability_margin(G)
        return float(np.sum(d**2) + (1e3 * (1e-2 - st) ** 2 if st < 1e-2 else 0.0))

    starts = ([] if x_init is None else [np.asarray(x_init, float)]) + [np.asarray(e, float) for e in extra]
    for _ in range(n_starts):
        z = np.sort(rng.uniform(-1.5, 1.5, order - 1))
        p = np.sort(np.concatenate([z + rng.uniform(0.05, 0.6, order - 1), [rng.uniform(1.0, 2.0)]]))
        starts.append(np.concatenate([[rng.uniform(0.0, 2.5)], z, p]))
    best = None
    for x0 in starts:
        res = optimize.minimize(obj, x0, method="Nelder-Mead", options={"maxiter": maxiter, "xatol": 1e-4, "fatol": 1e-8})
        x = np.clip(res.x, lb, ub)
        f = obj(x)
        if best is None or f < best[1]:
            best = (x, f)
    return best


def _minimax(prob: _Problem, order: int, x0: np.ndarray, maxiter: int = 100) -> tuple[np.ndarray, float]:
    """Smallest ``γ`` with ``η̄_sample(ω_i) ≤ γ`` at every design frequency (epigraph form, SLSQP), from ``x0``.

    ``γ ≤ 1`` is exactly "``L_m0`` inside every bound"; ``γ > 1`` measures how far the best loop of this
    order is from feasibility (the bounds of the relaxed spec ``η ≤ γ``)."""
    n = 2 * order

    def eta_bar(x):
        return 1.0 - prob.margins(controller_from_params(x[:n], order))

    def stab_ok(x):
        return prob.stability_margin(controller_from_params(x[:n], order)) > 0

    cons = [
        {"type": "ineq", "fun": lambda y: y[n] - eta_bar(y)},
        {"type": "ineq", "fun": lambda y: prob.stability_margin(controller_from_params(y[:n], order)) - 1e-3},
    ]
    g0 = float(np.max(eta_bar(x0)))
    y0 = np.concatenate([x0, [g0]])
    res = optimize.minimize(lambda y: y[n], y0, method="SLSQP", bounds=_bounds_vec(order) + [(0.0, None)],
                            constraints=cons, options={"maxiter": maxiter, "ftol": 1e-8})
    x = np.clip(res.x[:n], [b[0] for b in _bounds_vec(order)], [b[1] for b in _bounds_vec(order)])
    g = float(np.max(eta_bar(x)))
    if stab_ok(x) and (g < g0 or not stab_ok(x0)):
        return x, g
    return x0, g0


def _minimise_ic(prob: _Problem, order: int, x0: np.ndarray, maxiter: int = 80, level: float = 1.0) -> np.ndarray:
    """Step 5: SLSQP on ``I_c`` subject to ``η̄_sample(ω_i) ≤ level`` (``level = 1``: the bounds) and stability."""
    cons = [
        {"type": "ineq", "fun": lambda x: prob.margins(controller_from_params(x, order)) - (1.0 - level)},
        {"type": "ineq", "fun": lambda x: prob.stability_margin(controller_from_params(x, order)) - 1e-3},
    ]
    res = optimize.minimize(
        lambda x: prob.ic(controller_from_params(x, order)) / 100.0,
        x0,
        method="SLSQP",
        bounds=_bounds_vec(order),
        constraints=cons,
        options={"maxiter": maxiter, "ftol": 1e-6},
    )
    x = res.x
    G = controller_from_params(x, order)
    if np.min(prob.margins(G)) >= (1.0 - level) - 1e-6 and prob.stability_margin(G) > 0 and prob.ic(G) <= prob.ic(controller_from_params(x0, order)) + 1e-9:
        return x
    return x0


def loop_shape(
    plant: UncertainPlant,
    w1,
    w2="plant",
    n_start: int = 1,
    n_max: int = 4,
    design_omegas: np.ndarray | None = None,
    analysis_omega: np.ndarray | None = None,
    n_grid: int = 3,
    n_starts: int = 2,
    max_cuts: int = 1,
    seed: int = 0,
    quick: bool = False,
    initial_controllers: tuple = (),
    relax: float = 1.02,
) -> DesignResult:
    """Run the systematic loop-shaping algorithm of chapter section 2.2 (see module docstring).

    Parameters
    ----------
    plant, w1, w2: family and weights of ``W₁|S| + W₂|T| ≤ 1`` (``w2="plant"`` uses ``plant.w2``).
    n_start, n_max: first and last controller order ``n_G`` tried (chapter: start with 1 or 2).
    design_omegas: frequencies of the bounds (rad/s); default 31 log-spaced on 1e-3 … 1e3 (quick: 13).
    analysis_omega: certificate grid (default :data:`~baselines.qft.analysis.DEFAULT_OMEGA`).
    n_grid: grid points per parameter axis for the bounds (box vertices always included).
    n_starts, max_cuts, seed: multistart count, cutting-plane rounds, RNG seed (deterministic).
    quick: small settings for tests (orders ≤ 2, fewer frequencies/starts, coarse certificate grid).
    initial_controllers: extra starting controllers (of the structure above) used at their own order,
        e.g. the chapter's ``G`` (the chapter's ``Ḡ`` came from locally optimising ``G``).

    relax: when an order is infeasible (``γ > 1``), step 5 still minimises ``I_c`` under the relaxed
        bounds ``η̄ ≤ relax·γ`` so that the returned best-effort controller is not needlessly aggressive.

    Step 3 here is two-stage: a Nelder–Mead fit of the dB distance to the bounds, then the minimax
    ``γ = max_i η̄(ω_i)`` (SLSQP); the order is feasible iff ``γ ≤ 1``.

    Returns the feasible controller of least ``I_c`` at the lowest feasible order, or — when no order up
    to ``n_max`` is feasible — the controller with the smallest worst-case ``η̄`` (``feasible=False``).
    """
    if n_start < 1 or n_max < n_start:
        raise ValueError(f"n_start/n_max: need 1 <= n_start <= n_max, got {n_start}, {n_max}")
    if isinstance(w2, str):
        if w2 != "plant":
            raise ValueError(f"w2: unknown option {w2!r}")
        w2 = plant.w2
    if quick:
        n_max = min(n_max, n_start + 1)
        n_starts = min(n_starts, 1)
        max_cuts = min(max_cuts, 1)
        n_grid = min(n_grid, 2)
    if design_omegas is None:
        design_omegas = np.logspace(-3, 3, 13 if quick else 31)
    design_omegas = np.asarray(design_omegas, float)
    if design_omegas.size == 0 or np.any(design_omegas <= 0):
        raise ValueError("design_omegas: need positive frequencies in rad/s")
    if analysis_omega is None:
        analysis_omega = np.logspace(-3, 3, 301 if quick else 2001)
    ic_omega = np.concatenate([[0.0], np.logspace(-4, 4, 3000)])
    rng = np.random.default_rng(seed)
    params = plant.box.grid(n_grid)
    for v in plant.box.vertices():
        if v not in params:
            params.append(v)
    history: list[dict] = []
    best: DesignResult | None = None
    for order in range(n_start, n_max + 1):
        omegas, sample = design_omegas.copy(), list(params)
        x_fit = None
        entry: dict = {"order": order}
        extra = [_params_of(g, order) for g in initial_controllers if _order_of(g) == order]
        for cut in range(max_cuts + 1):
            prob = _Problem(plant, w1, w2, omegas, sample, ic_omega)
            x_fit, f = _fit(prob, order, rng, n_starts, x_init=x_fit, maxiter=200 if quick else 300, extra=extra)
            x_fit, gamma = _minimax(prob, order, x_fit, maxiter=40 if quick else 100)
            G = controller_from_params(x_fit, order)
            fit_ok = bool(gamma <= 1.0 and prob.stability_margin(G) > 0)
            entry.update({"fit_objective_db2": float(f), "gamma_design_freqs": gamma, "fit_feasible": fit_ok, "cuts": cut})
            # step 5 on the bounds (feasible) or on the relaxed bounds eta <= relax*gamma (infeasible)
            level = 1.0 if fit_ok else relax * gamma
            x_fit = _minimise_ic(prob, order, x_fit, maxiter=30 if quick else 60, level=level)
            G = controller_from_params(x_fit, order)
            entry["ic_level"] = float(level)
            wc = worst_case_eta(plant, G, w1, w2, omega=analysis_omega, n_grid=n_grid + 1, n_edge=3, n_peaks=2)
            if (fit_ok and wc.meets_spec) or wc.eta_max <= max(gamma, 1.0) * 1.01 or cut == max_cuts:
                break
            omegas = np.unique(np.concatenate([omegas, [wc.omega_at_max]]))
            sample.append(wc.params_at_max)
        st = robust_stability(plant, G, n_grid=n_grid + 1, n_edge=5)
        ic = information_content_band(G, "dB")
        feas = bool(wc.meets_spec and st.robustly_stable)
        entry.update({"eta_max": wc.eta_max, "robustly_stable": st.robustly_stable, "I_c": ic, "feasible": feas})
        history.append(entry)
        cand = DesignResult(G, order, ic, wc, st, feas, history, omegas)
        if best is None or (feas and not best.feasible) or (not feas and not best.feasible and wc.eta_max < best.worst_case.eta_max):
            best = cand
        if feas:
            break
    assert best is not None
    best.history = history
    best.message = (
        f"feasible controller of order {best.order}" if best.feasible
        else f"no order in {n_start}..{n_max} met eta_bar <= 1; returning the least-violating controller (order {best.order})"
    )
    return best
