"""The layout of the fused compiled step, declared once.

Every slot the fused step (:mod:`seat_env.envs._shell`) reads or writes is named here: the rows
of the per-env array ``W`` (fixed rows, then variable-size blocks), the entries of the constants
vector ``C`` (scalars, then coefficient tables at offsets named ``off_<table>``), the rows of the
``info`` output, the keys of a step's ``info`` dict, and the observation entries. The kernel's
index constants, :class:`~seat_env.envs.core.SeatSimulation`'s allocation,
:func:`~seat_env.envs.core.observation_table`, the sensor-noise vector and the ``info`` dicts
are all derived from these declarations (``tests/test_schema.py`` checks that they agree).

Adding an observation entry is one row in :data:`OBSERVATIONS` (docs/environments.md, "Adding
an observation entry"): its ``source`` names a ``W`` row or an ``info`` row that the step
already computes, and the kernel's gather loop picks it up.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

from ..dynamics.seat_only import SEAT_ONLY_STATE_NAMES
from ..dynamics.truck import N_TRUCK_OUT, TRUCK_STATE_NAMES

__all__ = ["INFO_ROWS", "INFO_UNITS", "INFO_KEYS", "BOOL_KEYS", "STEP_KEYS", "W_FIXED", "W_BLOCKS", "CONSTS", "C_TABLES",
           "Observation", "OBSERVATIONS", "NOISE_CHANNELS", "ROAD_KNOT_NAMES", "index", "w_layout",
           "observations_for", "noise_std", "info_dict_builder"]


def index(names: tuple[str, ...]) -> dict[str, int]:
    """``{name: position}`` of a declared layout (names must be unique)."""
    out = {name: k for k, name in enumerate(names)}
    if len(out) != len(names):  # pragma: no cover - a declaration bug
        raise RuntimeError(f"duplicate names in layout {names}")
    return out


# ---------------------------------------------------------------------- info rows
#: Rows of the ``info`` output (all float64, SI): ``(name, unit)``. The physical measurements,
#: the step's bookkeeping, the reward and the 0/1 flags, then the tire contact rows (the number
#: of tires, 0-4, whose bilateral force would pull on the road, and the largest tire contact
#: load over its static load; both 0 on the seat-only model).
_INFO = (
    ("t", "s"), ("x_h", "m"), ("x_hd", "m"), ("tracking_error", "m"), ("seat_accel", "m/s^2"),
    ("x_s", "m"), ("floor_accel", "m/s^2"), ("actuator_force", "N"), ("load_pressure", "Pa"),
    ("spool_position", "m"), ("stroke", "m"), ("excitation_freq_hz", "Hz"), ("action_applied", "1"),
    ("cost_tracking", "1"), ("cost_comfort", "1"), ("cost_chattering", "1"), ("cost_effort", "1"),
    ("load_flow", "m^3/s"), ("xdot_h", "m/s"), ("floor_vel", "m/s"), ("reward", "1"), ("terminated", "1"),
    ("truncated", "1"), ("end_stop", "1"), ("nonphysical", "1"), ("tire_lift_off", "1"),
    ("tire_force_ratio", "1"),
)
INFO_ROWS = tuple(name for name, _ in _INFO)
INFO_UNITS = dict(_INFO)
#: Info rows that a step's ``info`` dict reports as floats, in the dict's key order.
_INFO_FLOATS = ("t", "x_h", "x_hd", "tracking_error", "seat_accel", "x_s", "floor_accel", "actuator_force",
                "load_pressure", "spool_position", "stroke", "excitation_freq_hz", "action_applied",
                "cost_tracking", "cost_comfort", "cost_chattering", "cost_effort")
#: Info rows a step's ``info`` dict reports as bools (``!= 0``).
_INFO_FLAGS = ("end_stop", "nonphysical")
#: Info rows reported after the bools.
_INFO_TAIL = ("tire_lift_off", "tire_force_ratio")
#: Aliases ``{key: info row}`` (``floor_position`` is ``x_s``).
INFO_ALIASES = {"floor_position": "x_s"}
#: Keys of every step's ``info`` dict that are floats (SI; docs/environments.md).
INFO_KEYS = _INFO_FLOATS + tuple(INFO_ALIASES) + _INFO_TAIL
#: Keys of every step's ``info`` dict that are bools (``action_clipped`` is the shell's, not a row).
BOOL_KEYS = ("action_clipped",) + _INFO_FLAGS
#: Keys of a step's ``info`` dict, in its order (what :func:`info_dict_builder` builds).
STEP_KEYS = _INFO_FLOATS + ("action_clipped",) + _INFO_FLAGS + _INFO_TAIL + tuple(INFO_ALIASES)


def info_dict_builder(vector: bool = False) -> Callable[..., dict[str, Any]]:
    """A step's ``info`` dict from its info rows, built by code generated from the declarations.

    ``build(v, clipped)`` (the single env): ``v`` the info row values (a list), ``clipped`` a bool.
    ``vector=True``: ``build(v, clipped, masks)`` in Gymnasium's vector layout, ``v`` the
    ``(len(INFO_ROWS), N)`` info array of the step (its rows become the float entries, so it must
    be a fresh array), ``clipped`` an (N,) bool array and ``masks`` a ``(len(STEP_KEYS), N)`` bool
    array whose rows become the ``_key`` masks, in :data:`STEP_KEYS` order.

    The dict is a copy of a template holding every key in order, whose values are then replaced
    one by one: copying a dict clones its hash table, so no key is hashed or inserted per step
    (the single env's 23 keys: 0.75 µs against 1.13 µs for the same dict as one dict display).
    """
    row = index(INFO_ROWS)

    def value(k: str) -> str:
        if k == "action_clipped":
            return "clipped"
        if k in INFO_ALIASES:  # an alias shares its row: its own array in the vector layout
            return f"v[{row[INFO_ALIASES[k]]}]" + (".copy()" if vector else "")
        return f"v[{row[k]}]" + (" != 0.0" if k in _INFO_FLAGS else "")

    items = [(k, value(k)) for k in STEP_KEYS]
    args = "v, clipped"
    if vector:
        items += [(f"_{k}", f"masks[{j}]") for j, k in enumerate(STEP_KEYS)]
        args += ", masks"
    lines = [f"def build({args}):", "    d = _template_copy()"]
    lines += [f"    d[{k!r}] = {expr}" for k, expr in items]
    lines.append("    return d")
    namespace = {"_template_copy": dict.fromkeys(k for k, _ in items).copy}
    exec("\n".join(lines), namespace)  # noqa: S102 - built from the constants above
    return namespace["build"]


# ---------------------------------------------------------------------- W rows
#: Fixed rows of ``W`` (one per env each): the time at the start of the period (s), steps taken,
#: the previous action, the floor acceleration (m/s²), the position in the pre-drawn noise, the
#: reference's rate (m/s) and acceleration (m/s²), the episode time over its duration, and the
#: episode's time shifts (s) of the reference and of the excitation (``random_phase``: both are
#: evaluated at ``t + shift``; 0 otherwise).
W_FIXED = ("t", "steps", "prev_action", "floor_accel", "noise_pos", "ref_vel", "ref_accel", "time_fraction",
           "reference_shift", "excitation_shift")
#: Variable-size blocks of ``W``, in order after the fixed rows: the model state, the excitation
#: knots at the start and at the end of the period (road displacement rows, then their rates),
#: the physics kernel's outputs, the reward's comfort-filter state, the reward's chattering
#: high-pass state (none unless ``RewardWeights.chattering_signal == "force"``), four scratch rows
#: (sweep phase and rate, then the metrics'), the action delay line.
W_BLOCKS = ("state", "knots0", "knots1", "out", "comfort", "chatter", "scratch", "delay")
#: Names of the excitation knot rows per model (displacements, then rates).
ROAD_KNOT_NAMES = {"truck": ("road_left", "road_right", "roaddot_left", "roaddot_right"),
                   "seat_only": ("floor_pos", "floor_vel")}
_STATE_NAMES = {"truck": TRUCK_STATE_NAMES, "seat_only": SEAT_ONLY_STATE_NAMES}
_N_OUT = {"truck": N_TRUCK_OUT, "seat_only": 1}


def w_layout(model: str, n_comfort_sections: int, n_delay: int, n_chatter_sections: int = 0
             ) -> tuple[dict[str, tuple[int, int]], dict[str, int]]:
    """``(blocks, rows)`` of a task's ``W``: ``{block: (start, stop)}`` and ``{row name: row}``.

    A filter block holds two rows per second-order section (its DF-II-transposed state):
    ``n_comfort_sections`` of the reward's W_k filter, ``n_chatter_sections`` of its chattering
    high-pass (0 when the chattering term is on the action increment).

    ``rows`` names every fixed row and the rows of the state block (by the model's state names)
    and of the start-of-period knots block: what an observation entry may gather.
    """
    sizes = {"state": len(_STATE_NAMES[model]), "knots0": len(ROAD_KNOT_NAMES[model]),
             "knots1": len(ROAD_KNOT_NAMES[model]), "out": _N_OUT[model], "comfort": 2 * n_comfort_sections,
             "chatter": 2 * n_chatter_sections, "scratch": 4, "delay": n_delay}
    blocks, start = {}, len(W_FIXED)
    for name in W_BLOCKS:
        blocks[name] = (start, start + sizes[name])
        start += sizes[name]
    rows = index(W_FIXED)
    for block, names in (("state", _STATE_NAMES[model]), ("knots0", ROAD_KNOT_NAMES[model])):
        for k, name in enumerate(names):
            rows.setdefault(f"{block}.{name}", blocks[block][0] + k)
    return blocks, rows


# ---------------------------------------------------------------------- C entries
#: Scalar entries of ``C`` (the coefficient tables follow at ``C[off_<table>]``). ``m_*`` are the
#: streaming metrics' (``EpisodeMetricsAccumulator.kernel_spec``), ``row_*`` the first row of
#: each ``W`` block, ``n_obs`` the number of observation entries.
CONSTS = ("truck", "dt", "n_sub", "action_scale", "n_delay", "exc_kind", "exc_amplitude", "exc_tracks",
          "exc_offset0", "exc_offset1", "ref_amplitude", "ref_omega", "w_tracking", "w_comfort",
          "w_chattering", "w_effort", "force_limit", "stroke_limit", "terminate_on_end_stop", "n_steps",
          "max_cost", "penalty", "nonphysical_displacement", "use_noise", "obs_bound",
          "duration", "nonlinear", "has_freq") + tuple(f"row_{b}" for b in W_BLOCKS) + (
          "nsec_c", "n_obs", "m_t_win", "m_force_thr", "m_stroke_limit", "m_alpha", "m_one_m_alpha", "m_dt",
          "m_sup_dt", "m_has_force_limit", "m_has_stroke_limit", "m_has_supply", "m_nsec_w", "m_nsec_hp",
          "tire_contact", "reward_log", "floor_tracking", "floor_comfort", "floor_chattering", "floor_effort",
          "nsec_ch")
#: Coefficient tables of ``C``: the reward's Wk filter sections, its chattering high-pass sections
#: (``nsec_ch`` of them, 0 unless the chattering term is on the force), the RK4 stages' Hermite weights,
#: the observation gather table (per entry: scale, source, noise channel), the metrics' Wk and
#: high-pass sections. Each table's offset is the scalar entry ``off_<table>``.
C_TABLES = ("sos_c", "sos_ch", "herm", "obs_scale", "obs_source", "obs_noise", "m_sos_w", "m_sos_hp")
CONSTS = CONSTS + tuple(f"off_{t}" for t in C_TABLES)


# ---------------------------------------------------------------------- observations
#: Sensor-noise channels: the pre-drawn noise has one per entry (std 0 where not measured with
#: noise), so the draws of every channel stay put whichever are switched on. Per channel the
#: :class:`~seat_env.envs.config.SensorNoise` field of its std, or None (never noisy).
NOISE_CHANNELS = ("position", "velocity", None, None, None, "position", "velocity", "acceleration", "stroke",
                  "pressure", "spool", None)
#: Channels whose sensor exists on the truck only (std 0 on the seat-only model).
_TRUCK_ONLY_NOISE = ("pressure", "spool")


@dataclasses.dataclass(frozen=True)
class Observation:
    """One observation entry: ``clip((signal + noise) / scale, -10, 10)`` as float32.

    ``source`` names the signal: an ``info`` row (``"x_h"``), a fixed ``W`` row
    (``"W.prev_action"``) or a row of the state or start-of-period knots block
    (``"W.state.x_u"``, ``"W.knots0.road_left"``); read after the period's end, so every source
    holds its end-of-period value. ``scale`` maps a model (``"truck"``, ``"seat_only"``) to a
    float or to ``f(config) -> float``; an entry exists on the models it names.
    ``noise`` is the entry's channel in :data:`NOISE_CHANNELS` (None: never noisy).
    ``full_state``: the entry is privileged, observed under ``observation_mode="full_state"`` only.
    """

    name: str
    unit: str
    description: str
    source: str
    scale: dict[str, Any]
    noise: int | None = None
    full_state: bool = False


def _sweep_amplitude(config) -> float:
    return float(config.excitation_kwargs.get("amplitude", 0.3))


_W10 = 2 * math.pi * 10.0  # the floor's rate and acceleration scales: a 10 Hz sweep of its amplitude


def _sweep_rate(config) -> float:
    return _sweep_amplitude(config) * _W10


def _sweep_accel(config) -> float:
    return _sweep_amplitude(config) * _W10 * _W10


def _relief_pressure(config) -> float:
    return config.params.hydraulic.relief_pressure


def _spool_travel(config) -> float:
    return config.params.hydraulic.spool_travel


_PRIVILEGED = "simulator state / road input (privileged)"

#: Every observation entry, in order.
OBSERVATIONS = (
    Observation("x_h", "m", "seat position (absolute, about static equilibrium)", "x_h",
                {"truck": 0.1, "seat_only": 0.1}, noise=0),
    Observation("xdot_h", "m/s", "seat velocity", "xdot_h", {"truck": 0.5, "seat_only": 1.0}, noise=1),
    Observation("x_hd", "m", "desired seat position x_hd", "x_hd", {"truck": 0.05, "seat_only": 0.05}, noise=2),
    Observation("xdot_hd", "m/s", "desired seat velocity", "W.ref_vel", {"truck": 0.16, "seat_only": 0.16}, noise=3),
    Observation("xddot_hd", "m/s^2", "desired seat acceleration", "W.ref_accel",
                {"truck": 0.5, "seat_only": 0.5}, noise=4),
    Observation("x_s", "m", "cab floor position under the seat", "x_s",
                {"truck": 0.05, "seat_only": _sweep_amplitude}, noise=5),
    Observation("xdot_s", "m/s", "cab floor velocity under the seat", "floor_vel",
                {"truck": 0.5, "seat_only": _sweep_rate}, noise=6),
    Observation("xddot_s", "m/s^2", "cab floor acceleration under the seat", "floor_accel",
                {"truck": 10.0, "seat_only": _sweep_accel}, noise=7),
    Observation("stroke", "m", "seat stroke x_h - x_s (relative to the floor)", "stroke",
                {"truck": 0.1, "seat_only": 0.4}, noise=8),
    Observation("load_pressure", "Pa", "actuator load pressure P_L (0 on the seat-only model)", "load_pressure",
                {"truck": _relief_pressure, "seat_only": 1.0}, noise=9),
    Observation("spool_position", "m", "servo-valve spool position (0 on the seat-only model)", "spool_position",
                {"truck": _spool_travel, "seat_only": 1.0}, noise=10),
    Observation("prev_action", "1", "previous action (normalised)", "W.prev_action",
                {"truck": 1.0, "seat_only": 1.0}, noise=11),
    Observation("x_u", "m", _PRIVILEGED, "W.state.x_u", {"truck": 0.01}, full_state=True),
    Observation("theta_u", "rad", _PRIVILEGED, "W.state.theta_u", {"truck": 0.01}, full_state=True),
    Observation("x_cg", "m", _PRIVILEGED, "W.state.x_s", {"truck": 0.05}, full_state=True),
    Observation("theta_s", "rad", _PRIVILEGED, "W.state.theta_s", {"truck": 0.01}, full_state=True),
    Observation("xdot_u", "m/s", _PRIVILEGED, "W.state.xdot_u", {"truck": 0.5}, full_state=True),
    Observation("thetadot_u", "rad/s", _PRIVILEGED, "W.state.thetadot_u", {"truck": 0.5}, full_state=True),
    Observation("xdot_cg", "m/s", _PRIVILEGED, "W.state.xdot_s", {"truck": 0.5}, full_state=True),
    Observation("thetadot_s", "rad/s", _PRIVILEGED, "W.state.thetadot_s", {"truck": 0.5}, full_state=True),
    Observation("road_left", "m", _PRIVILEGED, "W.knots0.road_left", {"truck": 0.05}, full_state=True),
    Observation("road_right", "m", _PRIVILEGED, "W.knots0.road_right", {"truck": 0.05}, full_state=True),
    Observation("roaddot_left", "m/s", _PRIVILEGED, "W.knots0.roaddot_left", {"truck": 0.5}, full_state=True),
    Observation("roaddot_right", "m/s", _PRIVILEGED, "W.knots0.roaddot_right", {"truck": 0.5}, full_state=True),
    Observation("time_fraction", "1", "episode time / duration", "W.time_fraction",
                {"truck": 1.0, "seat_only": 1.0}, full_state=True),
)


def observations_for(config, entries: tuple[Observation, ...] | None = None) -> list[Observation]:
    """The entries a task observes, in order (its model's, the privileged ones under full_state)."""
    entries = OBSERVATIONS if entries is None else entries
    full = config.observation_mode == "full_state"
    return [e for e in entries if config.model in e.scale and (full or not e.full_state)]


def scale_of(entry: Observation, config) -> float:
    """The entry's scale on the task (SI unit of the entry)."""
    s = entry.scale[config.model]
    return float(s(config) if callable(s) else s)


def source_of(entry: Observation, w_rows: dict[str, int]) -> int:
    """The entry's gather index: ``W`` row ``r`` as ``r >= 0``, ``info`` row ``k`` as ``-1 - k``."""
    src = entry.source
    if src.startswith("W."):
        if src[2:] not in w_rows:
            raise ValueError(f"observation {entry.name!r}: source {src!r} is not a W row of this model "
                             f"(W rows: {sorted(w_rows)})")
        return w_rows[src[2:]]
    rows = index(INFO_ROWS)
    if src not in rows:
        raise ValueError(f"observation {entry.name!r}: source {src!r} is neither a W row ('W.<row>') nor an "
                         f"info row {INFO_ROWS}")
    return -1 - rows[src]


def noise_std(config) -> list[float] | None:
    """Per noise channel the std of the task's sensor noise (None without noise)."""
    sn = config.sensor_noise
    if sn is None:
        return None
    truck = config.model == "truck"
    return [0.0 if f is None or (f in _TRUCK_ONLY_NOISE and not truck) else float(getattr(sn, f))
            for f in NOISE_CHANNELS]
