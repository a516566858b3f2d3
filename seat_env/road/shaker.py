"""The laboratory input classes of the suspension-seat test (ISO 10326-1) and their generator.

A seat is tested on a shaker whose platform moves with a standard random vertical acceleration:
Gaussian white noise through a Butterworth high-pass and low-pass filter, scaled to a target
unweighted r.m.s. in a stated band, with 0.5 s cosine tapers at both ends (as the University of
Southampton's HVLab toolbox generates them). The target PSD of a class is

    G(f) = G0 · |H_hp(f)|² · |H_lp(f)|²,   |H_hp|² = (f/f_hp)^(2 n_hp) / (1 + (f/f_hp)^(2 n_hp)),
                                           |H_lp|² = 1 / (1 + (f/f_lp)^(2 n_lp)),

with a tolerance of ±10 % of its maximum. The classes are those of the machine standards (ISO 7096
for earth-moving machinery: EM1–EM9; EN 13490 for industrial trucks: IT1–IT4; ISO 5007 for
agricultural tractors: AG1–AG3), as :data:`INPUT_CLASSES` lists them with their source. The
standards set no pass/fail limit here: SEAT limits belong to the machine standards and are not
declared by this module.

Readings (``docs/seat-test.md``): EM7 is given as G0 = 9.25 (m/s²)²/Hz and 2.36 m/s², but that
PSD integrates to 2.25 m/s² over its band; AG1 has the same filters and G0 with 2.26 m/s², and
every other class's r.m.s. agrees with its PSD to 0.3 %, so 2.36 is read as a misprint of 2.26
and G0 is kept. The AG classes' band is not stated; their eight-pole filters confine the PSD to
well inside 0.89–17.78 Hz, taken as their band (0.89–11.22 Hz gives the same r.m.s. to 0.1 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["InputClass", "INPUT_CLASSES", "TAPER_S", "PSD_TOLERANCE", "input_class", "target_psd",
           "platform_acceleration"]

#: Length of the raised-cosine taper at each end of a generated signal, s.
TAPER_S = 0.5
#: How far a generated signal's PSD may lie from its class's, as a fraction of the class's PSD maximum.
PSD_TOLERANCE = 0.10


@dataclass(frozen=True)
class InputClass:
    """One input class: Butterworth corners (Hz) and orders, the PSD's level ``g0``
    ((m/s²)²/Hz), the target unweighted r.m.s. ``rms`` (m/s²) over ``band`` (Hz), and its source."""

    name: str
    hp_hz: float
    hp_poles: int
    lp_hz: float
    lp_poles: int
    g0: float
    rms: float
    band: tuple[float, float]
    source: str


_EM = "ISO 7096 (earth-moving machinery), as the HVLab toolbox generates it"
_IT = "EN 13490 (industrial trucks), as the HVLab toolbox generates it"
_AG = "ISO 5007 (agricultural tractors), as the HVLab toolbox generates it"
_NARROW, _WIDE = (0.89, 11.22), (0.89, 17.78)

#: Every class by name (IT2 is EM8's input and IT3 EM4's, as the standard reuses them).
INPUT_CLASSES: dict[str, InputClass] = {c.name: c for c in (
    InputClass("EM1", 1.5, 4, 2.5, 4, 2.82, 1.71, _NARROW, _EM),
    InputClass("EM2", 1.5, 4, 3.0, 4, 2.72, 2.05, _NARROW, _EM),
    InputClass("EM3", 1.5, 4, 3.0, 4, 1.93, 1.73, _NARROW, _EM),
    InputClass("EM4", 1.5, 4, 3.0, 4, 0.60, 0.96, _NARROW, _EM),
    InputClass("EM5", 1.5, 4, 3.5, 1, 1.11, 1.94, _WIDE, _EM),
    InputClass("EM6", 6.5, 2, 9.0, 2, 0.79, 1.65, _WIDE, _EM),
    InputClass("EM7", 3.0, 8, 3.5, 8, 9.25, 2.26, _NARROW, _EM + "; r.m.s. read as 2.26 (printed 2.36: module docstring)"),
    InputClass("EM8", 3.0, 4, 3.0, 2, 1.45, 1.05, _WIDE, _EM),
    InputClass("EM9", 3.5, 4, 4.0, 2, 2.10, 1.63, _WIDE, _EM),
    InputClass("IT1", 4.5, 4, 5.0, 2, 1.66, 1.58, _WIDE, _IT),
    InputClass("IT2", 3.0, 4, 3.0, 2, 1.45, 1.05, _WIDE, _IT + " (EM8's input)"),
    InputClass("IT3", 1.5, 4, 3.0, 4, 0.60, 0.96, _NARROW, _IT + " (EM4's input)"),
    InputClass("IT4", 1.5, 4, 3.0, 4, 1.64, 1.59, _WIDE, _IT),
    InputClass("AG1", 3.0, 8, 3.5, 8, 9.25, 2.26, _WIDE, _AG + "; band not stated, read as 0.89-17.78 Hz"),
    InputClass("AG2", 2.1, 8, 2.6, 8, 7.22, 1.94, _WIDE, _AG + "; band not stated, read as 0.89-17.78 Hz"),
    InputClass("AG3", 1.95, 8, 2.45, 8, 5.85, 1.74, _WIDE, _AG + "; band not stated, read as 0.89-17.78 Hz"),
)}


def input_class(name: str | InputClass) -> InputClass:
    """The class of that name; ``ValueError`` naming it and the known classes otherwise."""
    if isinstance(name, InputClass):
        return name
    if name not in INPUT_CLASSES:
        raise ValueError(f"unknown input class {name!r}; known: {', '.join(INPUT_CLASSES)}")
    return INPUT_CLASSES[name]


def target_psd(name: str | InputClass, f: np.ndarray) -> np.ndarray:
    """The class's acceleration PSD at frequencies ``f`` (Hz), (m/s²)²/Hz (module docstring)."""
    c = input_class(name)
    f = np.abs(np.asarray(f, dtype=float))
    hp = (f / c.hp_hz) ** (2 * c.hp_poles)
    return c.g0 * hp / (1.0 + hp) / (1.0 + (f / c.lp_hz) ** (2 * c.lp_poles))


def _band_rms(x: np.ndarray, fs: float, band: tuple[float, float]) -> float:
    """The r.m.s. of ``x`` within ``band`` (Hz), from its discrete Fourier transform (Parseval)."""
    spec = np.fft.rfft(x)
    f = np.fft.rfftfreq(x.size, 1.0 / fs)
    inside = (f >= band[0]) & (f <= band[1])
    return math.sqrt(2.0 * float(np.sum(np.abs(spec[inside]) ** 2)) / x.size ** 2)


def platform_acceleration(name: str | InputClass, duration: float, fs: float = 1000.0,
                          seed: int | None = None) -> np.ndarray:
    """A platform acceleration of the class, m/s², sampled at ``fs`` Hz for ``duration`` s.

    Gaussian white noise (``numpy.random.default_rng(seed)``) through the class's Butterworth
    high-pass and low-pass filters (``scipy.signal.butter``, digital, bilinear), scaled so that its
    unweighted r.m.s. within the class's band is the class's, then tapered over :data:`TAPER_S`
    at both ends with raised cosines. The same seed gives the same signal."""
    from scipy import signal

    c = input_class(name)
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 2 * TAPER_S):
        raise ValueError(f"duration must be a number of seconds > {2 * TAPER_S} (the two tapers), got {duration!r}")
    if not (isinstance(fs, (int, float)) and math.isfinite(fs) and fs > 4 * c.band[1]):
        raise ValueError(f"fs must be a sampling rate well above the band's top {c.band[1]} Hz (> {4 * c.band[1]}), "
                         f"got {fs!r}")
    n = int(round(duration * fs))
    rng = np.random.default_rng(seed)
    x = rng.standard_normal(n)
    for btype, fc, poles in (("highpass", c.hp_hz, c.hp_poles), ("lowpass", c.lp_hz, c.lp_poles)):
        x = signal.sosfilt(signal.butter(poles, fc, btype, fs=fs, output="sos"), x)  # PSD x |H|^2 of its poles
    x *= c.rms / _band_rms(x, fs, c.band)
    k = int(round(TAPER_S * fs))
    ramp = 0.5 * (1.0 - np.cos(np.pi * np.arange(k) / k))
    x[:k] *= ramp
    x[n - k:] *= ramp[::-1]
    return x
