"""Uncertain plant families for QFT (chapter section 2.1, eq. (2)).

A plant family is ``P = P(λ, s)[1 + Δ]``, ``λ ∈ Λ``, ``|Δ(iω)| < W₂(ω)`` (chapter eq. (2)).
Here ``Λ`` is an axis-aligned parameter box (:class:`ParameterBox`) and ``P(λ, s)`` is any callable
returning a python-control :class:`control.TransferFunction` for a parameter dictionary.

Frequencies are in rad/s throughout; ``s`` is the Laplace variable in 1/s.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import control
import numpy as np

__all__ = [
    "ParameterBox",
    "UncertainPlant",
    "freqresp",
    "minimum_phase_allpass_split",
    "as_tf",
]

PlantFactory = Callable[..., control.TransferFunction]


def as_tf(sys: control.TransferFunction | float) -> control.TransferFunction:
    """Return ``sys`` as a SISO :class:`control.TransferFunction` (a number becomes a static gain)."""
    if isinstance(sys, control.TransferFunction):
        if sys.ninputs != 1 or sys.noutputs != 1:
            raise ValueError("sys: only SISO transfer functions are supported")
        return sys
    if np.isscalar(sys):
        return control.tf([float(sys)], [1.0])
    raise ValueError(f"sys: expected a control.TransferFunction or a number, got {type(sys).__name__}")


def _numden(sys: control.TransferFunction) -> tuple[np.ndarray, np.ndarray]:
    sys = as_tf(sys)
    return np.atleast_1d(np.asarray(sys.num[0][0], float)), np.atleast_1d(np.asarray(sys.den[0][0], float))


def freqresp(sys: control.TransferFunction | float, omega: np.ndarray | float) -> np.ndarray:
    """Complex frequency response ``sys(iω)`` for ``omega`` in rad/s (vectorised polynomial evaluation)."""
    num, den = _numden(as_tf(sys))
    s = 1j * np.asarray(omega, dtype=float)
    return np.polyval(num, s) / np.polyval(den, s)


def minimum_phase_allpass_split(
    sys: control.TransferFunction, tol: float = 1e-9
) -> tuple[control.TransferFunction, control.TransferFunction]:
    """Split ``P = P_m P_a`` into minimum-phase and all-pass factors (chapter section 2.1, after eq. (6)).

    Every right-half-plane zero ``z`` (``Re z > tol``) goes into the all-pass factor as
    ``(z − s)/(z̄ + s)``, so ``|P_a(iω)| = 1`` and ``P_a(0) = 1``; ``P_m`` carries the mirrored zero
    ``−z̄``. Example (chapter design example): ``k(1−bs)/(s(1+ds))`` gives
    ``P_a = (1−bs)/(1+bs)`` and ``P_m = k(1+bs)/(s(1+ds))``.

    Poles are left in ``P_m`` (the chapter's plants are stable apart from an integrator); zeros on the
    imaginary axis count as minimum phase. Time delays are not represented.
    """
    num, den = _numden(sys)
    num = np.trim_zeros(num, "f")
    if num.size == 0:
        raise ValueError("sys: the zero transfer function has no minimum-phase/all-pass split")
    lead = num[0]
    zeros = np.roots(num)
    rhp = zeros[zeros.real > tol]
    lhp = zeros[zeros.real <= tol]
    # P_a = prod (z - s)/(conj(z) + s) = prod (-1)(s - z)/(s + conj(z))
    a_num = np.real_if_close(np.poly(rhp) * (-1.0) ** len(rhp)) if len(rhp) else np.array([1.0])
    a_den = np.real_if_close(np.poly(-np.conj(rhp))) if len(rhp) else np.array([1.0])
    m_num = lead * np.real_if_close(np.poly(np.concatenate([lhp, -np.conj(rhp)]))) * (-1.0) ** len(rhp)
    pm = control.tf(np.real(m_num), den)
    pa = control.tf(np.real(a_num), np.real(a_den))
    return pm, pa


@dataclass(frozen=True)
class ParameterBox:
    """Axis-aligned parameter box ``Λ = Π_j [lower_j, upper_j]`` (chapter eq. (2)).

    Parameters
    ----------
    bounds:
        Mapping ``name -> (lower, upper)``. A degenerate interval (``lower == upper``) is a fixed
        parameter. Raises ``ValueError`` for an empty box, non-finite values or ``lower > upper``.
    """

    bounds: Mapping[str, tuple[float, float]]

    def __post_init__(self) -> None:
        if not self.bounds:
            raise ValueError("bounds: the parameter box is empty")
        clean: dict[str, tuple[float, float]] = {}
        for name, iv in self.bounds.items():
            try:
                lo, hi = (float(v) for v in iv)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"bounds[{name!r}]: expected (lower, upper), got {iv!r}") from exc
            if not (np.isfinite(lo) and np.isfinite(hi)):
                raise ValueError(f"bounds[{name!r}]: limits must be finite, got {iv!r}")
            if lo > hi:
                raise ValueError(f"bounds[{name!r}]: lower {lo} > upper {hi}")
            clean[str(name)] = (lo, hi)
        object.__setattr__(self, "bounds", clean)

    @property
    def names(self) -> list[str]:
        return list(self.bounds)

    @property
    def lower(self) -> np.ndarray:
        return np.array([b[0] for b in self.bounds.values()])

    @property
    def upper(self) -> np.ndarray:
        return np.array([b[1] for b in self.bounds.values()])

    def contains(self, params: Mapping[str, float], tol: float = 1e-12) -> bool:
        """Whether ``params`` lies in the box."""
        return all(lo - tol <= float(params[n]) <= hi + tol for n, (lo, hi) in self.bounds.items())

    def grid(self, n: int | Mapping[str, int] = 5) -> list[dict[str, float]]:
        """Tensor grid with ``n`` points per (non-degenerate) axis, box edges included."""
        axes = []
        for name, (lo, hi) in self.bounds.items():
            k = n[name] if isinstance(n, Mapping) else n
            if int(k) < 1:
                raise ValueError(f"n: need at least one grid point per axis, got {k}")
            if hi > lo and int(k) > 1:
                axes.append(np.linspace(lo, hi, int(k)))
            else:  # fixed parameter, or a single point: the interval's midpoint
                axes.append(np.array([(lo + hi) / 2]))
        return [dict(zip(self.names, map(float, pt))) for pt in itertools.product(*axes)]

    def vertices(self) -> list[dict[str, float]]:
        """The ``2^m`` corners of the box (duplicates removed for fixed parameters)."""
        axes = [sorted({lo, hi}) for lo, hi in self.bounds.values()]
        return [dict(zip(self.names, map(float, pt))) for pt in itertools.product(*axes)]

    def edges(self, n: int = 9) -> list[dict[str, float]]:
        """Points on every edge of the box: ``n`` points along each edge (vertices included)."""
        if n < 2:
            raise ValueError(f"n: need at least 2 points per edge, got {n}")
        pts: dict[tuple, dict[str, float]] = {}
        names = self.names
        for j, name in enumerate(names):
            lo, hi = self.bounds[name]
            others = [sorted({self.bounds[m][0], self.bounds[m][1]}) for m in names if m != name]
            for corner in itertools.product(*others):
                for v in np.linspace(lo, hi, n):
                    vals = list(corner)
                    vals.insert(j, float(v))
                    key = tuple(round(x, 12) for x in vals)
                    pts[key] = dict(zip(names, vals))
        return list(pts.values())

    def to_unit(self, params: Mapping[str, float]) -> np.ndarray:
        """Map parameters to ``[0, 1]^m`` (fixed parameters map to 0)."""
        lo, hi = self.lower, self.upper
        x = np.array([float(params[n]) for n in self.names])
        span = np.where(hi > lo, hi - lo, 1.0)
        return (x - lo) / span

    def from_unit(self, u: np.ndarray) -> dict[str, float]:
        """Inverse of :meth:`to_unit` (clipped to the box)."""
        lo, hi = self.lower, self.upper
        x = lo + np.clip(np.asarray(u, float), 0.0, 1.0) * (hi - lo)
        return dict(zip(self.names, map(float, x)))


@dataclass
class UncertainPlant:
    """A QFT plant family ``P(λ, s)[1 + Δ]`` (chapter eq. (2)).

    Parameters
    ----------
    factory:
        ``factory(**params) -> control.TransferFunction`` giving ``P(λ, s)``.
    box:
        The parameter box ``Λ`` (:class:`ParameterBox` or a mapping ``name -> (lower, upper)``).
    nominal:
        Parameters of the nominal plant ``P_0`` (must lie in the box); default: the box centre.
    w2:
        Optional multiplicative unstructured-uncertainty weight ``W₂(s)`` (``|Δ(iω)| < |W₂(iω)|``).
    """

    factory: PlantFactory
    box: ParameterBox | Mapping[str, tuple[float, float]]
    nominal: Mapping[str, float] | None = None
    w2: control.TransferFunction | None = None
    _cache: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        if not callable(self.factory):
            raise ValueError("factory: must be callable returning a control.TransferFunction")
        if not isinstance(self.box, ParameterBox):
            self.box = ParameterBox(self.box)
        if self.nominal is None:
            self.nominal = dict(zip(self.box.names, (self.box.lower + self.box.upper) / 2))
        missing = set(self.box.names) - set(self.nominal)
        if missing:
            raise ValueError(f"nominal: missing parameters {sorted(missing)}")
        if not self.box.contains(self.nominal):
            raise ValueError(f"nominal: {dict(self.nominal)} lies outside the parameter box")
        self.nominal = {n: float(self.nominal[n]) for n in self.box.names}
        if self.w2 is not None:
            self.w2 = as_tf(self.w2)

    def plant(self, params: Mapping[str, float] | None = None) -> control.TransferFunction:
        """``P(λ, s)`` for ``params`` (default: the nominal ``P_0``)."""
        p = self.nominal if params is None else params
        return as_tf(self.factory(**{n: float(p[n]) for n in self.box.names}))

    @property
    def p0(self) -> control.TransferFunction:
        """The nominal plant ``P_0``."""
        return self.plant(None)

    def nominal_split(self) -> tuple[control.TransferFunction, control.TransferFunction]:
        """``(P_m0, P_a0)`` with ``P_0 = P_m0 P_a0`` (chapter section 2.1)."""
        return minimum_phase_allpass_split(self.p0)

    def response(self, omega: np.ndarray, params: Sequence[Mapping[str, float]]) -> np.ndarray:
        """Frequency responses ``P(λ_j, iω_k)`` as an array of shape ``(len(params), len(omega))``."""
        omega = np.atleast_1d(np.asarray(omega, float))
        return np.array([freqresp(self.plant(p), omega) for p in params])
