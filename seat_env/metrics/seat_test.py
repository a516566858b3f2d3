"""What a seat test measures (ISO 10326-1): the SEAT value, and the mean seated body's
seat-to-head transmissibility of ISO 5982 that a seated-body model is checked against.

**SEAT** (seat effective amplitude transmissibility, ISO 10326-1) is the ratio of the
frequency-weighted r.m.s. accelerations on the seat cushion and on the platform,

    SEAT = a_wS / a_wP,

with the weighting the application standard names (``Wk`` for vertical whole-body vibration,
ISO 2631-1). For a linear seat with transmissibility ``H(f)`` on a platform of acceleration PSD
``G_P(f)`` it is the spectral ratio

    SEAT² = ∫ G_P |H|² |W_k|² df / ∫ G_P |W_k|² df.

The standard itself sets no pass/fail limit; the machine standards do, and none is declared here.

**ISO 5982:2001, Annex C**: the mean seat-to-head transmissibility of seated adults (49–93 kg,
no backrest, 0.5–20 Hz),

    H(s) = K Π_{i=1..3} (s² + A_i s + B_i) / Π_{j=1..4} (s² + C_j s + D_j),   s = j·f (f in Hz),

with the constants :data:`ISO5982_K`, ``_A``, ``_B``, ``_C``, ``_D``; ``|H|`` is 1.472 at 4 Hz and
peaks at 1.50 near 4.48 Hz.
"""

from __future__ import annotations

import math

import numpy as np

from .weighting import frequency_weighted, weighting_magnitude

__all__ = ["seat_value", "seat_value_parts", "seat_value_spectral", "ISO5982_K", "ISO5982_A", "ISO5982_B", "ISO5982_C", "ISO5982_D",
           "ISO5982_RANGE_HZ", "ISO5982_MASS_RANGE_KG", "iso5982_seat_to_head"]

ISO5982_K = 275.0
ISO5982_A = (13.16, 4.24, 3.62)
ISO5982_B = (149.65, 38.0, 9.83)
ISO5982_C = (28.21, 10.69, 3.67, 3.78)
ISO5982_D = (324.0, 121.0, 30.25, 12.96)
#: Where ISO 5982's curves are defined, Hz, and the body masses they describe, kg.
ISO5982_RANGE_HZ = (0.5, 20.0)
ISO5982_MASS_RANGE_KG = (49.0, 93.0)


def iso5982_seat_to_head(f) -> np.ndarray:
    """ISO 5982 Annex C's mean seat-to-head transmissibility (complex, dimensionless) at ``f`` Hz;
    ``ValueError`` for a frequency outside the standard's 0.5–20 Hz."""
    f = np.asarray(f, dtype=float)
    lo, hi = ISO5982_RANGE_HZ
    if f.size and (not np.all(np.isfinite(f)) or f.min() < lo or f.max() > hi):
        raise ValueError(f"f: ISO 5982 gives the transmissibility over {lo}-{hi} Hz only, got {f.min()}-{f.max()} Hz")
    s = 1j * f  # the standard's own variable: s = j f with f in Hz
    num = ISO5982_K * np.prod([s * s + a * s + b for a, b in zip(ISO5982_A, ISO5982_B)], axis=0)
    den = np.prod([s * s + c * s + d for c, d in zip(ISO5982_C, ISO5982_D)], axis=0)
    return num / den


def _weighted_rms(accel: np.ndarray, fs: float, t_start: float) -> float:
    aw = frequency_weighted(accel, fs, "Wk", method="fft")
    k = int(round(t_start * fs))
    return math.sqrt(float(np.mean(aw[k:] ** 2)))


def seat_value_parts(platform_accel, cushion_accel, fs: float, t_start: float = 0.0) -> dict[str, float]:
    """SEAT of a test run and its parts: ``awk_platform`` (a_wP) and ``awk_seat`` (a_wS), the
    ``Wk``-weighted r.m.s. (ISO 2631-1; zero-phase) of the platform and the cushion acceleration
    records (m/s², sampled at ``fs`` Hz) from ``t_start`` s on, in m/s², and ``seat_value`` =
    a_wS / a_wP. A platform that did not move has no SEAT (``ValueError``)."""
    p = np.asarray(platform_accel, dtype=float)
    c = np.asarray(cushion_accel, dtype=float)
    if p.shape != c.shape or p.ndim != 1 or p.size < 2:
        raise ValueError(f"platform_accel and cushion_accel must be 1-D records of one length, got {p.shape} and {c.shape}")
    a_p, a_s = _weighted_rms(p, fs, t_start), _weighted_rms(c, fs, t_start)
    if not a_p > 0:
        raise ValueError("platform_accel: the platform did not move (a_wP = 0)")
    return {"seat_value": a_s / a_p, "awk_platform": a_p, "awk_seat": a_s}


def seat_value(platform_accel, cushion_accel, fs: float, t_start: float = 0.0) -> float:
    """SEAT of a test run: ``a_wS / a_wP`` of the cushion and the platform acceleration records
    (m/s², sampled at ``fs`` Hz), ``Wk``-weighted (ISO 2631-1; zero-phase), from ``t_start`` s on
    (:func:`seat_value_parts`)."""
    return seat_value_parts(platform_accel, cushion_accel, fs, t_start)["seat_value"]


def seat_value_spectral(platform_psd, transmissibility, f) -> float:
    """SEAT of a linear seat from the platform's acceleration PSD and the seat's transmissibility
    (callables of frequency in Hz; ``transmissibility`` may be complex) over the grid ``f`` (Hz)."""
    f = np.asarray(f, dtype=float)
    g = np.asarray(platform_psd(f), dtype=float) * weighting_magnitude(f, "Wk") ** 2
    return math.sqrt(float(np.trapezoid(g * np.abs(transmissibility(f)) ** 2, f) / np.trapezoid(g, f)))
