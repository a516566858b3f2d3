"""The batched simulation shell shared by the single and the vector environment.

:class:`SeatSimulation` steps N copies of a task in lock-step through one compiled kernel
(:func:`seat_env.dynamics.truck_step` or :func:`seat_env.dynamics.seat_only_step`); the
single environment is its N = 1 case, so "vector equals N singles" holds by construction
(each env's random streams are its own). It holds no hidden physics: state, parameters and
inputs are arrays handed to the pure kernels.
"""

from __future__ import annotations

import inspect
import math
from typing import Any

import numpy as np

from ..dynamics.seat_only import seat_only_step
from ..dynamics.truck import N_TRUCK_STATE, TRUCK_OUTPUT_NAMES, truck_outputs, truck_step
from ..metrics import CausalWeighting, EpisodeMetricsAccumulator
from ..params import RANDOMIZATION, ModelParams, pack_seat_only, pack_truck, randomization_bounds, sample_params
from ..road import make_excitation, make_reference
from ._shell import INFO_ROWS, finish_step
from .config import TaskConfig

_ROW = {name: k for k, name in enumerate(INFO_ROWS)}

__all__ = ["SeatSimulation", "TERMINATION_PENALTY", "observation_table", "DEFAULT_SUBSTEPS"]

#: Reward of the step on which an episode terminates early (all other rewards lie in (0, 1],
#: so ending early never pays).
TERMINATION_PENALTY = -1.0
#: Cap of the per-step cost in the reward ``exp(-min(c, MAX_COST))`` ≥ 1.8e-35: without it
#: ``exp(-c)`` underflows to 0 for errors above ~0.27 m (and float32 rewards below ~1e-38).
MAX_COST = 80.0
#: RK4 substeps per 1 ms period, from ``seat_env.dynamics.stiffness.substep_analysis`` (truck)
#: and the seat-only model's slow poles (|λ| < 20 1/s): see docs/model.md.
DEFAULT_SUBSTEPS = {"truck": 4, "seat_only": 1}
#: Observations are value/scale clipped to this bound (documented; keeps them in the Box).
OBS_BOUND = 10.0
#: A state this far from equilibrium (m) is non-physical for the model and ends the episode.
NONPHYSICAL_DISPLACEMENT = 1.0

_OUT = {name: k for k, name in enumerate(TRUCK_OUTPUT_NAMES)}
_MEASURED = ("x_h", "xdot_h", "x_hd", "xdot_hd", "xddot_hd", "x_s", "xdot_s", "xddot_s",
             "stroke", "load_pressure", "spool_position", "prev_action")
_MEASURED_UNITS = ("m", "m/s", "m", "m/s", "m/s^2", "m", "m/s", "m/s^2", "m", "Pa", "m", "1")
_MEASURED_DOC = (
    "seat position (absolute, about static equilibrium)", "seat velocity", "desired seat position x_hd",
    "desired seat velocity", "desired seat acceleration", "cab floor position under the seat",
    "cab floor velocity under the seat", "cab floor acceleration under the seat",
    "seat stroke x_h - x_s (relative to the floor)", "actuator load pressure P_L (0 on the seat-only model)",
    "servo-valve spool position (0 on the seat-only model)", "previous action (normalised)",
)
_FULL_TRUCK = ("x_u", "theta_u", "x_cg", "theta_s", "xdot_u", "thetadot_u", "xdot_cg", "thetadot_s",
               "road_left", "road_right", "roaddot_left", "roaddot_right", "time_fraction")
_FULL_TRUCK_UNITS = ("m", "rad", "m", "rad", "m/s", "rad/s", "m/s", "rad/s", "m", "m", "m/s", "m/s", "1")
_FULL_TRUCK_SCALES = (0.01, 0.01, 0.05, 0.01, 0.5, 0.5, 0.5, 0.5, 0.05, 0.05, 0.5, 0.5, 1.0)
_FULL_SEAT = ("time_fraction",)


def observation_table(config: TaskConfig) -> list[dict[str, Any]]:
    """Rows ``{index, name, unit, scale, description}`` of the task's observation vector.

    Each observation entry is ``clip(value/scale, -10, 10)`` (float32).
    """
    p = config.params.hydraulic
    if config.model == "seat_only":
        amp = float(config.excitation_kwargs.get("amplitude", 0.3))
        w = 2 * math.pi * 10.0
        scales = [0.1, 1.0, 0.05, 0.16, 0.5, amp, amp * w, amp * w * w, 0.4, 1.0, 1.0, 1.0]
        extra = [(n, "1", 1.0, "episode time / duration") for n in _FULL_SEAT]
    else:
        scales = [0.1, 0.5, 0.05, 0.16, 0.5, 0.05, 0.5, 10.0, 0.1, p.relief_pressure, p.spool_travel, 1.0]
        extra = [(n, u, s, "simulator state / road input (privileged)") for n, u, s in
                 zip(_FULL_TRUCK, _FULL_TRUCK_UNITS, _FULL_TRUCK_SCALES)]
    rows = [dict(name=n, unit=u, scale=float(s), description=d)
            for n, u, s, d in zip(_MEASURED, _MEASURED_UNITS, scales, _MEASURED_DOC)]
    if config.observation_mode == "full_state":
        rows += [dict(name=n, unit=u, scale=float(s), description=d) for n, u, s, d in extra]
    for k, row in enumerate(rows):
        row["index"] = k
    return rows


class SeatSimulation:
    """N copies of one seat task, stepped together.

    Parameters
    ----------
    config : the task's :class:`TaskConfig`.
    n_envs : batch size N.
    """

    def __init__(self, config: TaskConfig, n_envs: int = 1):
        if not isinstance(n_envs, (int, np.integer)) or n_envs < 1:
            raise ValueError(f"num_envs must be a positive int, got {n_envs!r}")
        self.config = config
        self.n = n = int(n_envs)
        self.dt = config.control_period
        self.n_sub = config.n_substeps or DEFAULT_SUBSTEPS[config.model]
        self.truck = config.model == "truck"
        exc_kwargs = dict(config.excitation_kwargs)
        from ..road import EXCITATIONS

        sig = inspect.signature(EXCITATIONS[config.excitation]).parameters if config.excitation in EXCITATIONS else {}
        if "duration" in sig and "duration" not in exc_kwargs:
            exc_kwargs["duration"] = config.episode_duration + 2 * self.dt
        self.excitation = make_excitation(config.excitation, n_envs=n, **exc_kwargs)
        self.reference = make_reference(config.reference, **config.reference_kwargs)
        self.table = observation_table(config)
        self.obs_scale = np.array([r["scale"] for r in self.table])
        self.n_obs = len(self.table)

        base = config.params
        if config.seat_mass is not None:
            base = ModelParams(seat=base.seat.replace(mass=config.seat_mass), truck=base.truck,
                               hydraulic=base.hydraulic)
        self.base_params = base
        self.nominal_model = config.params  # what a controller may assume
        col = pack_truck(base) if self.truck else pack_seat_only(base.seat)
        self.params = np.repeat(col[:, None], n, axis=1)
        self.true_params: list[ModelParams] = [base] * n
        self.state = np.zeros((N_TRUCK_STATE if self.truck else 2, n))
        self.t = np.zeros(n)
        self.steps = np.zeros(n, dtype=np.int64)
        self.prev_action = np.zeros(n)
        self.delay = np.zeros((config.action_delay, n))
        self.knots = np.zeros((4 if self.truck else 2, n))
        self.out = np.zeros((len(TRUCK_OUTPUT_NAMES) if self.truck else 1, n))
        self.floor_accel = np.zeros(n)
        if self.truck:
            self.force_limit = base.hydraulic.max_force
            self.action_scale = base.hydraulic.spool_travel
        else:
            self.force_limit = config.max_force
            self.action_scale = config.max_force
        self.stroke_limit = base.seat.stroke_limit
        w = config.reward_weights
        self._weights = np.array([w.tracking, w.comfort, w.chattering, w.effort])
        self.comfort_filter = CausalWeighting("Wk", 1.0 / self.dt, n)
        self.metrics = EpisodeMetricsAccumulator(
            n, self.dt, t_reach=config.t_reach, f_c=config.chattering_cutoff_hz,
            force_limit=self.force_limit, stroke_limit=self.stroke_limit,
            supply_pressure=base.hydraulic.supply_pressure if self.truck else None)
        self._noise_std = self._noise_vector()
        self._noise_chunk = 64
        self._noise = np.zeros((self._noise_chunk, len(_MEASURED), n))
        self._noise_pos = np.zeros(n, dtype=np.int64)
        self._rng_road: list[np.random.Generator] = [np.random.default_rng() for _ in range(n)]
        self._rng_param: list[np.random.Generator] = [np.random.default_rng() for _ in range(n)]
        self._rng_noise: list[np.random.Generator] = [np.random.default_rng() for _ in range(n)]
        self.last_obs = np.zeros((n, self.n_obs), dtype=np.float32)

    # ------------------------------------------------------------------ seeding and reset
    def seed_env(self, i: int, seed: int | None) -> None:
        """Give env ``i`` fresh road, parameter and noise streams from ``seed`` (None: OS entropy).

        The three streams are independent children of one ``SeedSequence``, so turning noise
        or randomisation on or off never changes the road an env sees.
        """
        ss = np.random.SeedSequence(seed)
        road, param, noise = ss.spawn(3)
        self._rng_road[i] = np.random.default_rng(road)
        self._rng_param[i] = np.random.default_rng(param)
        self._rng_noise[i] = np.random.default_rng(noise)

    def reset_envs(self, index: np.ndarray) -> None:
        """Start a new episode in the envs ``index`` (integer array) with their current streams."""
        cfg = self.config
        for i in index:
            i = int(i)
            if cfg.randomize:
                p = sample_params(self.base_params, self._rng_param[i], RANDOMIZATION)
                self.true_params[i] = p
                self.params[:, i] = pack_truck(p) if self.truck else pack_seat_only(p.seat)
            self.excitation.resample(i, self._rng_road[i])
            if self._noise_std is not None:
                self._refill_noise(i)
        self.state[:, index] = 0.0
        if not self.truck:
            self.state[0, index] = cfg.initial_state[0]
            self.state[1, index] = cfg.initial_state[1]
        self.t[index] = 0.0
        self.steps[index] = 0
        self.prev_action[index] = 0.0
        self.delay[:, index] = 0.0
        mask = np.zeros(self.n, dtype=bool)
        mask[index] = True
        self.comfort_filter.reset(mask)
        self.metrics.reset(mask)
        self._knots_at(self.t, out=self.knots)
        self._outputs_at_rest(index)

    def _outputs_at_rest(self, index: np.ndarray) -> None:
        """Outputs at the episode start (accelerations at t = 0 for the first observation)."""
        if self.truck:
            k = self.knots
            sub = truck_outputs(np.ascontiguousarray(self.state[:, index]), np.ascontiguousarray(self.params[:, index]),
                                np.ascontiguousarray(k[:2, index]), np.ascontiguousarray(k[2:, index]))
            self.out[:, index] = sub
            self.floor_accel[index] = sub[_OUT["floor_accel"]]
        else:
            p = self.params[:, index]
            d = self.state[0, index] - self.knots[0, index]
            self.out[0, index] = -p[1] * d / p[0]
            self.floor_accel[index] = 0.0

    def _knots_at(self, t: np.ndarray, out: np.ndarray) -> np.ndarray:
        z, zd = self.excitation.sample(t)
        m = z.shape[0]
        out[:m] = z
        out[m:] = zd
        return out

    # ------------------------------------------------------------------ noise
    def _noise_vector(self) -> np.ndarray | None:
        sn = self.config.sensor_noise
        if sn is None:
            return None
        std = np.array([sn.position, sn.velocity, 0, 0, 0, sn.position, sn.velocity, sn.acceleration,
                        sn.stroke, sn.pressure if self.truck else 0.0, sn.spool if self.truck else 0.0, 0.0])
        return std

    def _refill_noise(self, i: int) -> None:
        self._noise[:, :, i] = self._rng_noise[i].standard_normal((self._noise_chunk, len(_MEASURED))) * self._noise_std
        self._noise_pos[i] = 0

    # ------------------------------------------------------------------ stepping
    def validate_actions(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Check shape and finiteness; clip finite out-of-range values to [-1, 1]."""
        a = np.asarray(actions, dtype=np.float64)
        if self.n == 1 and a.shape == (1,):
            v = float(a[0])
            if math.isfinite(v):  # fast path of the single env
                return np.array([min(max(v, -1.0), 1.0)]), np.array([abs(v) > 1.0])
        if a.shape not in ((self.n, 1), (self.n,)) or (a.ndim == 1 and self.n != a.shape[0]):
            expected = "(1,)" if self.n == 1 else f"({self.n}, 1)"
            raise ValueError(f"action must have shape {expected}, got {np.shape(actions)}")
        a = a.reshape(self.n)
        if not np.all(np.isfinite(a)):
            bad = np.flatnonzero(~np.isfinite(a))
            raise ValueError(f"action must be finite; got {a[bad].tolist()} in env(s) {bad.tolist()} "
                             "(the state is unchanged)")
        clipped = np.abs(a) > 1.0
        return np.clip(a, -1.0, 1.0), clipped

    def step(self, actions: np.ndarray):
        """Advance every env one control period. Returns (reward, terminated, truncated, info arrays)."""
        cfg = self.config
        a, clipped = self.validate_actions(actions)
        if cfg.action_delay:
            applied = self.delay[0].copy()
            self.delay[:-1] = self.delay[1:]
            self.delay[-1] = a
        else:
            applied = a
        command = applied * self.action_scale
        t1 = self.t + self.dt
        knots0 = self.knots
        knots1 = self._knots_at(t1, out=np.empty_like(knots0))
        if self.truck:
            truck_step(self.state, self.params, knots0, knots1, command, self.dt, self.n_sub, out=self.out)
        else:
            seat_only_step(self.state, self.params, knots0, knots1, command, self.dt, self.n_sub,
                           nonlinear=cfg.seat_force_law == "nonlinear", out=self.out)
        self.steps += 1
        x_hd, xdot_hd, xddot_hd = self.reference.sample(t1)
        a_wk = self.comfort_filter.step(self.out[0])
        info_rows = np.empty((len(INFO_ROWS), self.n))
        reward = np.empty(self.n)
        terminated = np.empty(self.n, dtype=bool)
        truncated = np.empty(self.n, dtype=bool)
        end_stop = np.empty(self.n, dtype=bool)
        nonphysical = np.empty(self.n, dtype=bool)
        obs = np.empty((self.n, self.n_obs), dtype=np.float32)
        finish_step(self.truck, self.state, self.out, knots0, knots1, self.dt, t1, self.excitation.frequency_hz(t1),
                    a, self.prev_action, command, x_hd, xdot_hd, xddot_hd, a_wk, self._weights,
                    self.force_limit, self.stroke_limit, cfg.terminate_on_end_stop, self.steps, cfg.n_steps,
                    MAX_COST, TERMINATION_PENALTY, NONPHYSICAL_DISPLACEMENT,
                    self._noise, self._noise_pos, self._noise_std is not None, self.obs_scale, OBS_BOUND,
                    cfg.observation_mode == "full_state", cfg.episode_duration,
                    info_rows, obs, reward, terminated, truncated, end_stop, nonphysical)
        if self._noise_std is not None:
            for i in np.flatnonzero(self._noise_pos >= self._noise_chunk):
                self._refill_noise(int(i))
        self.knots = knots1
        self.t = t1
        self.prev_action = a
        self.last_obs = obs
        self.floor_accel = info_rows[_ROW["floor_accel"]]
        r = {name: info_rows[k] for k, name in enumerate(INFO_ROWS)}
        self.metrics.update(t1, r["x_h"], r["x_hd"], r["seat_accel"], r["floor_accel"], r["actuator_force"],
                            stroke=r["stroke"], load_pressure=r["load_pressure"] if self.truck else None,
                            load_flow=r["load_flow"] if self.truck else None)
        r["action_clipped"] = clipped
        r["end_stop"] = end_stop
        r["nonphysical"] = nonphysical
        return reward, terminated, truncated, r

    def observe_reset(self, index: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Observations ``(len(index), n_obs)`` and step-info entries of envs just reset.

        Only the envs in ``index`` (all when None) are read, and only their noise streams move,
        so an env's observations never depend on when the others reset.
        """
        idx = np.arange(self.n) if index is None else np.asarray(index, dtype=np.int64)
        m = len(idx)
        s = self.state[:, idx]
        zeros = np.zeros(m)
        if self.truck:
            x_h, xdot_h, lp, sp = s[4], s[9], s[10], s[11]
            floor_pos, floor_vel = self.out[_OUT["floor_pos"], idx], self.out[_OUT["floor_vel"], idx]
            force, flow = self.out[_OUT["actuator_force"], idx], self.out[_OUT["load_flow"], idx]
        else:
            x_h, xdot_h, lp, sp = s[0], s[1], zeros, zeros
            floor_pos, floor_vel = self.knots[0, idx], self.knots[1, idx]
            force, flow = zeros, zeros
        t = self.t[idx]
        x_hd, xdot_hd, xddot_hd = self.reference.sample(t)
        stroke = x_h - floor_pos
        floor_accel = self.floor_accel[idx]
        measured = np.stack([x_h, xdot_h, x_hd, xdot_hd, xddot_hd, floor_pos, floor_vel, floor_accel,
                             stroke, lp, sp, self.prev_action[idx]])
        if self._noise_std is not None:
            measured = measured + self._noise[self._noise_pos[idx], :, idx].T
            self._noise_pos[idx] += 1
            for i in idx[self._noise_pos[idx] >= self._noise_chunk]:
                self._refill_noise(int(i))
        if self.config.observation_mode == "full_state":
            frac = t / self.config.episode_duration
            if self.truck:
                k = self.knots[:, idx]
                extra = np.stack([s[0], s[1], s[2], s[3], s[5], s[6], s[7], s[8], k[0], k[1], k[2], k[3], frac])
            else:
                extra = frac[None, :]
            measured = np.concatenate([measured, extra])
        obs = np.clip(measured.T / self.obs_scale, -OBS_BOUND, OBS_BOUND)
        obs = np.nan_to_num(obs, nan=0.0).astype(np.float32)
        self.last_obs[idx] = obs
        info = dict(t=t, x_h=x_h, x_hd=x_hd, tracking_error=x_h - x_hd, seat_accel=self.out[0, idx], x_s=floor_pos,
                    floor_accel=floor_accel, actuator_force=force, load_pressure=lp, spool_position=sp,
                    stroke=stroke, excitation_freq_hz=np.nan_to_num(self.excitation.frequency_hz(t), nan=0.0),
                    action_applied=zeros, cost_tracking=zeros, cost_comfort=zeros, cost_chattering=zeros,
                    cost_effort=zeros, load_flow=flow, xdot_h=xdot_h, floor_vel=floor_vel)
        return obs, info

    # ------------------------------------------------------------------ what controllers may know
    def nominal_params(self) -> dict[str, Any]:
        """What a real controller may know: nominal estimates, bounds, sensor calibration.

        Never the episode's true (possibly randomised) parameters — those are in ``true_params``.
        """
        cfg = self.config
        nom = self.nominal_model
        seat = nom.seat
        m_es = math.sqrt(seat.mass_min * seat.mass_max)  # chapter sec. 4.2: m_hes = (m_min m_max)^1/2
        bounds = {"seat.mass": (seat.mass_min, seat.mass_max)}
        if cfg.randomize:
            bounds.update({k: v for k, v in randomization_bounds(nom).items() if k != "seat.mass"})
        info: dict[str, Any] = {
            "model": cfg.model,
            "dt": self.dt,
            "episode_duration": cfg.episode_duration,
            "action_scale": self.action_scale,
            "action_unit": "m (spool position command)" if self.truck else "N (force)",
            "max_force": self.force_limit,
            "seat_force_law": cfg.seat_force_law if not self.truck else "nonlinear",
            "m_h_min": seat.mass_min,
            "m_h_max": seat.mass_max,
            "m_hes": m_es,
            "b_es": 1.0 / m_es,
            "gain_margin": math.sqrt(seat.mass_max / seat.mass_min),  # chapter eq. (15): beta
            "seat": {"k1": seat.k1, "k2": seat.k2, "c1": seat.c1, "c2": seat.c2,
                     "lateral_offset": seat.lateral_offset, "stroke_limit": seat.stroke_limit},
            "bounds": bounds,
            "reference": cfg.reference,
            "observation_names": [r["name"] for r in self.table],
            "observation_units": [r["unit"] for r in self.table],
            "observation_scales": [r["scale"] for r in self.table],
            "sensor_noise_std": None if cfg.sensor_noise is None else dict(cfg.sensor_noise.__dict__),
            "action_delay": cfg.action_delay,
        }
        if self.truck:
            h = nom.hydraulic
            info["hydraulic"] = {"piston_area": h.piston_area, "supply_pressure": h.supply_pressure,
                                 "alpha": h.alpha, "beta": h.beta, "gamma": h.gamma,
                                 "spool_time_constant": h.spool_time_constant, "spool_travel": h.spool_travel,
                                 "relief_pressure": h.relief_pressure}
        if cfg.excitation == "sprung_sweep":
            amp = float(cfg.excitation_kwargs.get("amplitude", 0.3))
            info["x_s_min"], info["x_s_max"] = -amp, amp  # chapter sec. 4.2 bounds of x_s
        return info
