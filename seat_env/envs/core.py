"""The batched simulation shell shared by the single and the vector environment.

:class:`SeatSimulation` steps N copies of a task in lock-step through one compiled kernel
(:func:`seat_env.dynamics.truck_step` or :func:`seat_env.dynamics.seat_only_step`); the
single environment is its N = 1 case, so "vector equals N singles" holds by construction
(each env's random streams are its own). It holds no hidden physics: state, parameters and
inputs are arrays handed to the pure kernels.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .._checks import lean_action, spool_commands
from .._views import ViewOwner
from ..dynamics.common import stage_hermite_table
from ..dynamics.truck import SMALL_BATCH
from ..metrics import CHATTER_FILTER_ORDER, EpisodeMetricsAccumulator
from ..metrics.weighting import butter_highpass_sos, weighting_sos
from ..params import RANDOMIZATION, ModelParams, pack_seat_only, pack_truck, randomization_bounds, sample_params
from ..road import make_excitation, make_reference
from .._jit import (COMPILE_SECONDS, COMPILE_SECONDS_ONE_CORE, COMPILE_SECONDS_VECTOR_TRUCK,
                    COMPILE_SECONDS_VECTOR_TRUCK_LITERAL, announce_compile, entry_point)
from ._compile_helper import start as start_compile_helper
from ._shell import EXC_EXTERNAL, MAX_COST, RESET_KERNELS, is_literal_sweep, step_kernel
from .schema import (C_TABLES, CONSTS, INFO_ALIASES, INFO_KEYS, INFO_ROWS, NOISE_CHANNELS, W_FIXED, index,
                     noise_std, observations_for, scale_of, source_of, w_layout)
from .config import TaskConfig

_ROW = {name: k for k, name in enumerate(INFO_ROWS)}

__all__ = ["SeatSimulation", "TERMINATION_PENALTY", "observation_table", "DEFAULT_SUBSTEPS"]

#: Reward of the step on which an episode terminates early (all other rewards lie in (0, 1],
#: so ending early never pays).
TERMINATION_PENALTY = -1.0
#: RK4 substeps per 1 ms period, from ``seat_env.dynamics.stiffness.substep_analysis`` (truck)
#: and the seat-only model's slow poles (|λ| < 20 1/s): see docs/model.md.
DEFAULT_SUBSTEPS = {"truck": 4, "seat_only": 1}
#: Substeps under the literal sweep, whose chirp reaches ~620 Hz by 10 s (docs/model.md): 2 keep
#: the seat-only model within 2e-6 m of the exact-input solution over 10 s (1 substep: 5e-5 m),
#: 8 keep every truck state within 1e-5 of its peak (4 substeps: 1e-4).
LITERAL_SWEEP_SUBSTEPS = {"truck": 8, "seat_only": 2}
#: Observations are value/scale clipped to this bound (documented; keeps them in the Box).
OBS_BOUND = 10.0
#: A state this far from equilibrium (m) is non-physical for the model and ends the episode.
NONPHYSICAL_DISPLACEMENT = 1.0


def observation_table(config: TaskConfig) -> list[dict[str, Any]]:
    """Rows ``{index, name, unit, scale, description}`` of the task's observation vector.

    Each observation entry is ``clip(value/scale, -10, 10)`` (float32); the entries are
    :data:`seat_env.envs.schema.OBSERVATIONS` that the task's model and observation mode observe.
    """
    return [dict(name=e.name, unit=e.unit, scale=scale_of(e, config), description=e.description, index=k)
            for k, e in enumerate(observations_for(config))]


class SeatSimulation(ViewOwner):
    """N copies of one seat task, stepped together.

    Parameters
    ----------
    config : the task's :class:`TaskConfig`.
    n_envs : batch size N.

    ``copy.copy``, ``copy.deepcopy`` and pickling give an independent simulation that steps
    bit-identically to this one from the same point: the named views of ``W`` and the lean
    single-env arguments are rebuilt on the copy by :meth:`_bind_views`, as ``__init__`` builds
    them (:class:`seat_env._views.ViewOwner`).
    """

    _VIEWS = ("t", "steps", "prev_action", "floor_accel", "_noise_pos", "reference_shift", "excitation_shift",
              "state", "knots", "_knots_end", "out", "_comfort_state", "_chatter_state", "delay", "_E", "_Z",
              "_info_one", "obs_one", "_args_one", "_step_kernel", "_step_entry")

    def __init__(self, config: TaskConfig, n_envs: int = 1):
        if isinstance(n_envs, (bool, np.bool_)) or not isinstance(n_envs, (int, np.integer)) or n_envs < 1:
            raise ValueError(f"num_envs: must be a positive int, got {n_envs!r}")
        self.config = config
        self.n = n = int(n_envs)
        self.dt = config.control_period
        literal = (config.excitation in ("sprung_sweep", "road_sweep")
                   and config.excitation_kwargs.get("mode") == "literal")
        self.n_sub = config.n_substeps or (LITERAL_SWEEP_SUBSTEPS if literal else DEFAULT_SUBSTEPS)[config.model]
        self.truck = config.model == "truck"
        self.excitation = make_excitation(config.excitation, n_envs=n, **config.excitation_arguments())
        self.reference = make_reference(config.reference, **config.reference_kwargs)
        self.table = observation_table(config)
        self.obs_scale = np.array([r["scale"] for r in self.table])
        self.n_obs = len(self.table)

        base = self._with_seat_mass(config.params)
        self.base_params = base
        self.nominal_model = config.params  # what a controller may assume
        col = pack_truck(base) if self.truck else pack_seat_only(base.seat)
        self.params = np.ascontiguousarray(np.repeat(col[:, None], n, axis=1))
        self.true_params: list[ModelParams] = [base] * n
        if self.truck:
            self.force_limit = base.hydraulic.max_force
            self.action_scale = base.hydraulic.spool_travel
        else:
            self.force_limit = config.max_force
            self.action_scale = config.max_force
        self.stroke_limit = base.seat.stroke_limit
        self.metrics = EpisodeMetricsAccumulator(
            n, self.dt, t_reach=config.t_reach, f_c=config.chattering_cutoff_hz,
            force_limit=self.force_limit, stroke_limit=self.stroke_limit,
            supply_pressure=base.hydraulic.supply_pressure if self.truck else None)
        std = noise_std(config)
        self._noise_std = None if std is None else np.array(std)
        self._noise_chunk = 64
        self._noise = np.zeros((self._noise_chunk, len(NOISE_CHANNELS), n))
        self._rng_road: list[np.random.Generator] = [np.random.default_rng() for _ in range(n)]
        self._rng_param: list[np.random.Generator] = [np.random.default_rng() for _ in range(n)]
        self._rng_noise: list[np.random.Generator] = [np.random.default_rng() for _ in range(n)]
        self._rng_phase: list[np.random.Generator] = [np.random.default_rng() for _ in range(n)]
        # the time shifts random_phase draws (s): one per env, fixed over its episode
        self._shift_ranges = (self.reference.episode_shift_range(), self.excitation.episode_shift_range())
        self._build_layout()
        vector_truck = config.model == "truck" and n >= SMALL_BATCH  # the vectorised physics kernel
        step = self._step_kernel
        helper = start_compile_helper(config.model, step)
        if vector_truck:
            seconds = COMPILE_SECONDS_VECTOR_TRUCK_LITERAL if is_literal_sweep(self.C) else COMPILE_SECONDS_VECTOR_TRUCK
        else:
            seconds = COMPILE_SECONDS if helper is not None else COMPILE_SECONDS_ONE_CORE
        announce_compile(step, RESET_KERNELS[config.model], seconds=seconds)

    def _with_seat_mass(self, p: ModelParams) -> ModelParams:
        """``p`` with the ``seat_mass`` option's mass (``p`` itself when the option is None)."""
        m = self.config.seat_mass
        return p if m is None else dataclasses.replace(p, seat=p.seat.replace(mass=m))

    def _build_layout(self) -> None:
        """Allocate the per-env rows ``W`` and the constants ``C`` of the fused step (``_shell``)."""
        cfg, n = self.config, self.n
        sos_c = weighting_sos("Wk", 1.0 / self.dt)  # the reward's causal comfort filter
        w = cfg.reward_weights
        # the reward's chattering high-pass: the chattering-energy metric's filter (same cutoff and
        # order, docs/metrics.md), run only when the chattering term is on the force
        sos_ch = (butter_highpass_sos(cfg.chattering_cutoff_hz, 1.0 / self.dt, CHATTER_FILTER_ORDER)
                  if w.chattering_signal == "force" else np.zeros((0, 6)))
        self._blocks, w_rows = w_layout(cfg.model, sos_c.shape[0], cfg.action_delay, sos_ch.shape[0])
        self.W = np.zeros((self._blocks["delay"][1], n))

        spec = self.metrics.kernel_spec(stroke=True, hydraulics=self.truck, tires=self.truck)
        exc = self.excitation.kernel_spec()
        b_ref, w_ref = self.reference.kernel_spec()
        c = dict(
            truck=self.truck, dt=self.dt, n_sub=self.n_sub, action_scale=self.action_scale,
            n_delay=cfg.action_delay, exc_kind=EXC_EXTERNAL if exc is None else exc[0],
            exc_amplitude=0.0 if exc is None else exc[1], exc_tracks=0 if exc is None else len(exc[2]),
            exc_offset0=0.0 if exc is None else exc[2][0],
            exc_offset1=0.0 if exc is None or len(exc[2]) < 2 else exc[2][1],
            ref_amplitude=b_ref, ref_omega=w_ref, w_tracking=w.tracking, w_comfort=w.comfort,
            w_chattering=w.chattering, w_effort=w.effort, force_limit=self.force_limit,
            stroke_limit=self.stroke_limit, terminate_on_end_stop=cfg.terminate_on_end_stop,
            n_steps=cfg.n_steps, max_cost=MAX_COST, penalty=TERMINATION_PENALTY,
            nonphysical_displacement=NONPHYSICAL_DISPLACEMENT, use_noise=self._noise_std is not None,
            obs_bound=OBS_BOUND, duration=cfg.episode_duration, nonlinear=cfg.seat_force_law == "nonlinear",
            has_freq=exc is not None, nsec_c=sos_c.shape[0], n_obs=self.n_obs,
            **{f"row_{b}": start for b, (start, _) in self._blocks.items()}, m_t_win=spec["t_win"], m_force_thr=spec["force_thr"],
            m_stroke_limit=spec["stroke_limit"], m_alpha=spec["alpha"], m_one_m_alpha=spec["one_m_alpha"],
            m_dt=spec["dt"], m_sup_dt=spec["sup_dt"], m_has_force_limit=spec["has_force_limit"],
            m_has_stroke_limit=spec["has_stroke_limit"], m_has_supply=spec["has_supply"],
            m_nsec_w=spec["n_sections_w"], m_nsec_hp=spec["n_sections_hp"],
            tire_contact=cfg.tire_contact == "unilateral", reward_log=w.form == "log",
            floor_tracking=w.tracking_floor, floor_comfort=w.comfort_floor, floor_chattering=w.chattering_floor,
            floor_effort=w.effort_floor, nsec_ch=sos_ch.shape[0])
        entries = observations_for(cfg)
        tables = {"sos_c": sos_c, "sos_ch": sos_ch, "herm": stage_hermite_table(self.n_sub, self.dt),
                  "obs_scale": self.obs_scale,
                  "obs_source": np.array([source_of(e, w_rows) for e in entries], dtype=np.float64),
                  "obs_noise": np.array([-1 if e.noise is None else e.noise for e in entries], dtype=np.float64),
                  "m_sos_w": spec["sos_w"], "m_sos_hp": spec["sos_hp"]}
        assert tuple(tables) == C_TABLES, "the tables must be those schema.C_TABLES declares"
        offset = len(CONSTS)
        for name, table in tables.items():
            c[f"off_{name}"] = offset
            offset += table.size
        if set(c) != set(CONSTS):  # pragma: no cover - a layout bug, not a user error
            raise RuntimeError(f"constants not declared or not set: {sorted(set(c) ^ set(CONSTS))}")
        self.C = np.concatenate([np.array([float(c[k]) for k in CONSTS])]
                                + [np.ascontiguousarray(t, dtype=np.float64).reshape(-1) for t in tables.values()])
        self._external_excitation = exc is None
        self.last_obs = np.zeros((n, self.n_obs), dtype=np.float32)
        self._info = np.zeros((len(INFO_ROWS), n))
        self._action_one = np.zeros(1)
        self._bind_views()

    def _bind_views(self) -> None:
        """Named views of ``W`` (never rebound: the compiled step updates them in place), the
        metrics' kernel arrays and the lean single-env path's views and arguments."""
        W = self.W
        rows = index(W_FIXED)
        self.t, self.steps, self.prev_action, self.floor_accel, self._noise_pos, self.reference_shift, \
            self.excitation_shift = (W[rows[k]] for k in ("t", "steps", "prev_action", "floor_accel", "noise_pos",
                                                         "reference_shift", "excitation_shift"))
        block = {name: W[a:b] for name, (a, b) in self._blocks.items()}
        self.state, self.knots, self._knots_end, self.out = (block[k] for k in ("state", "knots0", "knots1", "out"))
        self._comfort_state, self._chatter_state, self.delay = block["comfort"], block["chatter"], block["delay"]
        spec = self.metrics.kernel_spec(stroke=True, hydraulics=self.truck, tires=self.truck)
        self._E, self._Z = spec["E"], spec["Z"]
        self._step_kernel = step_kernel(self.config.model, self.n, is_literal_sweep(self.C))
        if self.n == 1:  # the lean single-env path (step_one): views and arguments made once
            self._info_one = self._info.reshape(-1)
            self.obs_one = self.last_obs.reshape(-1)
            self._args_one = (self.W, self.params, self.C, self._action_one, self.last_obs, self._info,
                              self._noise, self._E, self._Z)
            self._step_entry = None  # the step kernel's compiled entry for these arrays, found at the first step

    # ------------------------------------------------------------------ seeding and reset
    def seed_env(self, i: int, seed: int | None) -> None:
        """Give env ``i`` fresh road, parameter, noise and phase streams from ``seed`` (None: OS entropy).

        The four streams are independent children of one ``SeedSequence`` (the first three as
        before the phase stream was added), so turning noise, randomisation or random phases on
        or off never changes the road an env sees.
        """
        ss = np.random.SeedSequence(seed)
        road, param, noise, phase = ss.spawn(4)
        self._rng_road[i] = np.random.default_rng(road)
        self._rng_param[i] = np.random.default_rng(param)
        self._rng_noise[i] = np.random.default_rng(noise)
        self._rng_phase[i] = np.random.default_rng(phase)

    def reset_envs(self, index: np.ndarray) -> None:
        """Start a new episode in the envs ``index`` (integer array) with their current streams."""
        cfg = self.config
        for i in index:
            i = int(i)
            if cfg.randomize:
                # an explicit seat_mass is honoured; the other parameters are drawn as without it
                p = self._with_seat_mass(sample_params(self.base_params, self._rng_param[i], RANDOMIZATION))
                self.true_params[i] = p
                self.params[:, i] = pack_truck(p) if self.truck else pack_seat_only(p.seat)
            self.excitation.resample(i, self._rng_road[i])
            if cfg.random_phase:
                (r_lo, r_hi), (e_lo, e_hi) = self._shift_ranges
                self.reference_shift[i] = self._rng_phase[i].uniform(r_lo, r_hi)
                self.excitation_shift[i] = self._rng_phase[i].uniform(e_lo, e_hi)
            if self._noise_std is not None:
                self._refill_noise(i)
        self.state[:, index] = 0.0
        if not self.truck:
            self.state[0, index] = cfg.initial_state[0]
            self.state[1, index] = cfg.initial_state[1]
        self.t[index] = 0.0
        self.steps[index] = 0.0
        self.prev_action[index] = 0.0
        self.delay[:, index] = 0.0
        self._comfort_state[:, index] = 0.0
        self._chatter_state[:, index] = 0.0
        mask = np.zeros(self.n, dtype=bool)
        mask[index] = True
        self.metrics.reset(mask)
        if self._external_excitation:  # a sweep's start knots come from the reset kernel (observe_reset)
            # every env's start knots (times unchanged elsewhere)
            self._knots_at(self.t + self.excitation_shift if cfg.random_phase else self.t, out=self.knots)

    def _knots_at(self, t: np.ndarray, out: np.ndarray) -> np.ndarray:
        z, zd = self.excitation.sample(t)
        m = z.shape[0]
        out[:m] = z
        out[m:] = zd
        return out

    # ------------------------------------------------------------------ noise
    def _refill_noise(self, i: int) -> None:
        self._noise[:, :, i] = self._rng_noise[i].standard_normal((self._noise_chunk, len(NOISE_CHANNELS))) * self._noise_std
        self._noise_pos[i] = 0.0

    # ------------------------------------------------------------------ stepping
    def validate_actions(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Check type, shape and finiteness; clip finite out-of-range values to [-1, 1].

        An array-like steps as its numpy value (:func:`seat_env._checks.action_array`: a torch
        tensor detached, with or without grad; a list, a jax array, an ndarray subclass). A
        non-numeric action (a string, a mapping, None, an object or bool array) raises
        ``TypeError``, a wrong shape, a masked entry or a non-finite value ``ValueError``, each
        naming the action and the expected shape; nothing is changed then.
        """
        return spool_commands(actions, self.n)

    def step_one(self, action) -> tuple[list[float], bool]:
        """:meth:`step_arrays` of a single env (N = 1): ``(info row values as floats, clipped)``.

        The lean path of :class:`SeatEnv`: a ``(1,)`` float ndarray action is checked without
        numpy conversions (the same checks and clipping as :meth:`validate_actions`), and the
        compiled step is called through its entry for the env's own arrays
        (:func:`seat_env._jit.entry_point`).
        """
        lean = lean_action(action)
        if lean is None:  # converted, or refused naming it
            a, c = self.validate_actions(action)
            v, clipped = a[0], bool(c[0])
        else:
            v, clipped = lean
        self._action_one[0] = v
        if self._external_excitation:
            self._sample_external()
        step = self._step_entry
        if step is None:
            step = self._step_entry = entry_point(self._step_kernel, self._args_one)
        step(*self._args_one)
        if self._noise_std is not None and self._noise_pos[0] >= self._noise_chunk:
            self._refill_noise(0)
        return self._info_one.tolist(), clipped

    def _sample_external(self) -> None:
        """Knots at the end of the period of an excitation the fused step does not evaluate."""
        t = self.t + self.dt
        if self.config.random_phase:
            t += self.excitation_shift
        self.excitation.sample_into(t, self._knots_end)

    def step_arrays(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance every env one control period; returns ``(info, clipped)``.

        ``info`` (len(INFO_ROWS), N) float64 rows as :data:`seat_env.envs._shell.INFO_ROWS`
        (the last five: reward and the 0/1 flags terminated, truncated, end_stop, nonphysical);
        a fresh array for N > 1, a reused one for N = 1 (read it before the next step).
        ``clipped`` (N,) bool: the action was outside [-1, 1] and was clipped. The observations
        are in :attr:`last_obs` (reused likewise).
        """
        a, clipped = self.validate_actions(actions)
        if self._external_excitation:
            self._sample_external()
        if self.n == 1:
            info, obs = self._info, self.last_obs
        else:
            info = np.empty((len(INFO_ROWS), self.n))
            obs = self.last_obs = np.empty((self.n, self.n_obs), dtype=np.float32)
        self._step_kernel(self.W, self.params, self.C, a, obs, info, self._noise, self._E, self._Z)
        if self._noise_std is not None:
            for i in np.flatnonzero(self._noise_pos >= self._noise_chunk):
                self._refill_noise(int(i))
        return info, clipped

    def observe_reset(self, index: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Observations ``(len(index), n_obs)`` and step-info entries of envs just reset.

        Computed by the compiled :func:`seat_env.envs._shell.env_reset`, the step's own
        measurement and observation code (which also sets a sweep's start knots). Only the envs
        in ``index`` (all when None) are read, and only their noise streams move, so an env's
        observations never depend on when the others reset.
        """
        idx = np.arange(self.n) if index is None else np.asarray(index, dtype=np.int64)
        RESET_KERNELS[self.config.model](self.W, self.params, self.C, self.last_obs, self._info, self._noise, idx)
        if self._noise_std is not None:
            for i in idx[self._noise_pos[idx] >= self._noise_chunk]:
                self._refill_noise(int(i))
        info = {k: self._info[_ROW[INFO_ALIASES.get(k, k)], idx] for k in INFO_KEYS}
        return self.last_obs[idx], info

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
        if cfg.model == "seat_only":  # a prescribed floor motion (sweep or sine), default amplitude 0.3 m
            amp = float(cfg.excitation_kwargs.get("amplitude", 0.3))
            info["x_s_min"], info["x_s_max"] = -amp, amp  # chapter sec. 4.2 bounds of x_s
        return info
