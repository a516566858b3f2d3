"""The seat-test rig (ISO 10326-1): the truck's seat and actuator on a shaker platform.

The rig is the truck model's seat subsystem (chapter section 4.1, :mod:`seat_env.dynamics.truck`)
with the cab floor replaced by the platform, whose vertical acceleration ``a_p(t)`` is
prescribed (an input class of ``seat_env.road.shaker``). The seat's equations, force law and
actuator are the truck's, term for term; the truck's roll and its lateral offset ``a₁`` drop out
(the platform does not roll). One **addition**: end stops at the stroke limit.

State (rows of a state-major array ``(4, N)``; deflections from static equilibrium, so gravity
and the static preload cancel as in the truck model; up is positive):

====  ==============  ======  ==========================================
row   name            unit    meaning
====  ==============  ======  ==========================================
0     x_h             m       seat (rigid load on the cushion) position
1     xdot_h          m/s     its velocity
2     load_pressure   Pa      load pressure P_L across the piston, eq. (35)
3     spool_position  m       spool position x_v
====  ==============  ======  ==========================================

The platform position ``z_p`` and velocity ``ż_p`` are inputs, not states. Equations::

    d = x_h − z_p,   F_h = k1 d + k2 d³ + c1 ḋ + c2 ḋ|ḋ|                  (34), the truck's seat law
    F_af = A P_L                                                             (34)
    F_stop = k_stop (|d| − d_max) sgn d  for |d| > d_max, else 0             addition: end stops
    m_h ẍ_h = F_af − F_h − F_stop                                            (41)
    Ṗ_L = −β P_L − α A ḋ + γ x_v sgn(Δp) √|Δp|,  Δp = P_s − sgn(x_v) P_L     (35)–(36), Fialho & Balas
    ẋ_v = (u − x_v)/τ,   |u| ≤ x_v,max

with the truck's two physical additions (docs/model.md): the spool command saturated at the spool
travel, and the ideal cross-port relief valve ``|P_L| ≤ P_relief``, a projection after each
integrator substep (the right-hand side uses the clipped pressure). The seat law is the truck's
:func:`seat_env.dynamics.common.nonlinear_force`; the parameters are the truck's
(:data:`seat_env.params.TRUCK_PARAMS` columns of the seat and the hydraulics, by name) with
``m_h`` the rig's load (the chapter's ``m_h`` lumps driver and seat; on the rig it is the rigid
mass, the seat frame's own moving mass not being given by the chapter) and the end stops'
:class:`seat_env.params.RigParams`. The truck kernel's right-hand side is one fused function of
its 12 states (its actuator lines are not a separate function), so the rig states the same
lines again here; ``tests/test_seat_rig.py`` checks the two agree on the seat subsystem.

**Platform input.** Between the 1 kHz samples ``a_k`` of the record the acceleration is linear
(first-order hold), so velocity and displacement are its exact integrals — per period
``ż_p(s) = v_k + a_k s + (a_{k+1} − a_k) s²/(2Δt)``, ``z_p(s) = z_k + v_k s + a_k s²/2 +
(a_{k+1} − a_k) s³/(6Δt)`` — evaluated exactly at every RK4 node (:func:`platform_knots` gives
``z_k``, ``v_k``). A record is a high-passed, tapered noise (it starts and ends at rest), but its
double integral still drifts by the random walk of its low-frequency content; the least-squares
line ``c0 + c1 t`` of the displacement is removed (``z −= c0 + c1 t``, ``v −= c1``). A line has
no acceleration, so the platform's acceleration record is unchanged and the seat's relative
motion ``d``, which alone sets every force, is unchanged too: the drift removal only keeps the
absolute positions a controller observes near zero.

**Integrator.** RK4 with ``n_sub`` substeps per 1 ms control period, the spool command held
(zero-order hold), as the truck (:data:`seat_env.envs.core.DEFAULT_SUBSTEPS`, 4).
:func:`rig_substep_analysis` applies the truck's criterion (docs/model.md, "Integrator") to the
rig: its stiffest eigenvalue (the valve–pressure pole near the relief setting, about −2250 s⁻¹)
is met by 3 substeps at the 0.01 amplification-error tolerance; the truck's 4 keep a margin.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .._jit import kernel
from ..params import TRUCK_PARAMS, ModelParams, RigParams
from .common import nonlinear_force
from .stiffness import rk4_amplification

__all__ = ["RIG_STATE_NAMES", "RIG_OUTPUT_NAMES", "RIG_PARAMS", "RIG_PARAM_NAMES", "N_RIG_STATE", "N_RIG_OUT",
           "RIG_SUBSTEPS", "pack_rig", "platform_knots", "rig_rhs", "rig_step", "rig_jacobian",
           "rig_substep_analysis"]

RIG_STATE_NAMES = ("x_h", "xdot_h", "load_pressure", "spool_position")
N_RIG_STATE = len(RIG_STATE_NAMES)
#: Rows of the ``out`` array a step writes (values at the end of the step, SI): the seat's
#: absolute acceleration (the rigid load's, i.e. the cushion's), the platform's position,
#: velocity and acceleration, the stroke ``x_h − z_p``, the actuator force ``A P_L`` and the
#: end-stop force.
RIG_OUTPUT_NAMES = ("cushion_accel", "platform_pos", "platform_vel", "platform_accel", "stroke", "actuator_force",
                    "end_stop_force")
N_RIG_OUT = len(RIG_OUTPUT_NAMES)
#: RK4 substeps per control period: the truck's (module docstring, :func:`rig_substep_analysis`).
RIG_SUBSTEPS = 4

#: The rig's packed parameters ``(packed name, group, field)``: the truck's seat and hydraulic
#: columns (by their names in :data:`seat_env.params.TRUCK_PARAMS`, the truck's roll offset
#: ``a1`` excepted), then the stroke limit and the end stops' stiffness.
RIG_PARAMS = tuple(e for e in TRUCK_PARAMS if e[1] in ("seat", "hydraulic") and e[0] != "a1") + (
    ("stroke_limit", "seat", "stroke_limit"), ("k_stop", "rig", "end_stop_stiffness"))
RIG_PARAM_NAMES = tuple(name for name, _, _ in RIG_PARAMS)
_PI = {name: k for k, name in enumerate(RIG_PARAM_NAMES)}
(_MH, _KH1, _KH2, _CH1, _CH2, _AP, _PS, _ALPHA, _BETA, _GAMMA, _TAU, _XVMAX, _PREL, _DMAX, _KSTOP) = (
    _PI[k] for k in ("m_h", "k_h1", "k_h2", "c_h1", "c_h2", "A", "P_s", "alpha", "beta", "gamma", "tau",
                     "x_v_max", "P_relief", "stroke_limit", "k_stop"))


def pack_rig(params: ModelParams, rig: RigParams | None = None, load_mass: float | None = None) -> np.ndarray:
    """Column of the rig kernel's parameter array (:data:`RIG_PARAM_NAMES` order); ``load_mass``
    (kg), if given, replaces ``params.seat.mass`` as ``m_h``."""
    rig = RigParams() if rig is None else rig
    groups = {"seat": params.seat, "hydraulic": params.hydraulic, "rig": rig}
    col = np.array([getattr(groups[g], f) for _, g, f in RIG_PARAMS], dtype=np.float64)
    if load_mass is not None:
        col[_MH] = load_mass
    return col


def platform_knots(accel: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Platform displacement ``z_k`` (m) and velocity ``v_k`` (m/s) at the samples of ``accel``
    (m/s², spaced ``dt`` s): the exact integrals of its first-order hold, less the displacement's
    least-squares line (module docstring). Batched over trailing axes: ``accel`` (n,) or (n, N)."""
    a = np.asarray(accel, dtype=np.float64)
    if a.ndim not in (1, 2) or a.shape[0] < 2 or not np.all(np.isfinite(a)):
        raise ValueError(f"accel: a finite record of at least 2 samples, shape (n,) or (n, N), got shape {a.shape}")
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt: a sample period > 0 s, got {dt!r}")
    v = np.zeros_like(a)
    z = np.zeros_like(a)
    # exact over each linear piece: v' = a, z' = v
    v[1:] = np.cumsum(0.5 * dt * (a[:-1] + a[1:]), axis=0)
    z[1:] = np.cumsum(dt * v[:-1] + (dt * dt / 6.0) * (2.0 * a[:-1] + a[1:]), axis=0)
    t = np.arange(a.shape[0]) * dt
    basis = np.stack([np.ones_like(t), t], axis=1)
    coef, *_ = np.linalg.lstsq(basis, z.reshape(a.shape[0], -1), rcond=None)
    z -= (basis @ coef).reshape(z.shape)
    v -= coef[1].reshape(v.shape[1:]) if a.ndim == 2 else coef[1, 0]
    return z, v


@kernel(inline="always", error_model="numpy")
def _rig_eval(p, xh, vh, pl, xv, zp, vp, ap, u):
    """Derivatives of the 4 states, then the outputs, for one env's parameter tuple ``p``."""
    # relief valve and spool stops (projection kept consistent inside the stages), as the truck
    prel = p[_PREL]
    pl = min(max(pl, -prel), prel)
    xvm = p[_XVMAX]
    xv = min(max(xv, -xvm), xvm)
    u = min(max(u, -xvm), xvm)
    d = xh - zp
    dd = vh - vp
    fh = nonlinear_force(p[_KH1], p[_KH2], p[_CH1], p[_CH2], d, dd)
    over = abs(d) - p[_DMAX]
    fstop = math.copysign(p[_KSTOP] * over, d) if over > 0.0 else 0.0
    faf = p[_AP] * pl
    ah = (faf - fh - fstop) / p[_MH]
    # valve flow, eq. (36): sgn(Δp)·√|Δp| with Δp = P_s − sgn(x_v) P_L
    dp = p[_PS] - math.copysign(1.0, xv) * pl
    root = math.copysign(math.sqrt(abs(dp)), dp)
    dpl = -p[_BETA] * pl - p[_ALPHA] * p[_AP] * dd + p[_GAMMA] * xv * root
    dxv = (u - xv) / p[_TAU]
    return vh, ah, dpl, dxv, ah, zp, vp, ap, d, faf, fstop


@kernel(inline="always", error_model="numpy")
def _platform_at(z0, v0, a0, a1, s, inv_dt):
    """``(z_p, ż_p, a_p)`` at ``s`` seconds into a period of the first-order-hold record."""
    jerk = (a1 - a0) * inv_dt
    return (z0 + s * (v0 + s * (0.5 * a0 + s * jerk / 6.0)), v0 + s * (a0 + 0.5 * s * jerk), a0 + s * jerk)


@kernel(inline="always", error_model="numpy")
def _deriv(p, y0, y1, y2, y3, plat, u):
    zp, vp, ap = plat
    r = _rig_eval(p, y0, y1, y2, y3, zp, vp, ap, u)
    return r[0], r[1], r[2], r[3]


@kernel(python=True)
def _rig_step(state, params, knots, spool_cmd, dt, n_sub, out):
    """RK4 over one control period for every column; platform knots rows ``(z_k, v_k, a_k, a_{k+1})``."""
    n = state.shape[1]
    h = dt / n_sub
    inv_dt = 1.0 / dt
    for i in range(n):
        p = (params[0, i], params[1, i], params[2, i], params[3, i], params[4, i], params[5, i], params[6, i],
             params[7, i], params[8, i], params[9, i], params[10, i], params[11, i], params[12, i], params[13, i],
             params[14, i])
        z0, v0, a0, a1 = knots[0, i], knots[1, i], knots[2, i], knots[3, i]
        u = spool_cmd[i]
        y0, y1, y2, y3 = state[0, i], state[1, i], state[2, i], state[3, i]
        for sub in range(n_sub):
            s0 = sub * h
            pa = _platform_at(z0, v0, a0, a1, s0, inv_dt)
            pm = _platform_at(z0, v0, a0, a1, s0 + 0.5 * h, inv_dt)
            pb = _platform_at(z0, v0, a0, a1, s0 + h, inv_dt)
            k1 = _deriv(p, y0, y1, y2, y3, pa, u)
            k2 = _deriv(p, y0 + 0.5 * h * k1[0], y1 + 0.5 * h * k1[1], y2 + 0.5 * h * k1[2], y3 + 0.5 * h * k1[3],
                        pm, u)
            k3 = _deriv(p, y0 + 0.5 * h * k2[0], y1 + 0.5 * h * k2[1], y2 + 0.5 * h * k2[2], y3 + 0.5 * h * k2[3],
                        pm, u)
            k4 = _deriv(p, y0 + h * k3[0], y1 + h * k3[1], y2 + h * k3[2], y3 + h * k3[3], pb, u)
            w = h / 6.0
            y0 = y0 + w * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
            y1 = y1 + w * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
            y2 = y2 + w * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
            y3 = y3 + w * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
            prel = p[_PREL]
            xvm = p[_XVMAX]
            y2 = min(max(y2, -prel), prel)
            y3 = min(max(y3, -xvm), xvm)
        zp, vp, ap = _platform_at(z0, v0, a0, a1, dt, inv_dt)
        r = _rig_eval(p, y0, y1, y2, y3, zp, vp, ap, u)
        state[0, i] = y0
        state[1, i] = y1
        state[2, i] = y2
        state[3, i] = y3
        for k in range(N_RIG_OUT):
            out[k, i] = r[N_RIG_STATE + k]


@kernel(python=True)
def _rig_rhs(state, params, platform, spool_cmd):
    n = state.shape[1]
    out = np.empty((N_RIG_STATE, n))
    for i in range(n):
        p = (params[0, i], params[1, i], params[2, i], params[3, i], params[4, i], params[5, i], params[6, i],
             params[7, i], params[8, i], params[9, i], params[10, i], params[11, i], params[12, i], params[13, i],
             params[14, i])
        r = _rig_eval(p, state[0, i], state[1, i], state[2, i], state[3, i], platform[0, i], platform[1, i],
                      platform[2, i], spool_cmd[i])
        for k in range(N_RIG_STATE):
            out[k, i] = r[k]
    return out


def _check_batch(state, params) -> int:
    if state.ndim != 2 or state.shape[0] != N_RIG_STATE:
        raise ValueError(f"state: shape ({N_RIG_STATE}, N) with rows {RIG_STATE_NAMES}, got {state.shape}")
    if params.shape != (len(RIG_PARAM_NAMES), state.shape[1]):
        raise ValueError(f"params: shape ({len(RIG_PARAM_NAMES)}, {state.shape[1]}) packed by pack_rig, "
                         f"got {params.shape}")
    return state.shape[1]


def rig_rhs(state, params, platform, spool_cmd) -> np.ndarray:
    """Pure right-hand side over a batch: ``dstate/dt`` (4, N).

    ``state`` (4, N) rows as :data:`RIG_STATE_NAMES`; ``params`` (15, N) from :func:`pack_rig`;
    ``platform`` (3, N): platform position (m), velocity (m/s), acceleration (m/s²);
    ``spool_cmd`` (N,) spool position command (m), saturated at the spool travel.
    """
    state = np.ascontiguousarray(state, dtype=np.float64)
    params = np.ascontiguousarray(params, dtype=np.float64)
    _check_batch(state, params)
    return _rig_rhs(state, params, np.ascontiguousarray(platform, dtype=np.float64),
                    np.ascontiguousarray(spool_cmd, dtype=np.float64))


def rig_step(state, params, knots, spool_cmd, dt, n_sub=RIG_SUBSTEPS, out=None) -> np.ndarray:
    """Advance a batch of rigs one control period ``dt`` (s), in place; returns ``out`` (7, N).

    ``knots`` (4, N): the platform's position ``z_k`` (m) and velocity ``v_k`` (m/s) at the
    period's start (:func:`platform_knots`) and its accelerations ``a_k``, ``a_{k+1}`` (m/s²) at
    the start and the end; the acceleration is linear in between and the platform's motion is
    evaluated exactly at every RK4 node. The spool command (m) is held over the period; after
    each substep the relief valve and the spool stops are applied. ``out`` rows as
    :data:`RIG_OUTPUT_NAMES` at the period's end. A single rig is the case N = 1.
    """
    n = _check_batch(state, params)
    if knots.shape != (4, n):
        raise ValueError(f"knots: shape (4, {n}) (z_k, v_k, a_k, a_k+1), got {knots.shape}")
    if not (isinstance(n_sub, (int, np.integer)) and n_sub >= 1):
        raise ValueError(f"n_sub: an int >= 1, got {n_sub!r}")
    if out is None:
        out = np.empty((N_RIG_OUT, n))
    _rig_step(state, params, knots, spool_cmd, float(dt), int(n_sub), out)
    return out


def rig_jacobian(state: np.ndarray, params_col: np.ndarray, spool_cmd: float = 0.0) -> np.ndarray:
    """(4, 4) Jacobian of :func:`rig_rhs` at ``state`` on a platform at rest, by central differences."""
    scale = np.array([1e-3, 1e-2, 1e3, 1e-5])
    p = params_col.reshape(-1, 1)
    plat = np.zeros((3, 1))
    u = np.array([spool_cmd])
    jac = np.empty((N_RIG_STATE, N_RIG_STATE))
    for k in range(N_RIG_STATE):
        e = scale[k] * 1e-4
        hi, lo = state.astype(float).copy(), state.astype(float).copy()
        hi[k] += e
        lo[k] -= e
        jac[:, k] = (rig_rhs(hi.reshape(-1, 1), p, plat, u)[:, 0] - rig_rhs(lo.reshape(-1, 1), p, plat, u)[:, 0]) / (2 * e)
    return jac


def rig_substep_analysis(dt: float = 1e-3, masses=(50.0, 100.0), tol: float = 0.01,
                         params: ModelParams | None = None, max_sub: int = 16) -> tuple[int, complex]:
    """``(n_sub, stiffest eigenvalue)``: the truck's substep criterion applied to the rig.

    Linearises at load pressures ``{0, ±0.999 P_relief}``, spools ``{0, ±x_v,max}`` and stroke
    rates ``{0, ±1 m/s}`` (inside and beyond the end stop) for the loads ``masses`` (kg; default
    the chapter's seat-mass bounds); returns the smallest ``n_sub`` with ``|R(hλ)| ≤ 1`` and
    ``|R(hλ) − e^{hλ}| ≤ tol`` for every eigenvalue (h = dt/n_sub).
    """
    params = params or ModelParams()
    h = params.hydraulic
    eigs = []
    for m, pl, xv, v, d in itertools.product(masses, (0.0, 0.999 * h.relief_pressure, -0.999 * h.relief_pressure),
                                             (0.0, h.spool_travel, -h.spool_travel), (0.0, 1.0, -1.0),
                                             (0.0, params.seat.stroke_limit + 0.01)):
        col = pack_rig(params, load_mass=m)
        eigs.extend(np.linalg.eigvals(rig_jacobian(np.array([d, v, pl, xv]), col, xv)))
    eigs = np.array(eigs)
    stiffest = complex(eigs[np.argmax(np.abs(eigs))])
    for n_sub in range(1, max_sub + 1):
        z = eigs * (dt / n_sub)
        if np.all(np.abs(rk4_amplification(z)) <= 1.0) and np.all(np.abs(rk4_amplification(z) - np.exp(z)) <= tol):
            return n_sub, stiffest
    raise RuntimeError(f"no n_sub <= {max_sub} meets the criterion (stiffest eigenvalue {stiffest})")
