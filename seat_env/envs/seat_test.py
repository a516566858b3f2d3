"""``SeatEnv/SeatTest-v0``: the seat on a shaker rig (ISO 10326-1), as a Gymnasium env.

The seat with its servo-hydraulic actuator and end stops (:mod:`seat_env.dynamics.rig`) carries a
rigid load on a platform that moves with a seeded record of an input class
(:func:`seat_env.road.shaker.platform_acceleration`) — or, for the damping test, with a swept sine
(``input_class="sweep"``, :func:`damping_sweep`). The action is the truck tasks' (the normalised
spool command ``a·x_v,max``), the observation the truck tasks' entries with their names and
scales (the platform in the cab floor's place, ``x_hd = 0``) plus the seat's acceleration, and
``nominal_params()`` has the keys of the truck tasks', so the reference controllers
(``baselines``) drive the rig unchanged.

Per step ``info`` carries ``platform_accel`` and ``cushion_accel`` (m/s²) and the rig's other
signals; at the episode's end ``info["episode_metrics"]`` has ``seat_value`` (SEAT =
a_wS/a_wP, ``Wk``, :func:`seat_env.metrics.seat_value`), ``awk_platform``, ``awk_seat`` (m/s²),
``max_stroke`` (m) and ``end_stop_hits`` (rising edges of ``|stroke| ≥ stroke_limit``).

Reward (the rig is a test, not a benchmark task; the reward is there so that a learner can be
trained on it): ``r = 1/(1 + (a_wS(t)/a_ref)²)`` in (0, 1], with ``a_wS(t)`` the cushion
acceleration through the causal ``Wk`` filter (ISO 2631-1) and ``a_ref`` the class's target
r.m.s. (the sweep's acceleration cap on the damping sweep). An episode ends (truncated) at the
record's end; it terminates, with reward −1, only if the state is non-finite or the stroke
exceeds 1 m (non-physical: the end stops hold it near the stroke limit).
"""

from __future__ import annotations

import math
import types
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .._checks import check_finite
from ..dynamics.rig import N_RIG_OUT, N_RIG_STATE, RIG_SUBSTEPS, _rig_step, pack_rig, platform_knots
from ..metrics import end_stop_hits, seat_value
from ..metrics.weighting import CausalWeighting, frequency_weighted
from ..params import ModelParams, RigParams
from ..road.shaker import INPUT_CLASSES, TAPER_S, input_class, platform_acceleration
from .core import NONPHYSICAL_DISPLACEMENT, OBS_BOUND, TERMINATION_PENALTY
from .schema import OBSERVATIONS, scale_of

__all__ = ["SeatTestEnv", "RIG_ID", "RIG_LOADS", "BODY_LOADS", "LOADS", "SWEEP", "RIG_DT", "DEFAULT_DURATION",
           "SWEEP_BAND_HZ", "SWEEP_DISPLACEMENT", "SWEEP_MAX_ACCEL", "damping_sweep", "RIG_INFO_KEYS"]

#: The rig's registered id.
RIG_ID = "SeatEnv/SeatTest-v0"
#: Rigid loads on the cushion (kg): the inert masses of ISO 10326-1's damping test as
#: docs/seat-test.md states them, 75 kg (60 kg for active suspensions).
RIG_LOADS = {"rigid_75": 75.0, "rigid_60": 60.0}
#: Seated-body loads the rig will take once a body model with cited parameters exists.
BODY_LOADS = ("body_light", "body_heavy")
LOADS = tuple(RIG_LOADS) + BODY_LOADS
#: ``input_class`` of the damping test's swept sine (:func:`damping_sweep`).
SWEEP = "sweep"
#: Control period and record sampling period (s): the truck tasks' 1 kHz, the class generator's rate.
RIG_DT = 1e-3
#: Default record length (s): the length at which the class generator's r.m.s. is checked to
#: ±5 % (docs/seat-test.md). Shorter records are for quick looks.
DEFAULT_DURATION = 60.0
#: The damping sweep's band (Hz): it brackets the chapter's seat resonance (about 0.45 Hz with
#: 75 kg on the 1 kN/m, 0.4 kN·s/m suspension) and its isolation up to 5 Hz — the usual
#: 0.5–5 Hz would start above that resonance.
SWEEP_BAND_HZ = (0.2, 5.0)
#: The sweep's platform displacement amplitude (m) at low frequency ...
SWEEP_DISPLACEMENT = 0.02
#: ... and its acceleration amplitude cap (m/s²) above ``√(cap/X)/2π`` ≈ 1.6 Hz (a choice of
#: this rig: ISO 10326-1's damping-test amplitude is not in seat_env's sources).
SWEEP_MAX_ACCEL = 2.0
#: Keys of every step's ``info`` (floats, SI; ``end_stop`` a bool).
RIG_INFO_KEYS = ("t", "platform_accel", "cushion_accel", "x_h", "xdot_h", "floor_position", "floor_vel", "stroke",
                 "actuator_force", "end_stop_force", "load_pressure", "spool_position", "action_applied",
                 "action_clipped", "end_stop")

# The truck tasks' observation entries (names, units, scales), then the seat's acceleration.
_TRUCK_ENTRIES = [e for e in OBSERVATIONS if "truck" in e.scale and not e.full_state]
_SEAT_ACCEL = ("xddot_h", "m/s^2", "seat (cushion) acceleration", 10.0)
_ZERO_REFERENCE = ("x_hd", "xdot_hd", "xddot_hd")


def damping_sweep(duration: float, fs: float = 1.0 / RIG_DT) -> np.ndarray:
    """The damping test's platform acceleration (m/s²): an exponential sine sweep over
    :data:`SWEEP_BAND_HZ` in ``duration`` s, amplitude ``min((2πf)² X, a_max)`` at its
    instantaneous frequency ``f`` (X = :data:`SWEEP_DISPLACEMENT`, a_max = :data:`SWEEP_MAX_ACCEL`),
    with the input classes' raised-cosine tapers at both ends."""
    d = check_finite("duration", duration)
    if d <= 2 * TAPER_S:
        raise ValueError(f"duration must be > {2 * TAPER_S} s (the two tapers), got {duration!r}")
    f0, f1 = SWEEP_BAND_HZ
    t = np.arange(int(round(d * fs))) / fs
    rate = math.log(f1 / f0) / d
    f = f0 * np.exp(rate * t)
    phase = 2 * math.pi * f0 * np.expm1(rate * t) / rate
    a = np.minimum((2 * math.pi * f) ** 2 * SWEEP_DISPLACEMENT, SWEEP_MAX_ACCEL) * np.sin(phase)
    k = int(round(TAPER_S * fs))
    ramp = 0.5 * (1.0 - np.cos(np.pi * np.arange(k) / k))
    a[:k] *= ramp
    a[a.size - k:] *= ramp[::-1]
    return a


def _load_mass(load: Any, params: ModelParams) -> float:
    """The rigid load (kg) of a ``load`` name or a mass in kg, checked against the model's range."""
    lo, hi = params.seat.mass_min, params.seat.mass_max
    if isinstance(load, str):
        if load in BODY_LOADS:
            raise ValueError(f"load {load!r}: the seated-body loads {BODY_LOADS} are not built yet (no body model "
                             f"with cited parameters); use one of {tuple(RIG_LOADS)} or a rigid mass in kg")
        if load not in RIG_LOADS:
            raise ValueError(f"unknown load {load!r}; known: {tuple(RIG_LOADS)} (or a rigid mass in kg)")
        m = RIG_LOADS[load]
    else:
        m = check_finite("load", load)
    if not lo <= m <= hi:
        raise ValueError(f"load {load!r}: {m} kg is outside the seat model's validity, the chapter's "
                         f"seat-mass range {lo}-{hi} kg (SeatParams.mass_min/mass_max)")
    return m


class SeatTestEnv(gym.Env):
    """The shaker rig (module docstring).

    Parameters
    ----------
    input_class : an input class of :data:`seat_env.road.shaker.INPUT_CLASSES` (``"EM6"``), or
        ``"sweep"`` (the damping test's swept sine, the same for every seed).
    load : ``"rigid_75"`` (default), ``"rigid_60"`` or a rigid mass in kg within the seat model's
        50–100 kg; ``"body_light"``/``"body_heavy"`` are refused (not built yet).
    episode_duration : record length in s (default 60).
    params : the seat's and the actuator's :class:`~seat_env.params.ModelParams` (the truck's
        default); ``rig`` the end stops' :class:`~seat_env.params.RigParams`.
    n_substeps : RK4 substeps per 1 ms period (default :data:`seat_env.dynamics.rig.RIG_SUBSTEPS`).

    ``reset(seed=s)`` draws the class's record ``platform_acceleration(input_class,
    episode_duration + 1 ms, 1000, seed=s)``; a reset without a seed draws the next record's seed
    from the env's generator.
    """

    metadata = {"render_modes": [], "render_fps": 1.0 / RIG_DT}

    def __init__(self, input_class: str = "EM6", load: Any = "rigid_75", episode_duration: float = DEFAULT_DURATION,
                 params: ModelParams | None = None, rig: RigParams | None = None, n_substeps: int = RIG_SUBSTEPS,
                 render_mode: str | None = None):
        if render_mode is not None:
            raise ValueError(f"render_mode: the rig renders nothing, got {render_mode!r}")
        if not isinstance(input_class, str) or (input_class != SWEEP and input_class not in INPUT_CLASSES):
            raise ValueError(f"unknown input_class {input_class!r}; known: {', '.join(INPUT_CLASSES)} or {SWEEP!r}")
        params = ModelParams() if params is None else params
        if not isinstance(params, ModelParams):
            raise ValueError(f"params must be a seat_env.params.ModelParams, got {type(params).__name__}")
        rig = RigParams() if rig is None else rig
        if not isinstance(rig, RigParams):
            raise ValueError(f"rig must be a seat_env.params.RigParams, got {type(rig).__name__}")
        duration = check_finite("episode_duration", episode_duration)
        if duration <= 2 * TAPER_S:
            raise ValueError(f"episode_duration must be > {2 * TAPER_S} s (the record's two tapers), "
                             f"got {episode_duration!r}")
        if isinstance(n_substeps, bool) or not isinstance(n_substeps, (int, np.integer)) or n_substeps < 1:
            raise ValueError(f"n_substeps must be an int >= 1, got {n_substeps!r}")
        self.input_class = input_class
        self.load = load
        self.load_mass = _load_mass(load, params)
        self.params, self.rig = params, rig
        self.episode_duration = duration
        self.n_steps = int(round(duration / RIG_DT))
        self.n_sub = int(n_substeps)
        self.dt = RIG_DT
        self._col = np.ascontiguousarray(pack_rig(params, rig, self.load_mass)[:, None])
        self.spool_travel = params.hydraulic.spool_travel
        self.stroke_limit = params.seat.stroke_limit
        self.a_ref = SWEEP_MAX_ACCEL if input_class == SWEEP else input_class_rms(input_class)
        ns = types.SimpleNamespace(params=params, model="truck", excitation_kwargs={})
        self.observation_names = [e.name for e in _TRUCK_ENTRIES] + [_SEAT_ACCEL[0]]
        self.observation_units = [e.unit for e in _TRUCK_ENTRIES] + [_SEAT_ACCEL[1]]
        self.obs_scale = np.array([scale_of(e, ns) for e in _TRUCK_ENTRIES] + [_SEAT_ACCEL[3]])
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (len(self.obs_scale),), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self._wk = CausalWeighting("Wk", 1.0 / RIG_DT, 1)
        self.state = np.zeros((N_RIG_STATE, 1))
        self.out = np.zeros((N_RIG_OUT, 1))
        self._knots = np.zeros((4, 1))
        self._u = np.zeros(1)
        self._one = np.zeros(1)
        self._seeded = False
        self._k = 0

    # ------------------------------------------------------------------ episode
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options:
            raise ValueError(f"reset options are not supported, got {sorted(options)}")
        if seed is None:
            seed = int(self.np_random.integers(2**63 - 1))
        n = self.n_steps + 1
        if self.input_class == SWEEP:
            a = damping_sweep(n * RIG_DT)
        else:
            a = platform_acceleration(self.input_class, n * RIG_DT, 1.0 / RIG_DT, seed=seed)
        self.record_seed = seed
        self.platform_accel = a
        self._z, self._v = platform_knots(a, RIG_DT)
        self.cushion = np.zeros(n)
        self.strokes = np.zeros(n)
        self.state[:, 0] = (self._z[0], self._v[0], 0.0, 0.0)  # at rest on the platform, P_L = 0, spool centred
        self.cushion[0] = a[0]
        self.out[:, 0] = (a[0], self._z[0], self._v[0], a[0], 0.0, 0.0, 0.0)
        self._wk.reset()
        self._k = 0
        self._prev_action = 0.0
        info = {"nominal_params": self.nominal_params(), "true_params": self.params.as_dict(),
                "load_mass": self.load_mass, "record_seed": seed}
        return self._observe(), info

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.size != 1 or a.dtype.kind not in "fiu":
            raise ValueError(f"action must have shape (1,), got {np.shape(action)}")
        v = float(a.reshape(-1)[0])
        if not math.isfinite(v):
            raise ValueError(f"action must be finite, got {v!r} (the state is unchanged)")
        if self._k >= self.n_steps:
            raise RuntimeError("step() after the episode ended: call reset()")
        applied = min(max(v, -1.0), 1.0)
        k = self._k
        kn = self._knots
        kn[0, 0], kn[1, 0], kn[2, 0], kn[3, 0] = self._z[k], self._v[k], self.platform_accel[k], self.platform_accel[k + 1]
        self._u[0] = applied * self.spool_travel
        # the compiled step itself: the arrays are the env's own, checked once at construction
        _rig_step(self.state, self._col, kn, self._u, self.dt, self.n_sub, self.out)
        self._k = k = k + 1
        self._prev_action = applied
        o = self.out[:, 0]
        cushion, stroke = float(o[0]), float(o[4])
        self.cushion[k] = cushion
        self.strokes[k] = stroke
        self._one[0] = cushion
        aw = float(self._wk.step(self._one)[0])
        s = self.state[:, 0]
        x_h, xdot_h, p_l, x_v = s.tolist()
        bad = not math.isfinite(cushion + x_h + xdot_h + p_l + x_v) or abs(stroke) > NONPHYSICAL_DISPLACEMENT
        terminated = bool(bad)
        truncated = (not terminated) and k >= self.n_steps
        reward = TERMINATION_PENALTY if terminated else 1.0 / (1.0 + (aw / self.a_ref) ** 2)
        info = {"t": k * self.dt, "platform_accel": float(o[3]), "cushion_accel": cushion, "x_h": x_h,
                "xdot_h": xdot_h, "floor_position": float(o[1]), "floor_vel": float(o[2]), "stroke": stroke,
                "actuator_force": float(o[5]), "end_stop_force": float(o[6]), "load_pressure": p_l,
                "spool_position": x_v, "action_applied": applied, "action_clipped": applied != v,
                "end_stop": abs(stroke) >= self.stroke_limit}
        if terminated or truncated:
            info["episode_metrics"] = self.episode_metrics()
        obs = self._observe()
        if terminated:  # keep the observation in the Box whatever the state
            obs = np.nan_to_num(obs, nan=0.0)
        return obs, float(reward), terminated, truncated, info

    def episode_metrics(self) -> dict[str, float]:
        """SEAT and its parts over the record so far (module docstring)."""
        k = self._k + 1
        p, c = self.platform_accel[:k], self.cushion[:k]
        fs = 1.0 / self.dt
        awk_p = math.sqrt(float(np.mean(frequency_weighted(p, fs, "Wk", method="fft") ** 2)))
        awk_s = math.sqrt(float(np.mean(frequency_weighted(c, fs, "Wk", method="fft") ** 2)))
        return {"seat_value": seat_value(p, c, fs), "awk_platform": awk_p, "awk_seat": awk_s,
                "max_stroke": float(np.max(np.abs(self.strokes[:k]))),
                "end_stop_hits": float(end_stop_hits(self.strokes[:k], self.stroke_limit))}

    def _observe(self) -> np.ndarray:
        s, o = self.state[:, 0], self.out[:, 0]
        values = {"x_h": s[0], "xdot_h": s[1], "x_hd": 0.0, "xdot_hd": 0.0, "xddot_hd": 0.0, "x_s": o[1],
                  "xdot_s": o[2], "xddot_s": o[3], "stroke": o[4], "load_pressure": s[2], "spool_position": s[3],
                  "prev_action": self._prev_action, "xddot_h": o[0]}
        raw = np.array([values[n] for n in self.observation_names])
        return np.clip(raw / self.obs_scale, -OBS_BOUND, OBS_BOUND).astype(np.float32)

    # ------------------------------------------------------------------ what controllers may know
    def nominal_params(self) -> dict[str, Any]:
        """What a seat controller may know, with the keys of the truck tasks' ``nominal_params``
        (``seat_env.envs.core.SeatSimulation.nominal_params``); ``model`` is ``"rig"``."""
        seat, h = self.params.seat, self.params.hydraulic
        m_es = math.sqrt(seat.mass_min * seat.mass_max)  # chapter sec. 4.2: m_hes = (m_min m_max)^1/2
        return {
            "model": "rig",
            "dt": self.dt,
            "episode_duration": self.episode_duration,
            "action_scale": self.spool_travel,
            "action_unit": "m (spool position command)",
            "max_force": h.max_force,
            "seat_force_law": "nonlinear",
            "m_h_min": seat.mass_min,
            "m_h_max": seat.mass_max,
            "m_hes": m_es,
            "b_es": 1.0 / m_es,
            "gain_margin": math.sqrt(seat.mass_max / seat.mass_min),  # chapter eq. (15): beta
            "seat": {"k1": seat.k1, "k2": seat.k2, "c1": seat.c1, "c2": seat.c2, "lateral_offset": 0.0,
                     "stroke_limit": seat.stroke_limit},
            "bounds": {"seat.mass": (seat.mass_min, seat.mass_max)},
            "reference": "zero",
            "observation_names": list(self.observation_names),
            "observation_units": list(self.observation_units),
            "observation_scales": [float(x) for x in self.obs_scale],
            "sensor_noise_std": None,
            "action_delay": 0,
            "hydraulic": {"piston_area": h.piston_area, "supply_pressure": h.supply_pressure, "alpha": h.alpha,
                          "beta": h.beta, "gamma": h.gamma, "spool_time_constant": h.spool_time_constant,
                          "spool_travel": h.spool_travel, "relief_pressure": h.relief_pressure},
        }


def input_class_rms(name: str) -> float:
    """The class's target unweighted r.m.s. (m/s²)."""
    return input_class(name).rms
