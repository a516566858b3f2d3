"""Stiffness analysis behind the integrator's default substep count.

The truck–seat–actuator model has fast modes: the axle bounce and roll under the chapter's
very stiff tire damping (300 kN·s/m per tire), the valve–pressure pole
``∂Ṗ_L/∂P_L = −β − γ|x_v|/(2√Δp)``, and the oil-column resonance ``√(αA²/m_h)`` near 40 Hz.
:func:`substep_analysis` linearises the model (central finite differences of the pure
right-hand side) at operating points spanning the state envelope — load pressure at 0 and at
±the relief setting, spool at 0 and at both stops, deflection rates up to ±1 m/s (the
quadratic dampers stiffen with rate) — for parameter sets at the corners of the
randomisation box, and returns the smallest RK4 substep count for which every eigenvalue
``λ`` satisfies, with ``h = dt/n_sub``:

* stability: ``|R(hλ)| ≤ 1`` with RK4's ``R(z) = 1 + z + z²/2 + z³/6 + z⁴/24``;
* accuracy: ``|R(hλ) − e^{hλ}| ≤ tol`` (default 0.01) per substep, so even the stiffest
  mode is followed, not just kept bounded.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ..params import ModelParams, TRUCK_PARAM_NAMES, pack_truck
from .truck import N_TRUCK_STATE, truck_rhs

__all__ = ["rk4_amplification", "truck_jacobian", "SubstepReport", "substep_analysis"]


def rk4_amplification(z: np.ndarray | complex) -> np.ndarray | complex:
    """RK4's stability function ``R(z)`` for the test equation ``y' = λy``, ``z = hλ``."""
    return 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24


def truck_jacobian(state: np.ndarray, params_col: np.ndarray, spool_cmd: float = 0.0) -> np.ndarray:
    """(12, 12) Jacobian of :func:`truck_rhs` at ``state`` (flat road), by central differences."""
    scale = np.array([1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-2, 1e-2, 1e-2, 1e-2, 1e-2, 1e3, 1e-5])
    z = np.zeros((2, 1))
    p = params_col.reshape(-1, 1)
    u = np.array([spool_cmd])
    jac = np.empty((N_TRUCK_STATE, N_TRUCK_STATE))
    for k in range(N_TRUCK_STATE):
        e = scale[k] * 1e-4
        hi = state.copy()
        lo = state.copy()
        hi[k] += e
        lo[k] -= e
        jac[:, k] = (truck_rhs(hi.reshape(-1, 1), p, z, z, u)[:, 0] - truck_rhs(lo.reshape(-1, 1), p, z, z, u)[:, 0]) / (2 * e)
    return jac


@dataclass(frozen=True)
class SubstepReport:
    n_sub: int
    dt: float
    max_abs_eigenvalue: float
    stiffest_eigenvalue: complex
    worst_amplification_error: float
    n_linearisations: int


def _corner_params(base: ModelParams, spreads: dict[str, tuple[float, float]]) -> list[np.ndarray]:
    base_col = pack_truck(base)
    names = list(spreads)
    cols = []
    for signs in itertools.product((0, 1), repeat=len(names)):
        col = base_col.copy()
        for name, pick in zip(names, signs):
            col[TRUCK_PARAM_NAMES.index(name)] = spreads[name][pick]
        cols.append(col)
    return cols


def _operating_points(col: np.ndarray) -> list[np.ndarray]:
    prel = col[TRUCK_PARAM_NAMES.index("P_relief")]
    xvm = col[TRUCK_PARAM_NAMES.index("x_v_max")]
    points = []
    for pl, xv, rate in itertools.product((0.0, 0.999 * prel, -0.999 * prel), (0.0, xvm, -xvm), (0.0, 1.0, -1.0)):
        s = np.zeros(N_TRUCK_STATE)
        # deflection rates: axle, body and seat moving against each other at `rate` m/s
        s[5] = rate
        s[7] = -rate
        s[9] = rate
        s[10] = pl
        s[11] = xv
        points.append(s)
    return points


def substep_analysis(dt: float = 1e-3, spreads: dict[str, tuple[float, float]] | None = None,
                     base: ModelParams | None = None, tol: float = 0.01, max_sub: int = 64) -> SubstepReport:
    """Smallest RK4 substep count per control period ``dt`` meeting the module's criteria.

    ``spreads`` maps packed parameter names (``TRUCK_PARAM_NAMES``) to their (low, high)
    values; every corner of that box is linearised. Defaults to the randomisation box of
    ``TruckSeatRandom``, :data:`seat_env.params.RANDOMIZATION_BOX`.
    """
    from ..params import randomization_box

    base = base or ModelParams()
    spreads = randomization_box(base) if spreads is None else spreads
    eigs = []
    for col in _corner_params(base, spreads):
        for s in _operating_points(col):
            u = s[11]
            eigs.append(np.linalg.eigvals(truck_jacobian(s, col, spool_cmd=u)))
    lam = np.concatenate(eigs)
    for n_sub in range(1, max_sub + 1):
        z = lam * dt / n_sub
        r = rk4_amplification(z)
        err = np.abs(r - np.exp(z))
        decaying = lam.real <= 0.0
        if np.all(np.abs(r[decaying]) <= 1.0 + 1e-12) and err.max() <= tol:
            break
    k = int(np.argmax(np.abs(lam)))
    return SubstepReport(n_sub=n_sub, dt=dt, max_abs_eigenvalue=float(np.abs(lam).max()),
                         stiffest_eigenvalue=complex(lam[k]), worst_amplification_error=float(err.max()),
                         n_linearisations=len(eigs))
