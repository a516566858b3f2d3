"""Physical parameters of the truck, the driver seat and the servo-hydraulic seat actuator.

Every field is in SI units and carries its provenance in the dataclass field metadata
(``unit``, ``source``), shown by :func:`parameter_table` and in ``docs/model.md``.

Sources
-------
* "chapter" — Happawana (2011), *Quantitative Feedback Theory and Sliding Mode Control*,
  section 4, with the garbled parameter list read as ``docs/chapter-errata.md`` says.
* "Fialho & Balas (2002)" — I. Fialho, G. J. Balas, *Road adaptive active suspension design
  using linear parameter-varying gain-scheduling*, IEEE TCST 10(1), 43–54: the servo-hydraulic
  actuator of eqs. (35)–(36), in the lumped form ``alpha = 4 beta_e / V_t``,
  ``beta = alpha C_tp``, ``gamma = alpha C_d w sqrt(1/rho)`` that paper uses.
* "assumed" — values the chapter lost; each states its reason and a typical range.

Constructing a parameter set with a non-physical value (negative or zero mass, zero area, NaN)
raises :class:`ValueError` naming the field.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._checks import check_finite

__all__ = [
    "SeatParams",
    "TruckParams",
    "HydraulicParams",
    "ModelParams",
    "RigParams",
    "parameter_table",
]


def _p(default: float, unit: str, source: str, *, positive: bool = True) -> Any:
    """A dataclass field with unit, provenance and the sign rule its validation applies."""
    return field(default=default, metadata={"unit": unit, "source": source, "positive": positive})


class _Validated:
    """Mixin: checks every float field is finite and obeys its sign rule."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            name = f"{type(self).__name__}.{f.name}"
            v = check_finite(name, value)
            if f.metadata.get("positive", True):
                if v <= 0.0:
                    raise ValueError(f"{name} must be > 0 ({f.metadata['unit']}), got {value!r}")
            elif v < 0.0:
                raise ValueError(f"{name} must be >= 0 ({f.metadata['unit']}), got {value!r}")
            object.__setattr__(self, f.name, v)
        self._check_relations()

    def _check_relations(self) -> None:  # pragma: no cover - overridden where needed
        pass

    def replace(self, **changes: float):
        """A copy with some fields changed (validated again); unknown names raise TypeError."""
        names = {f.name for f in dataclasses.fields(self)}  # type: ignore[arg-type]
        unknown = set(changes) - names
        if unknown:
            raise TypeError(f"{type(self).__name__} has no field(s) {sorted(unknown)}; known: {sorted(names)}")
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)  # type: ignore[call-overload]


@dataclass(frozen=True)
class SeatParams(_Validated):
    """Driver-plus-seat mass and the seat suspension, eq. (34): ``F_h = k1 d + k2 d³ + c1 ḋ + c2 ḋ² sgn ḋ``."""

    mass: float = _p(70.0, "kg", "chapter sec. 4.2: 70 kg in the simulation (the parameter list says 100 kg)")
    mass_min: float = _p(50.0, "kg", "chapter sec. 4.2: m_hmin")
    mass_max: float = _p(100.0, "kg", "chapter sec. 4.2: m_hmax")
    k1: float = _p(1.0e3, "N/m", "chapter sec. 4.3: k_h1 = 1 kN/m")
    k2: float = _p(30.0, "N/m^3", "chapter sec. 4.3: k_h2 = 0.03 kN/m^3", positive=False)
    c1: float = _p(400.0, "N s/m", "chapter sec. 4.3: C_h1 = 0.4 kN s/m", positive=False)
    c2: float = _p(40.0, "N s^2/m^2", "chapter sec. 4.3: C_h2 = 0.04 kN s^2/m^2", positive=False)
    lateral_offset: float = _p(
        0.5, "m",
        "assumed (a_1, lost): driver seat centre from the truck centreline; typical 0.4-0.6 m",
    )
    stroke_limit: float = _p(
        0.1, "m",
        "assumed: seat suspension end stops at +-0.1 m from static position; truck seats have "
        "100-200 mm total travel",
    )

    def _check_relations(self) -> None:
        if not self.mass_min <= self.mass_max:
            raise ValueError(f"SeatParams.mass_min ({self.mass_min}) must be <= mass_max ({self.mass_max})")


@dataclass(frozen=True)
class TruckParams(_Validated):
    """One axle of the 5-DOF roll-and-bounce truck, eqs. (37)–(41), with dual tires each side.

    Tires 1, 2 run on the left track (lateral positions ``+(T+A)``, ``+T``), tires 3, 4 on the
    right (``-T``, ``-(T+A)``); suspension side 1 is at ``+S``, side 2 at ``-S``.
    """

    sprung_mass: float = _p(3300.0, "kg", "chapter sec. 4.3: m_s")
    unsprung_mass: float = _p(1000.0, "kg", "chapter sec. 4.3: m_u")
    sprung_roll_inertia: float = _p(
        2500.0, "kg m^2",
        "assumed (J_s, lost): 3300 kg with a 0.87 m roll radius of gyration; typical 1500-4000",
    )
    unsprung_roll_inertia: float = _p(
        600.0, "kg m^2",
        "assumed (J_u, lost): 1000 kg axle with wheels, 0.77 m radius of gyration; typical 400-900",
    )
    suspension_half_track: float = _p(
        0.5, "m", "assumed (S_i, lost): leaf springs 1.0 m apart; typical 0.45-0.55 m",
    )
    tire_half_track: float = _p(
        0.75, "m", "assumed (T_i, lost): inner dual tire 0.75 m from centre; typical 0.7-0.8 m",
    )
    dual_spacing: float = _p(
        0.35, "m", "assumed (A_i, lost): dual tire centre spacing; typical 0.30-0.38 m",
    )
    suspension_k1: float = _p(200e3, "N/m", "chapter sec. 4.3: k_s11 = k_s21 = 200 kN/m (per side)")
    suspension_k2: float = _p(18e3, "N/m^3", "chapter sec. 4.3: k_s12 = k_s22 = 18 kN/m^3", positive=False)
    suspension_c1: float = _p(50e3, "N s/m", "chapter sec. 4.3: C_s11 = C_s21 = 50 kN s/m", positive=False)
    suspension_c2: float = _p(5e3, "N s^2/m^2", "chapter sec. 4.3: C_s12 = C_s22 = 5 kN s^2/m^2", positive=False)
    tire_k1: float = _p(1200e3, "N/m", "chapter sec. 4.3: 1200 kN/m (per tire)")
    tire_k2: float = _p(98e3, "N/m^3", "chapter sec. 4.3: 98 kN/m^3", positive=False)
    tire_c1: float = _p(
        300e3, "N s/m",
        "chapter sec. 4.3: 300 kN s/m (per tire; far above the typical 1-5 kN s/m, errata; makes "
        "the axle modes stiff)", positive=False,
    )
    tire_c2: float = _p(75e3, "N s^2/m^2", "chapter sec. 4.3: 75 kN s^2/m^2", positive=False)


@dataclass(frozen=True)
class HydraulicParams(_Validated):
    """Four-way valve and double-acting piston between seat and cab floor, eqs. (35)–(36)."""

    piston_area: float = _p(3.35e-4, "m^2", "Fialho & Balas (2002): A")
    supply_pressure: float = _p(10.3425e6, "Pa", "Fialho & Balas (2002): P_s = 1500 psi")
    alpha: float = _p(4.515e13, "N/m^5", "Fialho & Balas (2002): alpha = 4 beta_e / V_t")
    beta: float = _p(1.0, "1/s", "Fialho & Balas (2002): beta = alpha C_tp (leakage)", positive=False)
    gamma: float = _p(
        1.545e9, "N/(m^(5/2) kg^(1/2))", "Fialho & Balas (2002): gamma = alpha C_d w sqrt(1/rho)",
    )
    spool_time_constant: float = _p(1.0 / 30.0, "s", "Fialho & Balas (2002): tau = 1/30 s")
    spool_travel: float = _p(
        3.0e-3, "m",
        "assumed (lost): +-3 mm spool stroke; full opening passes about 20 L/min, a no-load "
        "piston speed near 1 m/s (small servo valves: 10-40 L/min rated)",
    )
    relief_pressure: float = _p(
        0.9 * 10.3425e6, "Pa",
        "assumed (lost): cross-port relief at 90 % of supply; bounds |P_L| (and the force to "
        "about 3.1 kN); typical settings 80-100 % of supply",
    )

    def _check_relations(self) -> None:
        if self.relief_pressure >= self.supply_pressure:
            raise ValueError(
                "HydraulicParams.relief_pressure must be < supply_pressure so the valve's square "
                f"root (eq. 36) stays real; got {self.relief_pressure} >= {self.supply_pressure}"
            )

    @property
    def max_force(self) -> float:
        """Largest actuator force ``A·P_relief`` (N)."""
        return self.piston_area * self.relief_pressure

    @property
    def oil_stiffness(self) -> float:
        """Hydraulic spring ``alpha·A²`` of the trapped oil (N/m)."""
        return self.alpha * self.piston_area**2


@dataclass(frozen=True)
class RigParams(_Validated):
    """What the seat-test rig (``seat_env.dynamics.rig``) adds to the truck's seat: its end stops.

    The truck model flags a stroke beyond ``SeatParams.stroke_limit`` but puts no force there;
    on the shaker the low-frequency classes (EM1, EM2: about ±7.5 cm of platform travel) drive
    the seat into its stops, so the rig models them as a one-sided elastic buffer.
    """

    end_stop_stiffness: float = _p(
        1.0e5, "N/m",
        "assumed: rubber buffer at the stroke limit; arrests a 75 kg load arriving at 0.5 m/s "
        "within 14 mm (0.5 m v^2 = 0.5 k x^2); seat buffers: tens to a few hundred kN/m",
    )


@dataclass(frozen=True)
class ModelParams:
    """The full parameter set of the truck–seat–actuator model."""

    seat: SeatParams = field(default_factory=SeatParams)
    truck: TruckParams = field(default_factory=TruckParams)
    hydraulic: HydraulicParams = field(default_factory=HydraulicParams)

    def __post_init__(self) -> None:
        for name, kind in (("seat", SeatParams), ("truck", TruckParams), ("hydraulic", HydraulicParams)):
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"ModelParams.{name} must be a {kind.__name__}")

    def as_dict(self) -> dict[str, dict[str, float]]:
        return {"seat": self.seat.as_dict(), "truck": self.truck.as_dict(), "hydraulic": self.hydraulic.as_dict()}


# Packed layouts of the parameter arrays the compiled kernels read, one column per env.
SEAT_ONLY_PARAM_NAMES = ("mass", "k1", "k2", "c1", "c2")
#: The truck kernel's packed parameters, in column order: ``(packed name, ModelParams group, field)``.
#: :func:`pack_truck`, the kernel's column indices (``seat_env.dynamics.truck``) and the
#: randomiser's names (:func:`randomization_box`) all come from this one list.
TRUCK_PARAMS = (
    ("m_h", "seat", "mass"), ("k_h1", "seat", "k1"), ("k_h2", "seat", "k2"), ("c_h1", "seat", "c1"),
    ("c_h2", "seat", "c2"), ("a1", "seat", "lateral_offset"),
    ("m_s", "truck", "sprung_mass"), ("m_u", "truck", "unsprung_mass"), ("J_s", "truck", "sprung_roll_inertia"),
    ("J_u", "truck", "unsprung_roll_inertia"), ("S", "truck", "suspension_half_track"),
    ("T", "truck", "tire_half_track"), ("A_dual", "truck", "dual_spacing"),
    ("k_s1", "truck", "suspension_k1"), ("k_s2", "truck", "suspension_k2"), ("c_s1", "truck", "suspension_c1"),
    ("c_s2", "truck", "suspension_c2"), ("k_t1", "truck", "tire_k1"), ("k_t2", "truck", "tire_k2"),
    ("c_t1", "truck", "tire_c1"), ("c_t2", "truck", "tire_c2"),
    ("A", "hydraulic", "piston_area"), ("P_s", "hydraulic", "supply_pressure"), ("alpha", "hydraulic", "alpha"),
    ("beta", "hydraulic", "beta"), ("gamma", "hydraulic", "gamma"), ("tau", "hydraulic", "spool_time_constant"),
    ("x_v_max", "hydraulic", "spool_travel"), ("P_relief", "hydraulic", "relief_pressure"),
)
TRUCK_PARAM_NAMES = tuple(name for name, _, _ in TRUCK_PARAMS)


def pack_seat_only(seat: SeatParams) -> np.ndarray:
    """Column of the seat-only kernel's parameter array (see ``SEAT_ONLY_PARAM_NAMES``)."""
    return np.array([getattr(seat, n) for n in SEAT_ONLY_PARAM_NAMES], dtype=np.float64)


def pack_truck(p: ModelParams) -> np.ndarray:
    """Column of the truck kernel's parameter array (see ``TRUCK_PARAMS``)."""
    return np.array([getattr(getattr(p, group), f) for _, group, f in TRUCK_PARAMS], dtype=np.float64)


def parameter_table(params: ModelParams | None = None) -> list[dict[str, Any]]:
    """Rows ``{group, name, value, unit, source}`` for every parameter (for docs and ``seat-env list``)."""
    params = params or ModelParams()
    rows = []
    for group in ("seat", "truck", "hydraulic"):
        obj = getattr(params, group)
        for f in dataclasses.fields(obj):
            rows.append({"group": group, "name": f.name, "value": getattr(obj, f.name),
                         "unit": f.metadata["unit"], "source": f.metadata["source"]})
    return rows


#: Per-episode domain randomisation of ``TruckSeatRandom`` (uniform draws). Entries are
#: ``(group, field): (kind, low, high)`` with kind ``"abs"`` (SI values) or ``"rel"`` (factors on
#: the nominal value). Reasons: the driver-plus-seat mass spans the chapter's bounds
#: (sec. 4.2); seat, suspension and tire stiffness ±20/±20/±10 % (wear, load, tire pressure);
#: damping ±30 % (temperature, wear); effective bulk modulus ``β_e`` ±30 % (entrained air and
#: oil temperature, the usual dominant hydraulic uncertainty); leakage ``C_tp`` ×0.5–2 (wear).
#: The two hydraulic entries are factors on physical quantities inside the lumped
#: coefficients: ``α = 4β_e/V_t``, ``β = αC_tp`` and ``γ = αC_d w/√ρ`` all carry ``β_e``, so a
#: bulk-modulus factor scales ``α``, ``β`` and ``γ`` together (the valve's flow does not
#: change), and the leakage factor scales ``β`` alone.
RANDOMIZATION: dict[tuple[str, str], tuple[str, float, float]] = {
    ("seat", "mass"): ("abs", 50.0, 100.0),
    ("seat", "k1"): ("rel", 0.8, 1.2),
    ("seat", "c1"): ("rel", 0.7, 1.3),
    ("truck", "suspension_k1"): ("rel", 0.8, 1.2),
    ("truck", "suspension_c1"): ("rel", 0.7, 1.3),
    ("truck", "tire_k1"): ("rel", 0.9, 1.1),
    ("truck", "tire_c1"): ("rel", 0.7, 1.3),
    ("hydraulic", "bulk_modulus_factor"): ("rel", 0.7, 1.3),
    ("hydraulic", "leakage_factor"): ("rel", 0.5, 2.0),
}

_PACKED_NAME = {(group, f): name for name, group, f in TRUCK_PARAMS}
_FACTORS = {("hydraulic", "bulk_modulus_factor"), ("hydraulic", "leakage_factor")}


def _bounds(base: ModelParams, key: tuple[str, str], spec: tuple[str, float, float]) -> tuple[float, float]:
    kind, lo, hi = spec
    if kind == "abs" or key in _FACTORS:
        return lo, hi
    nominal = getattr(getattr(base, key[0]), key[1])
    return lo * nominal, hi * nominal


def randomization_box(base: ModelParams | None = None,
                      spec: dict[tuple[str, str], tuple[str, float, float]] | None = None) -> dict[str, tuple[float, float]]:
    """The randomisation box as packed kernel names -> (low, high) SI values.

    The hydraulic factors map onto ``alpha``, ``gamma`` (bulk modulus) and ``beta`` (bulk
    modulus × leakage); their box is the product of the factor ranges.
    """
    base = base or ModelParams()
    spec = RANDOMIZATION if spec is None else spec
    box = {_PACKED_NAME[k]: _bounds(base, k, v) for k, v in spec.items() if k not in _FACTORS}
    h = base.hydraulic
    fb = _bounds(base, ("hydraulic", "bulk_modulus_factor"), spec.get(("hydraulic", "bulk_modulus_factor"), ("rel", 1.0, 1.0)))
    fl = _bounds(base, ("hydraulic", "leakage_factor"), spec.get(("hydraulic", "leakage_factor"), ("rel", 1.0, 1.0)))
    if fb != (1.0, 1.0):
        box["alpha"] = (h.alpha * fb[0], h.alpha * fb[1])
        box["gamma"] = (h.gamma * fb[0], h.gamma * fb[1])
    if fb != (1.0, 1.0) or fl != (1.0, 1.0):
        box["beta"] = (h.beta * fb[0] * fl[0], h.beta * fb[1] * fl[1])
    return box


def sample_params(base: ModelParams, rng: np.random.Generator,
                  spec: dict[tuple[str, str], tuple[str, float, float]] | None = None) -> ModelParams:
    """One uniform draw from the randomisation box around ``base`` (validated)."""
    spec = RANDOMIZATION if spec is None else spec
    groups: dict[str, dict[str, float]] = {"seat": {}, "truck": {}, "hydraulic": {}}
    factors = {"bulk_modulus_factor": 1.0, "leakage_factor": 1.0}
    for key, v in spec.items():
        lo, hi = _bounds(base, key, v)
        draw = float(rng.uniform(lo, hi))
        if key in _FACTORS:
            factors[key[1]] = draw
        else:
            groups[key[0]][key[1]] = draw
    h = base.hydraulic
    fb, fl = factors["bulk_modulus_factor"], factors["leakage_factor"]
    if fb != 1.0 or fl != 1.0:
        groups["hydraulic"].update(alpha=h.alpha * fb, gamma=h.gamma * fb, beta=h.beta * fb * fl)
    return ModelParams(seat=base.seat.replace(**groups["seat"]),
                       truck=base.truck.replace(**groups["truck"]),
                       hydraulic=base.hydraulic.replace(**groups["hydraulic"]))


def randomization_bounds(base: ModelParams | None = None,
                         spec: dict[tuple[str, str], tuple[str, float, float]] | None = None) -> dict[str, tuple[float, float]]:
    """The randomisation ranges as ``"group.field" -> (low, high)`` (factors stay factors).

    What ``nominal_params["bounds"]`` publishes to controllers on ``TruckSeatRandom``.
    """
    base = base or ModelParams()
    spec = RANDOMIZATION if spec is None else spec
    return {f"{g}.{n}": _bounds(base, (g, n), v) for (g, n), v in spec.items()}
