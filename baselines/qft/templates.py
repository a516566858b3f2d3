"""Plant templates on the Nichols plane (chapter section 2.1, eq. (10)).

The template of a plant family at a frequency ``ω`` is the set ``{P(λ, iω) : λ ∈ Λ}`` drawn on the
Nichols plane ``N = {(φ, r)}`` with ``r = 20 log10 |P|`` in dB (chapter eq. (10)) and ``φ`` the phase
in degrees (the chapter uses radians on ``[−2π, 0]``; degrees are the usual QFT plotting unit).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from .plant import UncertainPlant, freqresp

__all__ = ["Template", "templates", "nichols_coords"]


def nichols_coords(z: np.ndarray | complex, ref_phase_deg: np.ndarray | float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Nichols coordinates ``(phase in degrees, 20 log10 |z| in dB)`` of complex values.

    The phase is taken in ``[−360°, 0°)`` or, if ``ref_phase_deg`` is given, within ±180° of it
    (so a template stays in one piece around the nominal point).
    """
    z = np.asarray(z, dtype=complex)
    ph = np.degrees(np.angle(z))
    if ref_phase_deg is None:
        ph = np.mod(ph, 360.0) - 360.0
    else:
        ref = np.asarray(ref_phase_deg, float)
        ph = ref + (np.mod(ph - ref + 180.0, 360.0) - 180.0)
    with np.errstate(divide="ignore"):
        mag = 20.0 * np.log10(np.abs(z))
    return ph, mag


@dataclass
class Template:
    """The template at one frequency: one point per plant of the parameter sample.

    Attributes: ``omega`` (rad/s), ``phase_deg``, ``mag_db`` (arrays over the sample),
    ``params`` (the sample), and the nominal point ``nominal_phase_deg``, ``nominal_mag_db``.
    """

    omega: float
    phase_deg: np.ndarray
    mag_db: np.ndarray
    params: list[dict[str, float]]
    nominal_phase_deg: float
    nominal_mag_db: float

    @property
    def mag_span_db(self) -> float:
        """Height of the template in dB (max − min magnitude)."""
        return float(np.max(self.mag_db) - np.min(self.mag_db))

    @property
    def phase_span_deg(self) -> float:
        """Width of the template in degrees."""
        return float(np.max(self.phase_deg) - np.min(self.phase_deg))


def templates(
    plant: UncertainPlant,
    omegas: Sequence[float] | np.ndarray,
    n_grid: int | Mapping[str, int] = 5,
    n_edge: int = 0,
    params: Sequence[Mapping[str, float]] | None = None,
) -> list[Template]:
    """Templates of ``plant`` at each frequency in ``omegas`` (rad/s).

    The sample is ``params`` if given, otherwise the tensor grid with ``n_grid`` points per axis plus,
    when ``n_edge >= 2``, ``n_edge`` points along every edge of the box (the boundary of a template of a
    multilinear family is the image of the box's boundary, so edges sharpen the outline).
    """
    omegas = np.atleast_1d(np.asarray(omegas, float))
    if omegas.size == 0 or np.any(omegas <= 0) or not np.all(np.isfinite(omegas)):
        raise ValueError("omegas: need finite positive frequencies in rad/s")
    if params is None:
        params = plant.box.grid(n_grid) + (plant.box.edges(n_edge) if n_edge >= 2 else [])
    params = [dict(p) for p in params]
    if not params:
        raise ValueError("params: empty parameter sample")
    resp = plant.response(omegas, params)
    p0 = freqresp(plant.p0, omegas)
    nph, nmag = nichols_coords(p0)
    out = []
    for k, w in enumerate(omegas):
        ph, mag = nichols_coords(resp[:, k], nph[k])
        out.append(Template(float(w), ph, mag, params, float(nph[k]), float(nmag[k])))
    return out
