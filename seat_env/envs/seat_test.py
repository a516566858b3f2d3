"""``SeatEnv/SeatTest-v0``: the seat on a shaker rig (ISO 10326-1), as a Gymnasium env.

The seat with its servo-hydraulic actuator and end stops (:mod:`seat_env.dynamics.rig`) carries a
rigid load on a platform that moves with a seeded record of an input class
(:func:`seat_env.road.shaker.platform_acceleration`) — or, for the damping test, with a swept sine
(``input_class="sweep"``, :func:`damping_sweep`). The action is the truck tasks' (the normalised
spool command ``a·x_v,max``), the observation the truck tasks' entries with their names and
scales (the platform in the cab floor's place, ``x_hd = 0``) plus the seat's acceleration
(``observation="truck"``: the truck tasks' entries alone, so that a policy trained on a truck
task drives the rig unchanged), and ``nominal_params()`` has the keys of the truck tasks', so
the reference controllers (``baselines``) drive the rig unchanged.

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
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .._checks import check_finite, lean_action, spool_commands
from .._jit import entry_point, kernel
from .._views import IndependentCopy, ViewOwner
from ..dynamics.rig import (N_RIG_OUT, N_RIG_STATE, RIG_OUTPUT_NAMES, RIG_STATE_NAMES, RIG_SUBSTEPS, _rig_step,
                            pack_rig, platform_knots)
from ..metrics._kernels import sos_filter_into
from ..metrics import end_stop_hits, seat_value_parts
from ..metrics.weighting import CausalWeighting
from ..params import ModelParams, RigParams
from ..road.shaker import INPUT_CLASSES, TAPER_S, input_class, platform_acceleration
from .core import NONPHYSICAL_DISPLACEMENT, OBS_BOUND, TERMINATION_PENALTY
from .schema import OBSERVATIONS, scale_of
from .vector import _mask, _vector_info, fresh_seeds, reset_seeds

__all__ = ["SeatTestEnv", "SeatTestVectorEnv", "RIG_ID", "RIG_LOADS", "BODY_LOADS", "LOADS", "SWEEP", "RIG_DT", "DEFAULT_DURATION",
           "SWEEP_BAND_HZ", "SWEEP_DISPLACEMENT", "SWEEP_MAX_ACCEL", "damping_sweep", "RIG_INFO_KEYS",
           "RIG_OBSERVATIONS"]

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
#: The rig's observation layouts: ``"rig"`` (default) the truck tasks' entries then the seat's
#: acceleration; ``"truck"`` the truck tasks' entries alone (a truck-task policy's input).
RIG_OBSERVATIONS = {"rig": True, "truck": False}  # layout -> the seat's acceleration observed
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


# Where each observation entry and each info key comes from: a row of the kernel's state
# (RIG_STATE_NAMES) or output (RIG_OUTPUT_NAMES), the held action, or zero (the rig's reference).
_SIGNALS = (*RIG_STATE_NAMES, *RIG_OUTPUT_NAMES, "prev_action", "zero")
_OBS_SIGNAL = {"x_s": "platform_pos", "xdot_s": "platform_vel", "xddot_s": "platform_accel", "xddot_h": "cushion_accel",
               **{name: "zero" for name in _ZERO_REFERENCE}}
_INFO_SIGNAL = {"platform_accel": "platform_accel", "cushion_accel": "cushion_accel", "x_h": "x_h", "xdot_h": "xdot_h",
                "floor_position": "platform_pos", "floor_vel": "platform_vel", "stroke": "stroke",
                "actuator_force": "actuator_force", "end_stop_force": "end_stop_force",
                "load_pressure": "load_pressure", "spool_position": "spool_position", "action_applied": "prev_action"}
_ROW = {name: i for i, name in enumerate(_SIGNALS)}
_INFO_ROWS = tuple((key, _ROW[src]) for key, src in _INFO_SIGNAL.items())
_INFO_TEMPLATE = dict.fromkeys(RIG_INFO_KEYS)


@kernel(python=True, nrt=False, error_model="numpy")
def _rig_env_step(state, params, knots, spool_cmd, dt, n_sub, out, z, v, a, k, applied, spool_travel,
                  cushion, strokes, sos, zi, aw, a_ref, n_steps, nonphysical, penalty, reward, terminated, truncated,
                  sig, obs_rows, obs_scale, obs_bound, obs):
    """One control period of every rig and its bookkeeping, in place: the platform knots of each
    rig's period ``k`` (held at its last period past the record's end), the kernel's step, the
    records, the causal Wk-weighted cushion acceleration ``aw``, the reward, the end flags, the
    signals ``sig`` and the observations ``obs`` (:func:`_rig_observe`)."""
    n = state.shape[1]
    for i in range(n):
        j = min(k[i], n_steps - 1)
        knots[0, i], knots[1, i], knots[2, i], knots[3, i] = z[i, j], v[i, j], a[i, j], a[i, j + 1]
        spool_cmd[i] = applied[i] * spool_travel
    _rig_step(state, params, knots, spool_cmd, dt, n_sub, out)
    sos_filter_into(sos, zi, out[0], aw)
    for i in range(n):
        j = min(k[i], n_steps - 1) + 1
        k[i] = j
        c, s = out[0, i], out[4, i]
        cushion[i, j], strokes[i, j] = c, s
        finite = np.isfinite(c) and np.isfinite(state[0, i]) and np.isfinite(state[1, i]) \
            and np.isfinite(state[2, i]) and np.isfinite(state[3, i])
        bad = not finite or abs(s) > nonphysical
        terminated[i] = bad
        truncated[i] = (not bad) and j >= n_steps
        reward[i] = penalty if bad else 1.0 / (1.0 + (aw[i] / a_ref) ** 2)
    _rig_observe(state, out, applied, terminated, sig, obs_rows, obs_scale, obs_bound, obs)


@kernel(python=True, error_model="numpy")
def _rig_observe(state, out, applied, terminated, sig, obs_rows, obs_scale, obs_bound, obs):
    """Every rig's signals (the rows of ``_SIGNALS``: its state, its outputs, the held action; the
    last row, zero, untouched) into ``sig``, and its observation, each entry its signal over its
    scale clipped to ±``obs_bound``, into ``obs``; a terminated rig's NaN entries read 0 (so the
    observation stays in its Box whatever the state)."""
    n_state, n_out = state.shape[0], out.shape[0]
    for i in range(state.shape[1]):
        for r in range(n_state):
            sig[r, i] = state[r, i]
        for r in range(n_out):
            sig[n_state + r, i] = out[r, i]
        sig[n_state + n_out, i] = applied[i]
        for m in range(obs_rows.shape[0]):
            x = sig[obs_rows[m], i] / obs_scale[m]
            if x != x:
                obs[i, m] = 0.0 if terminated[i] else x
            else:
                obs[i, m] = min(max(x, -obs_bound), obs_bound)


class _Rigs(ViewOwner):
    """``n`` rigs of one configuration (the :class:`SeatTestEnv` parameters), stepped together by
    the batched kernel: what the single and the vector env are shells around. Row ``j`` of the
    records (``platform_accel``, ``cushion``, ``strokes``; m/s², m) is rig ``j``'s episode.
    Copies and pickles are independent and step bit-identically (the fused step's bound
    arguments rebuilt on the copy: :class:`seat_env._views.ViewOwner`)."""

    _VIEWS = ("_args", "_step_entry")

    def __init__(self, n: int, input_class: str, load: Any, episode_duration: float, params: ModelParams | None,
                 rig: RigParams | None, n_substeps: int, observation: str):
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
        if not isinstance(observation, str) or observation not in RIG_OBSERVATIONS:
            raise ValueError(f"unknown observation {observation!r}; known: {tuple(RIG_OBSERVATIONS)}")
        self.n = n
        self.input_class, self.load, self.observation = input_class, load, observation
        self.load_mass = _load_mass(load, params)
        self.params, self.rig = params, rig
        self.episode_duration = duration
        self.n_steps = int(round(duration / RIG_DT))
        self.n_sub = int(n_substeps)
        self.dt = RIG_DT
        self._col = np.ascontiguousarray(np.repeat(pack_rig(params, rig, self.load_mass)[:, None], n, axis=1))
        self.spool_travel = params.hydraulic.spool_travel
        self.stroke_limit = params.seat.stroke_limit
        self.a_ref = SWEEP_MAX_ACCEL if input_class == SWEEP else input_class_rms(input_class)
        ns = types.SimpleNamespace(params=params, model="truck", excitation_kwargs={})
        accel = RIG_OBSERVATIONS[observation]
        self.observation_names = [e.name for e in _TRUCK_ENTRIES] + [_SEAT_ACCEL[0]] * accel
        self.observation_units = [e.unit for e in _TRUCK_ENTRIES] + [_SEAT_ACCEL[1]] * accel
        self.obs_scale = np.array([scale_of(e, ns) for e in _TRUCK_ENTRIES] + [_SEAT_ACCEL[3]] * accel)
        self._wk = CausalWeighting("Wk", 1.0 / RIG_DT, n)
        self.state = np.zeros((N_RIG_STATE, n))
        self.out = np.zeros((N_RIG_OUT, n))
        self._knots = np.zeros((4, n))
        self._u = np.zeros(n)
        records = (n, self.n_steps + 1)
        self.platform_accel, self._z, self._v = np.zeros(records), np.zeros(records), np.zeros(records)
        self.cushion, self.strokes = np.zeros(records), np.zeros(records)
        self.k = np.zeros(n, dtype=np.int64)
        self.prev_action = np.zeros(n)
        self.record_seed: list[int | None] = [None] * n
        self._clipped = np.zeros(n, dtype=bool)
        self._aw, self._reward = np.zeros(n), np.zeros(n)
        self._term, self._trunc = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        self._signals = np.zeros((len(_SIGNALS), n))  # the rows of _SIGNALS ("zero" stays 0)
        self._obs_rows = np.array([_ROW[_OBS_SIGNAL.get(name, name)] for name in self.observation_names])
        self._obs = np.zeros((n, len(self.observation_names)), dtype=np.float32)
        self._none_terminated = np.zeros(n, dtype=bool)  # the terminated flags observe() passes: NaN stays NaN
        self._bind_views()

    def _bind_views(self) -> None:
        self._args = (self.state, self._col, self._knots, self._u, self.dt, self.n_sub, self.out, self._z, self._v,
                      self.platform_accel, self.k, self.prev_action, self.spool_travel, self.cushion, self.strokes,
                      self._wk._sos, self._wk.zi, self._aw, self.a_ref, self.n_steps, NONPHYSICAL_DISPLACEMENT,
                      TERMINATION_PENALTY, self._reward, self._term, self._trunc, self._signals, self._obs_rows,
                      self.obs_scale, OBS_BOUND, self._obs)
        self._step_entry = None  # the fused step's compiled entry for these arrays, found at the first step

    def reset_rows(self, rows: Any, seeds: Any) -> None:
        """Rigs ``rows`` at rest on the platform at the start of the class's record ``seeds[i]``."""
        mask = np.zeros(self.n, dtype=bool)
        for j, seed in zip(rows, seeds):
            if self.input_class == SWEEP:
                a = damping_sweep((self.n_steps + 1) * RIG_DT)
            else:
                a = platform_acceleration(self.input_class, (self.n_steps + 1) * RIG_DT, 1.0 / RIG_DT, seed=int(seed))
            self.record_seed[j] = int(seed)
            self.platform_accel[j] = a
            self._z[j], self._v[j] = platform_knots(a, RIG_DT)
            self.cushion[j] = 0.0
            self.strokes[j] = 0.0
            self.state[:, j] = (self._z[j, 0], self._v[j, 0], 0.0, 0.0)  # at rest, P_L = 0, spool centred
            self.cushion[j, 0] = a[0]
            self.out[:, j] = (a[0], self._z[j, 0], self._v[j, 0], a[0], 0.0, 0.0, 0.0)
            self.k[j] = 0
            self.prev_action[j] = 0.0
            mask[j] = True
        self._wk.reset(mask)

    def step(self, applied: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every rig one period with the spool commands ``applied`` (normalised, in [-1, 1]):
        ``(obs, reward, terminated, truncated)``, all four this object's buffers. A rig past its
        record's end is stepped on its last period (its shell resets it before it is read)."""
        self.prev_action[:] = applied
        self._step()
        return self._obs, self._reward, self._term, self._trunc

    def step_one(self, applied: float, clipped: bool) -> tuple[float, bool, bool]:
        """:meth:`step` of a single rig (``n`` = 1) with its command already checked
        (``seat_env._checks.lean_action``): ``(reward, terminated, truncated)``; the observation is
        ``_obs[0]``, the info :meth:`info_row`."""
        self.prev_action[0] = applied
        self._clipped[0] = clipped
        self._step()
        return float(self._reward[0]), bool(self._term[0]), bool(self._trunc[0])

    def _step(self) -> None:
        """The fused step of every rig, called through its compiled entry for this object's
        arrays (:func:`seat_env._jit.entry_point`; found at the first step)."""
        step = self._step_entry
        if step is None:
            step = self._step_entry = entry_point(_rig_env_step, self._args)
        step(*self._args)

    def info_arrays(self) -> dict[str, np.ndarray]:
        """The step's :data:`RIG_INFO_KEYS`, one array of ``n`` each (after :meth:`step`)."""
        sig = self._signals
        info = {"t": self.k * self.dt, **{key: sig[_ROW[src]].copy() for key, src in _INFO_SIGNAL.items()},
                "action_clipped": self._clipped.copy(), "end_stop": np.abs(self.out[4]) >= self.stroke_limit}
        return {key: info[key] for key in RIG_INFO_KEYS}

    def info_row(self, j: int) -> dict[str, Any]:
        """:meth:`info_arrays` of rig ``j`` as Python numbers (the single env's ``info``)."""
        sig = self._signals[:, j].tolist()
        info = _INFO_TEMPLATE.copy()  # every key in order: none hashed or inserted per step
        info["t"] = int(self.k[j]) * self.dt
        for key, row in _INFO_ROWS:
            info[key] = sig[row]
        info["action_clipped"] = bool(self._clipped[j])
        info["end_stop"] = abs(sig[_ROW["stroke"]]) >= self.stroke_limit
        return info

    def observe(self) -> np.ndarray:
        """``(n, n_obs)`` float32 observations of every rig (a new array), from the signals of
        its state now (which the next ``info`` reads): a reset's; a step computes its own."""
        _rig_observe(self.state, self.out, self.prev_action, self._none_terminated, self._signals, self._obs_rows,
                     self.obs_scale, OBS_BOUND, self._obs)
        return self._obs.copy()

    def metrics(self, j: int) -> dict[str, float]:
        """SEAT and its parts over rig ``j``'s record so far (module docstring)."""
        k = int(self.k[j]) + 1
        p, c = self.platform_accel[j, :k], self.cushion[j, :k]
        return {**seat_value_parts(p, c, 1.0 / self.dt),
                "max_stroke": float(np.max(np.abs(self.strokes[j, :k]))),
                "end_stop_hits": float(end_stop_hits(self.strokes[j, :k], self.stroke_limit))}

    def commands(self, action: Any) -> np.ndarray:
        """The actions as finite spool commands clipped to [-1, 1], read as the truck envs read
        theirs (:func:`seat_env._checks.spool_commands`); remembers which were clipped."""
        applied, self._clipped[:] = spool_commands(action, self.n)
        return applied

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


_PARAMETERS_DOC = """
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
    observation : ``"rig"`` (default) or ``"truck"`` (:data:`RIG_OBSERVATIONS`).
"""


class SeatTestEnv(IndependentCopy, gym.Env):
    """The shaker rig (module docstring): one rig of :class:`_Rigs`.
    {parameters}
    ``reset(seed=s)`` draws the class's record ``platform_acceleration(input_class,
    episode_duration + 1 ms, 1000, seed=s)``; a reset without a seed draws the next record's seed
    from the env's generator.
    """

    metadata = {"render_modes": [], "render_fps": 1.0 / RIG_DT}

    def __init__(self, input_class: str = "EM6", load: Any = "rigid_75", episode_duration: float = DEFAULT_DURATION,
                 params: ModelParams | None = None, rig: RigParams | None = None, n_substeps: int = RIG_SUBSTEPS,
                 render_mode: str | None = None, observation: str = "rig"):
        if render_mode is not None:
            raise ValueError(f"render_mode: the rig renders nothing, got {render_mode!r}")
        self._rigs = r = _Rigs(1, input_class, load, episode_duration, params, rig, n_substeps, observation)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (len(r.obs_scale),), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self._started = False

    @property
    def platform_accel(self) -> np.ndarray:
        """The episode's platform acceleration record (m/s²)."""
        return self._rigs.platform_accel[0]

    @property
    def cushion(self) -> np.ndarray:
        """The cushion (seat) acceleration record so far (m/s²; zeros after it)."""
        return self._rigs.cushion[0]

    @property
    def record_seed(self) -> int | None:
        return self._rigs.record_seed[0]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options:
            raise ValueError(f"reset options are not supported, got {sorted(options)}")
        if seed is None:
            seed = int(self.np_random.integers(2**63 - 1))
        self._rigs.reset_rows([0], [seed])
        self._started = True
        info = {"nominal_params": self.nominal_params(), "true_params": self.params.as_dict(),
                "load_mass": self.load_mass, "record_seed": seed}
        return self._rigs.observe()[0], info

    def step(self, action):
        r = self._rigs
        lean = lean_action(action)
        if lean is None:  # converted, or refused naming it
            v, clipped = float(r.commands(action)[0]), bool(r._clipped[0])
        else:
            v, clipped = lean
        if not self._started or r.k[0] >= r.n_steps:
            raise RuntimeError("step() before reset() or after the episode ended: call reset()")
        reward, term, trunc = r.step_one(v, clipped)
        info = r.info_row(0)
        if term or trunc:
            info["episode_metrics"] = r.metrics(0)
        return r._obs[0].copy(), reward, term, trunc, info

    def episode_metrics(self) -> dict[str, float]:
        """SEAT and its parts over the record so far (module docstring)."""
        return self._rigs.metrics(0)

    def nominal_params(self) -> dict[str, Any]:
        """What a seat controller may know (:meth:`_Rigs.nominal_params`)."""
        return self._rigs.nominal_params()


class SeatTestVectorEnv(IndependentCopy, VectorEnv):
    """``num_envs`` rigs in one batched kernel call, with Gymnasium's next-step autoreset (an env
    that ended is reset by the next ``step``, which ignores its action and returns its first
    observation with reward 0); env ``i`` steps exactly as a :class:`SeatTestEnv` reset with the
    same record seed. ``reset(seed=s)`` gives env ``i`` the record seed ``s + i`` (a list: one per
    env); later records' seeds come from the env's generator, ``reset()`` without a seed
    included. ``info`` holds every step key of :data:`RIG_INFO_KEYS` per env, ``episode_metrics``
    (masked ``_episode_metrics``) for the envs whose episode ended, and the single rig's reset info
    (``nominal_params``, ``true_params``, ``load_mass``, ``record_seed``, masked) for the envs the
    step reset.
    {parameters}
    """

    metadata = {"render_modes": [], "render_fps": 1.0 / RIG_DT, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, input_class: str = "EM6", load: Any = "rigid_75",
                 episode_duration: float = DEFAULT_DURATION, params: ModelParams | None = None,
                 rig: RigParams | None = None, n_substeps: int = RIG_SUBSTEPS, render_mode: str | None = None,
                 observation: str = "rig"):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError(f"render_mode: the rig renders nothing, got {render_mode!r}")
        self.num_envs = int(num_envs)
        self._rigs = _Rigs(self.num_envs, input_class, load, episode_duration, params, rig, n_substeps, observation)
        self.single_observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (len(self._rigs.obs_scale),), np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._rngs: list[np.random.Generator] | None = None  # each env's record-seed generator, from its first reset
        self._started = False

    def reset(self, *, seed: int | Sequence[int] | None = None, options: dict | None = None):
        if options:
            raise ValueError(f"reset options are not supported, got {sorted(options)}")
        n = self.num_envs
        if seed is not None:
            seeds = reset_seeds(seed, n)
            # env i's generator is a single env's after reset(seed=seeds[i]): its later records alike
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        elif self._rngs is None:
            seeds = fresh_seeds(n)
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        else:  # as a single env's reset() after its seeded one: the next seed from its generator
            seeds = [int(g.integers(2**63 - 1)) for g in self._rngs]
        rows = np.arange(n)
        self._rigs.reset_rows(rows, seeds)
        self._autoreset[:] = False
        self._started = True
        info: dict[str, Any] = {}
        self._add_reset_info(info, rows, seeds)
        return self._rigs.observe(), info

    def _add_reset_info(self, info: dict[str, Any], rows: np.ndarray, seeds: Sequence[int]) -> None:
        """The single rig's reset info of envs ``rows`` (record seeds ``seeds``), in the vector layout."""
        n = self.num_envs
        mask = _mask(rows, n)
        record_seed = np.zeros(n, dtype=np.int64)
        record_seed[rows] = seeds
        info.update({"nominal_params": _vector_info([self._rigs.nominal_params()], rows, n), "_nominal_params": mask,
                     "true_params": _vector_info([self._rigs.params.as_dict()], rows, n), "_true_params": mask.copy(),
                     "load_mass": np.full(n, self._rigs.load_mass), "_load_mass": mask.copy(),
                     "record_seed": record_seed, "_record_seed": mask.copy()})

    def step(self, actions):
        if not self._started:
            raise RuntimeError("step() before reset()")
        r, n = self._rigs, self.num_envs
        applied = r.commands(actions)
        again = np.flatnonzero(self._autoreset)
        applied[again] = 0.0
        obs, reward, terminated, truncated = (x.copy() for x in r.step(applied))
        live = np.flatnonzero(~self._autoreset)
        ended = live[(terminated | truncated)[live]]
        info: dict[str, Any] = {}
        masks = np.zeros((len(RIG_INFO_KEYS), n), dtype=bool)  # one allocation, a row per key
        masks[:, live] = True
        for (key, values), mask in zip(r.info_arrays().items(), masks):
            info[key], info[f"_{key}"] = values, mask
        if ended.size:
            info["episode_metrics"] = _vector_info([r.metrics(int(j)) for j in ended], ended, n)
            info["_episode_metrics"] = _mask(ended, n)
        if again.size:
            seeds = [int(self._rngs[j].integers(2**63 - 1)) for j in again]
            r.reset_rows(again, seeds)
            self._add_reset_info(info, again, seeds)
            obs[again] = r.observe()[again]
            reward[again] = 0.0
            terminated[again] = truncated[again] = False
        self._autoreset = terminated | truncated
        return obs, reward, terminated, truncated, info  # reward: a float64 copy already

    def nominal_params(self) -> dict[str, Any]:
        """What a seat controller may know (:meth:`_Rigs.nominal_params`), the same for every env."""
        return self._rigs.nominal_params()


#: The rig's configuration, as both envs show it (read from their :class:`_Rigs`; the same for every env).
_RIG_CONFIG = ("input_class", "load", "load_mass", "observation", "params", "rig", "episode_duration", "n_steps", "dt",
               "observation_names", "observation_units", "obs_scale")
for _cls in (SeatTestEnv, SeatTestVectorEnv):
    for _name in _RIG_CONFIG:
        setattr(_cls, _name, property(lambda self, _n=_name: getattr(self._rigs, _n), doc=f"The rig's ``{_name}``."))
del _cls, _name
SeatTestEnv.__doc__ = SeatTestEnv.__doc__.format(parameters=_PARAMETERS_DOC)
SeatTestVectorEnv.__doc__ = SeatTestVectorEnv.__doc__.format(parameters=_PARAMETERS_DOC)


def input_class_rms(name: str) -> float:
    """The class's target unweighted r.m.s. (m/s²)."""
    return input_class(name).rms
