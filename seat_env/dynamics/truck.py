"""5-DOF roll-and-bounce truck with the servo-hydraulic seat actuator (chapter section 4.1).

State (rows of a state-major array ``(12, N)``; deflections are measured from static
equilibrium, so gravity and the static preloads cancel — the chapter's equations carry no
gravity term; up is positive, roll angles are positive when the left side (``+y``) rises):

====  ==========  ======  ==============================================
row   name        unit    meaning
====  ==========  ======  ==============================================
0     x_u         m       axle (unsprung mass) bounce
1     theta_u     rad     axle roll
2     x_s         m       sprung mass bounce
3     theta_s     rad     sprung mass roll
4     x_h         m       seat (driver + seat) bounce
5-9   (rates)     m/s,    time derivatives of rows 0-4
                  rad/s
10    P_L         Pa      load pressure across the piston, eq. (35)
11    x_v         m       spool position, first-order spool dynamics
====  ==========  ======  ==============================================

Forces (chapter eqs. (34), (37)–(41), with the additions the errata call for):

* tires ``d_t1 = x_u + (T+A) sin θ_u − z_L``, ``d_t2 = x_u + T sin θ_u − z_L``,
  ``d_t3 = x_u − T sin θ_u − z_R``, ``d_t4 = x_u − (T+A) sin θ_u − z_R`` — the road
  displacements ``z_L``, ``z_R`` under the left and right tracks are an **addition**;
* suspension ``d_s1,2 = (x_s − x_u) ± S (sin θ_s − sin θ_u)``;
* seat ``d_h = x_h − (x_s + a₁ sin θ_s)``;
* all through the law ``F = k1 d + k2 d³ + c1 ḋ + c2 ḋ|ḋ|``;
* actuator ``F_af = A P_L`` on the seat (eq. 34) and its **reaction** ``−F_af`` with roll moment
  ``−a₁ F_af cos θ_s`` on the sprung mass (missing from eqs. (39)–(41); errata);
* tire contact (**addition**, opt-in ``tire_contact="unilateral"``): a tire's contact load
  ``F0_i − F_ti`` (static load, :func:`static_tire_loads`, minus the dynamic force) never goes
  below zero, ``F_ti → min(F_ti, F0_i)``: the tire lifts off and lands again. The default
  ``"bilateral"`` is the chapter's law (the cap is +inf). See docs/model.md, "Tire contact".

Equations of motion::

    m_u ẍ_u = (F_s1 + F_s2) − (F_t1 + F_t2 + F_t3 + F_t4)                       (37)
    J_u θ̈_u = [S (F_s1 − F_s2) + T (F_t3 − F_t2) + (T+A)(F_t4 − F_t1)] cos θ_u   (38)
    m_s ẍ_s = −(F_s1 + F_s2) + F_h − F_af                                         (39) + reaction
    J_s θ̈_s = [S (F_s2 − F_s1) + a₁ (F_h − F_af)] cos θ_s                         (40) + reaction
    m_h ẍ_h = −F_h + F_af                                                          (41) + F_af, as (34)

Servo-hydraulic actuator, eqs. (35)–(36) in Fialho & Balas' lumped form
(``α = 4β_e/V_t``, ``β = αC_tp``, ``γ = αC_d w/√ρ``)::

    Ṗ_L = −β P_L − α A (ẋ_h − ż_f) + γ x_v sgn(Δp) √|Δp|,   Δp = P_s − sgn(x_v) P_L
    ẋ_v = (u − x_v)/τ,   |u| ≤ x_v,max

where ``ż_f`` is the cab-floor velocity under the seat. Two additions keep the actuator
physical: the spool command is saturated at the spool travel (so ``|x_v| ≤ x_v,max``), and an
ideal cross-port relief valve holds ``|P_L| ≤ P_relief`` (below ``P_s``, so ``Δp > 0`` and the
square root stays real). The relief valve is a projection applied after each integrator
substep (zero override pressure); the right-hand side itself uses the clipped pressure.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange, uint64

from ..params import TRUCK_PARAM_NAMES
from numba.core.registry import CPUDispatcher as Dispatcher

from .._jit import PARALLEL_MIN_N, kernel, rebound_copies, serial_and_parallel
from .._numerics import fma, sincos
from ..road.sweep import literal_branch, literal_road
from .common import literal_sweep_args, nonlinear_force, stage_hermite_table

__all__ = [
    "TRUCK_STATE_NAMES",
    "TRUCK_OUTPUT_NAMES",
    "N_TRUCK_STATE",
    "truck_rhs",
    "truck_outputs",
    "truck_step",
    "static_tire_loads",
    "TIRE_CONTACTS",
    "GRAVITY",
]

TRUCK_STATE_NAMES = (
    "x_u", "theta_u", "x_s", "theta_s", "x_h",
    "xdot_u", "thetadot_u", "xdot_s", "thetadot_s", "xdot_h",
    "load_pressure", "spool_position",
)
N_TRUCK_STATE = len(TRUCK_STATE_NAMES)
#: Rows of the ``out`` array a step writes (values at the end of the step).
TRUCK_OUTPUT_NAMES = (
    "seat_accel", "floor_pos", "floor_vel", "floor_accel", "actuator_force", "load_flow", "sprung_accel",
    "tire_lift_off", "tire_force_ratio",
)
N_TRUCK_OUT = len(TRUCK_OUTPUT_NAMES)

# Column indices into the packed parameter array (seat_env.params.TRUCK_PARAMS), by name.
_PI = {name: k for k, name in enumerate(TRUCK_PARAM_NAMES)}
(_MH, _KH1, _KH2, _CH1, _CH2, _A1, _MS, _MU, _JS, _JU, _S, _T, _AD,
 _KS1, _KS2, _CS1, _CS2, _KT1, _KT2, _CT1, _CT2,
 _AP, _PS, _ALPHA, _BETA, _GAMMA, _TAU, _XVMAX, _PREL) = (
    _PI[k] for k in ("m_h", "k_h1", "k_h2", "c_h1", "c_h2", "a1", "m_s", "m_u", "J_s", "J_u", "S", "T", "A_dual",
                     "k_s1", "k_s2", "c_s1", "c_s2", "k_t1", "k_t2", "c_t1", "c_t2",
                     "A", "P_s", "alpha", "beta", "gamma", "tau", "x_v_max", "P_relief"))
# Entries derived once per env and step (after the packed ones): six reciprocals, then each
# tire's static load F0_i and its pull cap (F0_i under unilateral contact, +inf under bilateral).
(_INV_MU, _INV_JU, _INV_MS, _INV_JS, _INV_MH, _INV_TAU, _F01, _F02, _F03, _F04,
 _CAP1, _CAP2, _CAP3, _CAP4) = range(len(TRUCK_PARAM_NAMES), len(TRUCK_PARAM_NAMES) + 14)
N_DERIVED = 14
#: Standard acceleration of gravity (m/s², ISO 80000-3), for the tires' static loads.
GRAVITY = 9.80665
#: Values of ``tire_contact``: the chapter's bilateral tire law, or tires that cannot pull.
TIRE_CONTACTS = ("bilateral", "unilateral")



@kernel(inline="always", error_model="numpy")
def _eval(p, xu, thu, xs, ths, xh, vu, wu, vs, ws, vh, pl, xv, zl, zr, zld, zrd, u):
    """Derivatives of the 12 states and the outputs; ``p`` is one env's parameter tuple."""
    # relief valve and spool stops (projection kept consistent inside the stages)
    prel = p[_PREL]
    pl = min(max(pl, -prel), prel)
    xvm = p[_XVMAX]
    xv = min(max(xv, -xvm), xvm)
    u = min(max(u, -xvm), xvm)

    su, cu = sincos(thu)
    ss, cs = sincos(ths)
    S = p[_S]
    T = p[_T]
    TA = T + p[_AD]
    a1 = p[_A1]

    # suspension deflections (chapter: d_s1, d_s2) and rates
    rel = xs - xu
    rel_d = vs - vu
    roll = S * (ss - su)
    roll_d = S * (cs * ws - cu * wu)
    ks1, ks2, cs1, cs2 = p[_KS1], p[_KS2], p[_CS1], p[_CS2]
    fs1 = nonlinear_force(ks1, ks2, cs1, cs2, rel + roll, rel_d + roll_d)
    fs2 = nonlinear_force(ks1, ks2, cs1, cs2, rel - roll, rel_d - roll_d)

    # tire deflections with the road under each track (addition)
    kt1, kt2, ct1, ct2 = p[_KT1], p[_KT2], p[_CT1], p[_CT2]
    gt1 = nonlinear_force(kt1, kt2, ct1, ct2, xu + TA * su - zl, vu + TA * cu * wu - zld)
    gt2 = nonlinear_force(kt1, kt2, ct1, ct2, xu + T * su - zl, vu + T * cu * wu - zld)
    gt3 = nonlinear_force(kt1, kt2, ct1, ct2, xu - T * su - zr, vu - T * cu * wu - zrd)
    gt4 = nonlinear_force(kt1, kt2, ct1, ct2, xu - TA * su - zr, vu - TA * cu * wu - zrd)
    # contact: the road pushes with F0_i - F_ti >= 0 (unilateral) — a tension cap, branch-free;
    # the bilateral cap is +inf, which leaves the force unchanged
    ft1 = min(gt1, p[_CAP1])
    ft2 = min(gt2, p[_CAP2])
    ft3 = min(gt3, p[_CAP3])
    ft4 = min(gt4, p[_CAP4])

    # seat on the cab floor at lateral offset a1
    zf = xs + a1 * ss
    vf = vs + a1 * cs * ws
    fh = nonlinear_force(p[_KH1], p[_KH2], p[_CH1], p[_CH2], xh - zf, vh - vf)
    faf = p[_AP] * pl

    au = ((fs1 + fs2) - (ft1 + ft2 + ft3 + ft4)) * p[_INV_MU]
    alu = (S * (fs1 - fs2) + T * (ft3 - ft2) + TA * (ft4 - ft1)) * cu * p[_INV_JU]
    as_ = (-(fs1 + fs2) + fh - faf) * p[_INV_MS]
    als = (S * (fs2 - fs1) + a1 * (fh - faf)) * cs * p[_INV_JS]
    ah = (faf - fh) * p[_INV_MH]

    # valve flow, eq. (36): sgn(Δp)·√|Δp| with Δp = P_s − sgn(x_v) P_L
    dp = p[_PS] - math.copysign(1.0, xv) * pl
    root = math.copysign(math.sqrt(abs(dp)), dp)
    valve = p[_GAMMA] * xv * root
    dpl = -p[_BETA] * pl - p[_ALPHA] * p[_AP] * (vh - vf) + valve
    dxv = (u - xv) * p[_INV_TAU]

    floor_a = as_ + a1 * (cs * als - ss * ws * ws)
    load_flow = valve / p[_ALPHA]
    # tires whose bilateral force would pull on the road, and the largest contact load over static
    f01, f02, f03, f04 = p[_F01], p[_F02], p[_F03], p[_F04]
    lift = ((1.0 if gt1 > f01 else 0.0) + (1.0 if gt2 > f02 else 0.0)) + ((1.0 if gt3 > f03 else 0.0)
                                                                     + (1.0 if gt4 > f04 else 0.0))
    ratio = max(max(1.0 - ft1 / f01, 1.0 - ft2 / f02), max(1.0 - ft3 / f03, 1.0 - ft4 / f04))
    return (vu, wu, vs, ws, vh, au, alu, as_, als, ah, dpl, dxv,
            ah, zf, vf, floor_a, faf, load_flow, as_, lift, ratio)



@kernel(inline="always", error_model="numpy")
def _packed_of(params, i):
    """Env ``i``'s column of the packed parameters as a tuple (``TRUCK_PARAM_NAMES`` order).

    A tuple of floats, not an array view, so the parallel loop does no reference counting on
    the shared parameter array.
    """
    return (params[0, i], params[1, i], params[2, i], params[3, i], params[4, i], params[5, i], params[6, i],
            params[7, i], params[8, i], params[9, i], params[10, i], params[11, i], params[12, i], params[13, i],
            params[14, i], params[15, i], params[16, i], params[17, i], params[18, i], params[19, i],
            params[20, i], params[21, i], params[22, i], params[23, i], params[24, i], params[25, i],
            params[26, i], params[27, i], params[28, i])


@kernel(inline="always", error_model="numpy")
def _static_tire_loads(params, i):
    """Static contact loads ``F0_i`` (N) of tires 1-4 of env ``i`` (docs/model.md, "Tire contact").

    The whole weight ``(m_s + m_u + m_h) g`` on four equal tires under a rigid axle, plus the
    seat's static roll moment ``m_h g a₁`` shared in proportion to each tire's lateral position
    ``y_i ∈ {T+A, T, −T, −(T+A)}``: ``F0_i = W/4 + m_h g a₁ y_i / (2(T² + (T+A)²))``.
    """
    T = params[_T, i]
    TA = T + params[_AD, i]
    quarter = (params[_MS, i] + params[_MU, i] + params[_MH, i]) * (0.25 * GRAVITY)
    per_m = params[_MH, i] * GRAVITY * params[_A1, i] / (2.0 * (T * T + TA * TA))
    return quarter + per_m * TA, quarter + per_m * T, quarter - per_m * T, quarter - per_m * TA


@kernel(inline="always", error_model="numpy")
def _derived(params, i, unilateral):
    """The ``N_DERIVED`` entries after the packed ones: reciprocals, static loads, pull caps.

    Reciprocals so the right-hand side multiplies, not divides; the caps are the static loads
    under unilateral contact and +inf under bilateral.
    """
    f1, f2, f3, f4 = _static_tire_loads(params, i)
    inf = math.inf
    return (1.0 / params[_MU, i], 1.0 / params[_JU, i], 1.0 / params[_MS, i], 1.0 / params[_JS, i],
            1.0 / params[_MH, i], 1.0 / params[_TAU, i], f1, f2, f3, f4,
            f1 if unilateral else inf, f2 if unilateral else inf, f3 if unilateral else inf,
            f4 if unilateral else inf)


@kernel(inline="always", error_model="numpy")
def _params_of(params, i, unilateral):
    """The parameter tuple ``_eval`` takes: :func:`_packed_of` then :func:`_derived`."""
    return _packed_of(params, i) + _derived(params, i, unilateral)


@kernel(inline="always", error_model="numpy")
def _params_inv(params, i, inv, j):
    """:func:`_params_of` with the derived entries read from ``inv[:, j]`` (computed once per step)."""
    return _packed_of(params, i) + (inv[0, j], inv[1, j], inv[2, j], inv[3, j], inv[4, j], inv[5, j],
                                    inv[6, j], inv[7, j], inv[8, j], inv[9, j], inv[10, j], inv[11, j],
                                    inv[12, j], inv[13, j])


@kernel(python=True)
def _eval_rows(state, params, road_z, road_zdot, spool_cmd, first, count, unilateral):
    """Rows ``first .. first+count`` of :func:`_eval` (derivatives, then outputs) over a batch."""
    n = state.shape[1]
    out = np.empty((count, n))
    for i in range(n):
        r = _eval(_params_of(params, i, unilateral), state[0, i], state[1, i], state[2, i], state[3, i], state[4, i],
                  state[5, i], state[6, i], state[7, i], state[8, i], state[9, i],
                  state[10, i], state[11, i], road_z[0, i], road_z[1, i],
                  road_zdot[0, i], road_zdot[1, i], spool_cmd[i])
        for k in range(count):
            out[k, i] = r[first + k]
    return out


def _is_unilateral(tire_contact: str) -> bool:
    if tire_contact not in TIRE_CONTACTS:
        raise ValueError(f"tire_contact must be one of {TIRE_CONTACTS}, got {tire_contact!r}")
    return tire_contact == "unilateral"


def truck_rhs(state, params, road_z, road_zdot, spool_cmd, tire_contact="bilateral"):
    """Pure right-hand side over a batch: ``dstate/dt`` of shape (12, N).

    Parameters
    ----------
    state : (12, N) array, rows as ``TRUCK_STATE_NAMES``.
    params : (P, N) array packed by :func:`seat_env.params.pack_truck`.
    road_z, road_zdot : (2, N) arrays, road displacement (m) and its rate (m/s) under the left
        (row 0) and right (row 1) tracks.
    spool_cmd : (N,) spool position command ``u`` (m), saturated at the spool travel.
    tire_contact : ``"bilateral"`` (the chapter's tire law) or ``"unilateral"`` (a tire's
        contact load, static plus dynamic, never below zero: it lifts off).
    """
    return _eval_rows(state, params, road_z, road_zdot, spool_cmd, 0, N_TRUCK_STATE, _is_unilateral(tire_contact))


def truck_outputs(state, params, road_z, road_zdot, tire_contact="bilateral"):
    """Outputs of shape (9, N), rows as ``TRUCK_OUTPUT_NAMES``, at the given state and road."""
    return _eval_rows(state, params, road_z, road_zdot, np.zeros(state.shape[1]), N_TRUCK_STATE, N_TRUCK_OUT,
                      _is_unilateral(tire_contact))


def static_tire_loads(params):
    """Static contact loads (4, N) in N of tires 1-4 (left outer to right outer) of a packed batch."""
    return _static_loads_rows(params)


@kernel(python=True)
def _static_loads_rows(params):
    out = np.empty((4, params.shape[1]))
    for i in range(params.shape[1]):
        out[0, i], out[1, i], out[2, i], out[3, i] = _static_tire_loads(params, i)
    return out


#: Envs per block of the step kernel: a block's states live in a local (12, BLOCK) array.
BLOCK = 64
#: Batches of fewer envs than this (the single env) run :data:`step_block_one`, each env's state
#: in registers (no local arrays), through the env step of ``seat_env.envs._shell``.
SMALL_BATCH = 8


@kernel(inline="always", error_model="numpy")
def _herm_weights(herm, sub):
    """The 24 cubic Hermite weights of substep ``sub``: value and rate at RK4's nodes 0, 1/2, 1."""
    return (herm[sub, 0, 0, 0], herm[sub, 0, 0, 1], herm[sub, 0, 0, 2], herm[sub, 0, 0, 3],
            herm[sub, 0, 1, 0], herm[sub, 0, 1, 1], herm[sub, 0, 1, 2], herm[sub, 0, 1, 3],
            herm[sub, 1, 0, 0], herm[sub, 1, 0, 1], herm[sub, 1, 0, 2], herm[sub, 1, 0, 3],
            herm[sub, 1, 1, 0], herm[sub, 1, 1, 1], herm[sub, 1, 1, 2], herm[sub, 1, 1, 3],
            herm[sub, 2, 0, 0], herm[sub, 2, 0, 1], herm[sub, 2, 0, 2], herm[sub, 2, 0, 3],
            herm[sub, 2, 1, 0], herm[sub, 2, 1, 1], herm[sub, 2, 1, 2], herm[sub, 2, 1, 3])


@kernel(inline="always", error_model="numpy")
def _rk4_substep(pp, w, y0, y1, y2, y3, y4, y5, y6, y7, y8, y9, y10, y11,
                 a0, a1, a2, a3, b0, b1, b2, b3, u, h):
    """One RK4 substep of ``h`` seconds of one env: the 12 new states.

    ``w``: :func:`_herm_weights` of the substep; ``a*``/``b*`` the road knots
    ``(z_L, z_R, ż_L, ż_R)`` at the start and end of the control period, interpolated at RK4's
    nodes. The relief valve and the spool stops are applied to the result.
    """
    # each node's eight weights as a slice (not the table and an offset), so the one compiled
    # _road_at serves all three nodes rather than one specialisation per literal offset
    return _rk4_stages(pp, (y0, y1, y2, y3, y4, y5, y6, y7, y8, y9, y10, y11),
                       _road_at(w[0:8], a0, a1, a2, a3, b0, b1, b2, b3),
                       _road_at(w[8:16], a0, a1, a2, a3, b0, b1, b2, b3),
                       _road_at(w[16:24], a0, a1, a2, a3, b0, b1, b2, b3), u, h)


@kernel(inline="always", error_model="numpy")
def _rk4_literal_substep(pp, y, t0, sub, n_sub, dt, amp, off0, off1, u, h):
    """:func:`_rk4_substep` with the literal road sweep evaluated exactly at RK4's nodes.

    ``y`` the 12-tuple of states, ``t0`` the period's start (s); node ``c`` of substep ``sub``
    lies at ``t0 + ((sub + c)/n_sub)·dt`` (so the last node is the period's end exactly); all
    three use the smooth piece of the sweep that holds at the substep's midpoint.
    """
    tm = t0 + ((sub + 0.5) / n_sub) * dt
    b = literal_branch(tm)
    return _rk4_stages(pp, y, literal_road(t0 + (sub / n_sub) * dt, amp, off0, off1, b),
                       literal_road(tm, amp, off0, off1, b),
                       literal_road(t0 + ((sub + 1.0) / n_sub) * dt, amp, off0, off1, b), u, h)


@kernel(inline="always", error_model="numpy")
def _rk4_stages(pp, y, r0, r1, r2, u, h):
    """RK4 over one substep with the road ``(z_L, z_R, ż_L, ż_R)`` at its nodes 0, 1/2, 1."""
    zl0, zr0, zld0, zrd0 = r0
    zl1, zr1, zld1, zrd1 = r1
    zl2, zr2, zld2, zrd2 = r2
    hh = 0.5 * h
    # the stage sum k1 + 2 k2 + 2 k3 + k4 accumulates as the stages come, so only one stage's
    # derivatives are live at a time (fewer register spills in the vectorised loop)
    k = _eval_at(pp, y, zl0, zr0, zld0, zrd0, u)
    s = k
    k = _eval_at(pp, _axpy(hh, k, y), zl1, zr1, zld1, zrd1, u)
    s = _axpy(2.0, k, s)
    k = _eval_at(pp, _axpy(hh, k, y), zl1, zr1, zld1, zrd1, u)
    s = _axpy(2.0, k, s)
    k = _eval_at(pp, _axpy(h, k, y), zl2, zr2, zld2, zrd2, u)
    y = _axpy(h / 6.0, _axpy(1.0, s, k), y)
    prel = pp[_PREL]
    xvm = pp[_XVMAX]
    return (y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], y[8], y[9],
            min(max(y[10], -prel), prel), min(max(y[11], -xvm), xvm))


@kernel(inline="always", error_model="numpy")
def _eval_at(pp, y, zl, zr, zld, zrd, u):
    """The 12 derivatives of :func:`_eval` at the state tuple ``y``."""
    r = _eval(pp, y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], y[8], y[9], y[10], y[11], zl, zr, zld, zrd, u)
    return (r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[9], r[10], r[11])


@kernel(inline="always", error_model="numpy")
def _axpy(a, x, y):
    """``a·x + y`` over two 12-tuples, as fused multiply-adds."""
    return (fma(a, x[0], y[0]), fma(a, x[1], y[1]), fma(a, x[2], y[2]), fma(a, x[3], y[3]),
            fma(a, x[4], y[4]), fma(a, x[5], y[5]), fma(a, x[6], y[6]), fma(a, x[7], y[7]),
            fma(a, x[8], y[8]), fma(a, x[9], y[9]), fma(a, x[10], y[10]), fma(a, x[11], y[11]))


@kernel(inline="always", error_model="numpy")
def _road_at(w, a0, a1, a2, a3, b0, b1, b2, b3):
    """Road ``(z_L, z_R, ż_L, ż_R)`` at one RK4 node: the node's 8 Hermite weights ``w`` (4 for
    the value, 4 for the rate) on the knots."""
    return (_dot4(w[0], w[1], w[2], w[3], a0, a2, b0, b2),
            _dot4(w[0], w[1], w[2], w[3], a1, a3, b1, b3),
            _dot4(w[4], w[5], w[6], w[7], a0, a2, b0, b2),
            _dot4(w[4], w[5], w[6], w[7], a1, a3, b1, b3))


@kernel(inline="always", error_model="numpy")
def _dot4(w0, w1, w2, w3, x0, x1, x2, x3):
    """``w0 x0 + w1 x1 + w2 x2 + w3 x3`` as fused multiply-adds (Hermite interpolation)."""
    return fma(w3, x3, fma(w2, x2, fma(w1, x1, w0 * x0)))


@kernel(inline="always", error_model="numpy")
def _store(y, j, yn):
    """``y[:, j] = yn`` for the 12-tuple ``yn`` (block-local array: no alias checks)."""
    y[0, j] = yn[0]; y[1, j] = yn[1]; y[2, j] = yn[2]; y[3, j] = yn[3]; y[4, j] = yn[4]
    y[5, j] = yn[5]; y[6, j] = yn[6]; y[7, j] = yn[7]; y[8, j] = yn[8]; y[9, j] = yn[9]
    y[10, j] = yn[10]; y[11, j] = yn[11]


@kernel(error_model="numpy")
def _step_block(state, params, road0, road1, spool_cmd, herm, n_sub, h, lo, hi, out, unilateral,
                literal_amp, off0, off1, t0):
    """Advance envs ``lo .. hi`` (at most ``BLOCK``) by ``n_sub`` RK4 substeps of ``h`` seconds.

    ``unilateral`` selects tires that cannot pull (a tension cap in the branch-free ``_eval``).
    ``literal_amp`` > 0: the road is the literal sweep of that amplitude (m) with the track
    phase offsets ``off0``/``off1`` (rad), evaluated exactly at every RK4 node from the
    period's start times ``t0`` (s); otherwise the Hermite interpolant of the knots.

    The layout is the vectoriser's: the substep loop outside, the env loop innermost and
    straight-line (branch-free ``_eval``), its indices provably non-negative (numba's
    negative-index wraparound would otherwise block it), and every store inside it to the
    local arrays ``y``/``o``, which LLVM knows alias nothing else, so no runtime alias checks
    are needed. :data:`step_block_one` is the same arithmetic with each env's states in
    registers (bit-identical results), for the single env.
    """
    m = hi - lo
    literal = literal_amp > 0.0
    dt = h * n_sub
    y = np.empty((N_TRUCK_STATE, BLOCK))
    inv = np.empty((N_DERIVED, BLOCK))
    base = uint64(lo)
    for j in range(m):
        i = base + uint64(j)
        for k in range(N_TRUCK_STATE):
            y[k, j] = state[k, i]
        r = _derived(params, i, unilateral)
        for k in range(N_DERIVED):
            inv[k, j] = r[k]
    for sub in range(n_sub):
        if _literal_path and literal:  # one loop per input form, so each stays straight-line for the vectoriser
            for j in range(m):
                i = base + uint64(j)
                yj = (y[0, j], y[1, j], y[2, j], y[3, j], y[4, j], y[5, j], y[6, j], y[7, j], y[8, j], y[9, j],
                      y[10, j], y[11, j])
                _store(y, j, _rk4_literal_substep(_params_inv(params, i, inv, j), yj, t0[i], sub, n_sub, dt,
                                                  literal_amp, off0, off1, spool_cmd[i], h))
        else:
            w = _herm_weights(herm, sub)
            for j in range(m):
                i = base + uint64(j)
                _store(y, j, _rk4_substep(_params_inv(params, i, inv, j), w, y[0, j], y[1, j], y[2, j], y[3, j],
                                          y[4, j], y[5, j], y[6, j], y[7, j], y[8, j], y[9, j], y[10, j], y[11, j],
                                          road0[0, i], road0[1, i], road0[2, i], road0[3, i],
                                          road1[0, i], road1[1, i], road1[2, i], road1[3, i], spool_cmd[i], h))
    o = np.empty((N_TRUCK_OUT, BLOCK))
    for j in range(m):
        i = base + uint64(j)
        r = _eval(_params_inv(params, i, inv, j), y[0, j], y[1, j], y[2, j], y[3, j], y[4, j], y[5, j], y[6, j],
                  y[7, j], y[8, j], y[9, j], y[10, j], y[11, j], road1[0, i], road1[1, i], road1[2, i],
                  road1[3, i], spool_cmd[i])
        for kk in range(N_TRUCK_OUT):
            o[kk, j] = r[N_TRUCK_STATE + kk]
    for j in range(m):
        i = base + uint64(j)
        for k in range(N_TRUCK_STATE):
            state[k, i] = y[k, j]
        for k in range(N_TRUCK_OUT):
            out[k, i] = o[k, j]


#: Whether :func:`_step_block` and :func:`_step_small` have the literal sweep's path: a global
#: (lower case: not one of the packed-column constants), so numba prunes the branch at compile
#: time in :data:`step_block_interpolated` and :data:`step_block_one_interpolated`, whose copies
#: read it as False.
_literal_path = True


def _step_small(state, params, road0, road1, spool_cmd, herm, n_sub, h, lo, hi, out, unilateral,
                literal_amp, off0, off1, t0):
    """:func:`_step_block` with each env's 12 states in registers through all substeps (the
    single env's layout; compiled only as :data:`step_block_one` and
    :data:`step_block_one_interpolated`)."""
    literal = literal_amp > 0.0
    dt = h * n_sub
    for i in range(lo, hi):
        pp = _params_of(params, i, unilateral)
        u = spool_cmd[i]
        a0 = road0[0, i]; a1 = road0[1, i]; a2 = road0[2, i]; a3 = road0[3, i]
        b0 = road1[0, i]; b1 = road1[1, i]; b2 = road1[2, i]; b3 = road1[3, i]
        y = (state[0, i], state[1, i], state[2, i], state[3, i], state[4, i], state[5, i],
             state[6, i], state[7, i], state[8, i], state[9, i], state[10, i], state[11, i])
        for sub in range(n_sub):
            if _literal_path and literal:
                y = _rk4_literal_substep(pp, y, t0[i], sub, n_sub, dt, literal_amp, off0, off1, u, h)
            else:
                y = _rk4_substep(pp, _herm_weights(herm, sub), y[0], y[1], y[2], y[3], y[4], y[5], y[6],
                                 y[7], y[8], y[9], y[10], y[11], a0, a1, a2, a3, b0, b1, b2, b3, u, h)
        r = _eval(pp, y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], y[8], y[9], y[10], y[11],
                  b0, b1, b2, b3, u)
        for k in range(N_TRUCK_STATE):
            state[k, i] = y[k]
        for k in range(N_TRUCK_OUT):
            out[k, i] = r[N_TRUCK_STATE + k]


def _truck_step(state, params, road0, road1, spool_cmd, dt, n_sub, herm, out, unilateral, literal_amp, off0, off1,
                t0):
    """Blocks of ``BLOCK`` envs, each advanced through all substeps by one :func:`_step_block`."""
    n = state.shape[1]
    h = dt / n_sub
    for b in prange((n + BLOCK - 1) // BLOCK):
        lo = b * BLOCK
        _step_block(state, params, road0, road1, spool_cmd, herm, n_sub, h, lo, min(n, lo + BLOCK), out, unilateral,
                    literal_amp, off0, off1, t0)


_truck_step_serial, _truck_step_parallel = serial_and_parallel(_truck_step)
#: The small helpers IR-inlined even in the single env's copies: each is called from one place
#: (or is a one-line wrapper), so typing its body there costs less than compiling it on its own.
_ONE_INLINED = ("_packed_of", "_derived", "_static_tire_loads", "_herm_weights", "_eval_at", "_dot4", "_rk4_substep",
                "_rk4_stages", "_rk4_literal_substep")
#: This module's IR-inlined helpers (``inline="always"``), ``{name: dispatcher}``: what the
#: single env's and the vectorised kernel's copies below are made of.
_HELPERS = {name: f for name, f in list(globals().items())
            if isinstance(f, Dispatcher) and f.py_func.__module__ == __name__ and f.targetoptions.get("inline") == "always"}
#: :func:`_step_small` and the helpers it calls, compiled without numba-IR inlining
#: (``seat_env._jit.rebound_copies``): the single env's physics kernel, which compiles in a
#: fraction of the vectorised :func:`_step_block`'s time and steps one env as fast.
_ONE = rebound_copies(_HELPERS | {"_step_small": _step_small}, "_one", inline=_ONE_INLINED)
step_block_one = _ONE["_step_small"]
#: :data:`step_block_one` without the literal sweep's path (the same helpers' copies): the kernel of
#: every other excitation, whose first compile skips the literal sweep's substep. Called with
#: ``literal_amp > 0`` it would interpolate the knots instead: callers pick it only when the
#: excitation is not the literal sweep.
step_block_one_interpolated = rebound_copies(
    {"_step_small": _step_small}, "_one_interpolated",
    overrides={name: f for name, f in _ONE.items() if name != "_step_small"} | {"_literal_path": False})["_step_small"]
#: The helpers of :func:`_step_block` compiled as for the single env (``_ONE``'s), except that the
#: right-hand side :func:`_eval` is inlined by LLVM into its callers (``llvm_inline``), not by
#: numba: what the vectorised kernel needs (straight-line code in the loop over envs) at a
#: fraction of the compile time of numba's IR inlining.
_VEC = rebound_copies(_HELPERS, "_vec", inline=_ONE_INLINED, llvm_inline=("_eval",))
#: :func:`_step_block` without the literal sweep's path, over the :data:`_VEC` helpers: the
#: vectorised kernel of every other excitation (the default sweeps, the ISO road, the bump). Its
#: first compile skips the literal sweep's substep and numba's IR inlining of the right-hand side,
#: which took most of a vector env's first-use minute; it runs as fast as :func:`_step_block`, with
#: the same arithmetic. Like :data:`step_block_one_interpolated`, callers pick it only when the
#: excitation is not the literal sweep.
step_block_interpolated = rebound_copies({"_step_block": _step_block}, "_interpolated",
                                         overrides=_VEC | {"_literal_path": False})["_step_block"]
#: :func:`_eval` and :func:`_params_of` likewise (for code that evaluates one env at a time: resets).
eval_one, params_of_one = _ONE["_eval"], _ONE["_params_of"]
_HERM_CACHE: dict[tuple[int, float], np.ndarray] = {}


def hermite_table(n_sub: int, dt: float) -> np.ndarray:
    key = (int(n_sub), float(dt))
    table = _HERM_CACHE.get(key)
    if table is None:
        table = _HERM_CACHE[key] = stage_hermite_table(n_sub, dt)
    return table


def truck_step(state, params, road0, road1, spool_cmd, dt, n_sub, out=None, tire_contact="bilateral",
               literal_sweep=None):
    """Advance a batch of trucks by one control period ``dt`` (s), in place.

    RK4 with ``n_sub`` equal substeps; the spool command (m) is held over the period
    (zero-order hold); the road knots ``road0``/``road1`` — (4, N) arrays of
    ``(z_L, z_R, ż_L, ż_R)`` at the start and end of the period — are interpolated by cubic
    Hermite at every stage. After each substep the relief valve and spool stops are applied.
    ``out`` (9, N), if given, receives ``TRUCK_OUTPUT_NAMES`` at the end of the period.
    ``tire_contact``: ``"bilateral"`` (default, the chapter's law) or ``"unilateral"`` (see
    :func:`truck_rhs`). ``literal_sweep=(A, right_phase, t0)``: the road is instead the
    chapter's literal sweep ``z_L = A sin(ω(t)·t)``, ``z_R = A sin(ω(t)·t − right_phase)``
    (:class:`seat_env.road.RoadSweep` with ``mode="literal"``), evaluated exactly at every RK4
    node; ``t0`` (N,) the period's start times (s). Single envs are the case N = 1 of the
    same kernel.
    """
    unilateral = _is_unilateral(tire_contact)
    amp, t0 = literal_sweep_args(literal_sweep, state.shape[1])
    off1 = 0.0 if literal_sweep is None else float(literal_sweep[1])
    if out is None:
        out = np.empty((N_TRUCK_OUT, state.shape[1]))
    herm = hermite_table(n_sub, dt)
    compiled_step = _truck_step_parallel if state.shape[1] >= PARALLEL_MIN_N else _truck_step_serial
    compiled_step(state, params, road0, road1, spool_cmd, float(dt), int(n_sub), herm, out, unilateral, amp, 0.0, off1, t0)
    return out
