"""ISO 2631-1 frequency weightings: analytic magnitude, digital filter, causal stepper.

Source
------
ISO 2631-1:1997, Annex A (normative), Table A.2 and equations (A.1)-(A.5);
the same parameters are restated in ISO 8041:2005 Table 3 (which adds the
gain ``K`` and the exact ``Q1 = Q2 = 1/sqrt(2)``; ``Wb`` comes from
ISO 2631-4:2001 / ISO 8041).

The weighting is the product of four analog sections (``s = j 2 pi f``)::

    band-limiting high pass  H_h(s) = s^2 / (s^2 + w1 s / Q1 + w1^2)
    band-limiting low pass   H_l(s) = w2^2 / (s^2 + w2 s / Q2 + w2^2)
    a-v transition           H_t(s) = (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2)
    upward step              H_s(s) = (s^2 + s w5/Q5 + w5^2) / (s^2 + s w6/Q6 + w6^2)
                                    = (w5/w6)^2 (1 + s/(Q5 w5) + s^2/w5^2)
                                                / (1 + s/(Q6 w6) + s^2/w6^2)
    W(s) = K * H_h * H_l * H_t * H_s,        w_i = 2 pi f_i

A parameter given as infinity in the table removes the corresponding factor
(e.g. ``f3 = inf`` makes the transition numerator 1; ``f5 = f6 = inf`` makes
``H_s = 1``).

Discretisation
--------------
Each analog second-order section is mapped to the z-domain separately by the
bilinear transform with *per-corner pre-warping*: every corner angular
frequency ``w_i`` is replaced by ``w_i' = 2 fs tan(w_i / (2 fs))`` (quality
factors unchanged) before ``s -> 2 fs (z - 1)/(z + 1)``, so each corner lands
exactly on its analog frequency. Corners at or above ``0.45 fs`` are not
pre-warped (``tan`` would blow up). At ``fs = 1000 Hz`` the digital ``Wk``
and ``Wd`` stay within 0.025 dB of the analytic curve over 0.1-31.5 Hz,
0.13 dB up to 80 Hz and 0.30 dB at 100 Hz (the residual is the bilinear
frequency-axis warping between corners); the absolute magnitude error is
below 5e-3 (Wk, peak gain 1.05) all the way to ``fs/2``. See
``docs/metrics.md`` and ``tests/test_metrics_weighting.py``.

The resulting second-order sections use scipy's ``sos`` layout
``[b0, b1, b2, 1, a1, a2]`` and direct-form-II-transposed state exactly as
``scipy.signal.sosfilt``, so :func:`frequency_weighted` (offline) and
:class:`CausalWeighting` (per step) give the same numbers.
"""

from __future__ import annotations

import math

import numpy as np

from ._kernels import as_kernel_vec, sos_step as _sos_step

__all__ = [
    "WEIGHTING_PARAMETERS",
    "weighting_magnitude",
    "weighting_sos",
    "frequency_weighted",
    "butter_highpass_sos",
    "CausalSOS",
    "CausalWeighting",
]

_INF = math.inf
_Q_BW = 1.0 / math.sqrt(2.0)

#: ISO 2631-1:1997 Table A.2 / ISO 8041:2005 Table 3 parameters.
#: Keys: f1, Q1, f2, Q2 (band limiting), f3, f4, Q4 (a-v transition),
#: f5, Q5, f6, Q6 (upward step), K (gain). Frequencies in Hz.
WEIGHTING_PARAMETERS: dict[str, dict[str, float]] = {
    # vertical whole-body, seated/standing/recumbent (ISO 2631-1 Table 1/A.2)
    "Wk": dict(f1=0.4, Q1=_Q_BW, f2=100.0, Q2=_Q_BW, f3=12.5, f4=12.5, Q4=0.63,
               f5=2.37, Q5=0.91, f6=3.35, Q6=0.91, K=1.0),
    # horizontal whole-body
    "Wd": dict(f1=0.4, Q1=_Q_BW, f2=100.0, Q2=_Q_BW, f3=2.0, f4=2.0, Q4=0.63,
               f5=_INF, Q5=1.0, f6=_INF, Q6=1.0, K=1.0),
    # seat-back fore-aft
    "Wc": dict(f1=0.4, Q1=_Q_BW, f2=100.0, Q2=_Q_BW, f3=8.0, f4=8.0, Q4=0.63,
               f5=_INF, Q5=1.0, f6=_INF, Q6=1.0, K=1.0),
    # rotational
    "We": dict(f1=0.4, Q1=_Q_BW, f2=100.0, Q2=_Q_BW, f3=1.0, f4=1.0, Q4=0.63,
               f5=_INF, Q5=1.0, f6=_INF, Q6=1.0, K=1.0),
    # motion sickness (vertical)
    "Wf": dict(f1=0.08, Q1=_Q_BW, f2=0.63, Q2=_Q_BW, f3=_INF, f4=0.25, Q4=0.86,
               f5=0.0625, Q5=0.80, f6=0.10, Q6=0.80, K=1.0),
    # vertical, recumbent head
    "Wj": dict(f1=0.4, Q1=_Q_BW, f2=100.0, Q2=_Q_BW, f3=_INF, f4=_INF, Q4=1.0,
               f5=3.75, Q5=0.91, f6=5.32, Q6=0.91, K=1.0),
    # vertical, rail vehicles (ISO 2631-4:2001 Table A.1, ISO 8041 Table 3)
    "Wb": dict(f1=0.4, Q1=_Q_BW, f2=100.0, Q2=_Q_BW, f3=16.0, f4=16.0, Q4=0.55,
               f5=2.5, Q5=0.9, f6=4.0, Q6=0.95, K=1.024),
}


def _check_kind(kind: str) -> dict[str, float]:
    try:
        return WEIGHTING_PARAMETERS[kind]
    except (KeyError, TypeError):
        raise ValueError(
            f"kind: unknown weighting {kind!r}; expected one of "
            f"{sorted(WEIGHTING_PARAMETERS)}"
        ) from None


def _check_fs(fs: float) -> float:
    fs = float(fs)
    if not np.isfinite(fs) or fs <= 0.0:
        raise ValueError(f"fs: sampling rate must be positive and finite, got {fs!r}")
    return fs


def _analog_sections(p: dict[str, float]) -> list[tuple[str, tuple]]:
    """The analog sections present for parameter set ``p`` as (name, args).

    Names: ``hp`` (f1, Q1), ``lp`` (f2, Q2), ``t`` (f3, f4, Q4),
    ``s`` (f5, Q5, f6, Q6); sections whose corner is infinite are omitted.
    Polynomials are built by :func:`_section_poly` so the discretiser can
    pre-warp the corners.
    """
    out: list[tuple[str, tuple]] = [("hp", (p["f1"], p["Q1"])), ("lp", (p["f2"], p["Q2"]))]
    if math.isfinite(p["f4"]):
        out.append(("t", (p["f3"], p["f4"], p["Q4"])))
    if math.isfinite(p["f5"]) and math.isfinite(p["f6"]):
        out.append(("s", (p["f5"], p["Q5"], p["f6"], p["Q6"])))
    return out


def _section_poly(name: str, args: tuple, warp) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) of one analog section in descending powers of s.

    ``warp(f_hz)`` returns the (pre-warped) angular frequency for corner f.
    """
    if name == "hp":
        w1 = warp(args[0]); q = args[1]
        return np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / q, w1 * w1])
    if name == "lp":
        w2 = warp(args[0]); q = args[1]
        return np.array([0.0, 0.0, w2 * w2]), np.array([1.0, w2 / q, w2 * w2])
    if name == "t":
        f3, f4, q4 = args
        w4 = warp(f4)
        num = np.array([0.0, 1.0 / warp(f3), 1.0]) if math.isfinite(f3) else np.array([0.0, 0.0, 1.0])
        den = np.array([1.0 / (w4 * w4), 1.0 / (q4 * w4), 1.0])
        return num, den
    if name == "s":
        f5, q5, f6, q6 = args
        w5, w6 = warp(f5), warp(f6)
        # gain (w5/w6)^2 from the *analog* corners: DC gain (f5/f6)^2, HF gain 1
        g = (f5 / f6) ** 2
        num = g * np.array([1.0 / (w5 * w5), 1.0 / (q5 * w5), 1.0])
        den = np.array([1.0 / (w6 * w6), 1.0 / (q6 * w6), 1.0])
        return num, den
    raise AssertionError(name)


def weighting_magnitude(freq_hz, kind: str = "Wk") -> np.ndarray:
    """Analytic magnitude ``|W(j 2 pi f)|`` of an ISO 2631-1 weighting (dimensionless).

    Parameters
    ----------
    freq_hz : array_like
        Frequencies in Hz (``>= 0``).
    kind : {"Wk", "Wd", "Wc", "We", "Wf", "Wj", "Wb"}
        Weighting name (ISO 2631-1:1997 Table A.2; ``Wb`` from ISO 2631-4 /
        ISO 8041 Table 3).

    Returns
    -------
    ndarray
        ``|K H_h H_l H_t H_s|`` evaluated at ``s = j 2 pi f`` (ISO 2631-1
        eqs. A.1-A.5), same shape as ``freq_hz``.
    """
    p = _check_kind(kind)
    f = np.asarray(freq_hz, dtype=float)
    if np.any(f < 0) or not np.all(np.isfinite(f)):
        raise ValueError("freq_hz: frequencies must be finite and >= 0")
    s = 1j * 2.0 * np.pi * f
    h = np.full(f.shape, p["K"], dtype=complex)
    for name, args in _analog_sections(p):
        num, den = _section_poly(name, args, lambda fh: 2.0 * np.pi * fh)
        h = h * np.polyval(num, s) / np.polyval(den, s)
    return np.abs(h)


def weighting_sos(kind: str, fs: float) -> np.ndarray:
    """Digital second-order sections of an ISO 2631-1 weighting.

    Bilinear transform with per-corner pre-warping (module docstring).

    Parameters
    ----------
    kind : str
        Weighting name, see :func:`weighting_magnitude`.
    fs : float
        Sampling rate in Hz (``> 0``). Use ``fs >= 250 Hz`` for ``Wk``/``Wd``
        (corner ``f2 = 100 Hz`` must sit below ``0.45 fs`` to be pre-warped).

    Returns
    -------
    ndarray, shape (n_sections, 6)
        ``[b0, b1, b2, 1, a1, a2]`` rows, scipy ``sosfilt`` layout.
    """
    p = _check_kind(kind)
    fs = _check_fs(fs)

    def warp(f_hz: float) -> float:
        if f_hz < 0.45 * fs:
            return 2.0 * fs * math.tan(math.pi * f_hz / fs)
        return 2.0 * math.pi * f_hz

    rows = []
    for name, args in _analog_sections(p):
        num, den = _section_poly(name, args, warp)
        bz, az = _bilinear(num, den, fs)
        bz = np.concatenate([np.zeros(3 - len(bz)), bz]) if len(bz) < 3 else bz
        bz = np.asarray(bz, float) / az[0]
        az = np.asarray(az, float) / az[0]
        rows.append(np.concatenate([bz, az]))
    sos = np.array(rows)
    sos[0, :3] *= p["K"]
    return sos


def _bilinear(b, a, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """Digital ``(b_z, a_z)`` (powers of ``z^-1``, ``a_z[0] = 1``) of the analog ``b(s)/a(s)``
    (descending powers of ``s``) under ``s = 2 fs (z - 1)/(z + 1)`` (bilinear transform, no
    pre-warping: the caller warps the corners).

    The arithmetic of ``scipy.signal.bilinear`` and ``normalize`` (scipy 1.15), step for step
    with numpy's polynomials, so the coefficients are the same bits without importing
    ``scipy.signal`` (~0.8 s, most of an env's ``make``): the factor ``2 fs`` split as
    ``sqrt(2 fs)`` between ``(z + 1)`` and ``(z - 1)``, leading zeros trimmed, both divided by
    the denominator's first coefficient, numerator coefficients ``|b| <= 1e-14`` in front dropped.
    """
    poly = np.polynomial.Polynomial
    b = np.trim_zeros(np.atleast_1d(np.asarray(b, dtype=float)), "f")
    a = np.trim_zeros(np.atleast_1d(np.asarray(a, dtype=float)), "f")
    fac = np.sqrt(fs * 2)
    zp1 = poly((+1, 1)) / fac  # (z + 1)/sqrt(2 fs)
    zm1 = poly((-1, 1)) * fac  # (z - 1) sqrt(2 fs)
    n = max(len(a), len(b)) - 1
    num = sum(b_ * zp1 ** (n - q) * zm1 ** q for q, b_ in enumerate(b[::-1]))
    den = sum(a_ * zp1 ** (n - q) * zm1 ** q for q, a_ in enumerate(a[::-1]))
    num, den = num.coef[::-1].copy(), np.trim_zeros(den.coef[::-1].copy(), "f")
    num, den = num / den[0], den / den[0]
    lead = 0
    while lead < num.size - 1 and abs(num[lead]) <= 1e-14:
        lead += 1
    return num[lead:], den


def butter_highpass_sos(f_c: float, fs: float, order: int = 4) -> np.ndarray:
    """Butterworth high-pass ``sos`` of ``order``, bilinear transform pre-warped at ``f_c``.

    Parameters
    ----------
    f_c : float
        Cut-off (-3 dB) frequency in Hz, ``0 < f_c < fs/2``.
    fs : float
        Sampling rate in Hz.
    order : int
        Filter order (default 4).

    Returns
    -------
    ndarray, shape (ceil(order/2), 6)
        ``[b0, b1, b2, 1, a1, a2]`` rows (scipy ``sosfilt`` layout), the first-order section
        (odd ``order``) and then the pole pairs in increasing quality factor, so the pair
        nearest the unit circle filters last (as ``scipy.signal.zpk2sos`` orders them).

    The analog prototype's poles lie at ``s_k = ω_c e^{jπ(2k + N + 1)/(2N)}``, ``k = 0 .. N-1``
    (Butterworth; Oppenheim & Schafer, *Discrete-Time Signal Processing*, 3rd ed., sec. 7.3),
    so a pole pair is the high-pass section ``s² / (s² + 2ζ ω_c s + ω_c²)`` with
    ``ζ = sin(π(2k + 1)/(2N))`` and a real pole the section ``s / (s + ω_c)``. With
    ``s = 2 fs (1 - z⁻¹)/(1 + z⁻¹)`` and the pre-warped ``ω_c = 2 fs tan(π f_c / fs)``
    (ibid. sec. 7.2), i.e. ``c = tan(π f_c / fs)``::

        pair:  b = [1, -2, 1] / a0,  a = [1, 2(c² - 1)/a0, (1 - 2ζc + c²)/a0],  a0 = 1 + 2ζc + c²
        real:  b = [1, -1, 0] / (1 + c),  a = [1, (c - 1)/(1 + c), 0]

    Each section has unit gain at ``fs/2``. The same filter as
    ``scipy.signal.butter(order, f_c, btype="highpass", fs=fs, output="sos")`` (within
    rounding; ``tests/test_metrics_weighting.py``), built without importing ``scipy.signal``.
    """
    fs = _check_fs(fs)
    f_c = float(f_c)
    if not (0.0 < f_c < 0.5 * fs):
        raise ValueError(f"f_c: cut-off must satisfy 0 < f_c < fs/2 = {0.5 * fs}, got {f_c}")
    n = int(order)
    if n < 1:
        raise ValueError(f"order: must be >= 1, got {order}")
    c = math.tan(math.pi * f_c / fs)
    rows = []
    if n % 2:
        a0 = 1.0 + c
        rows.append([1.0 / a0, -1.0 / a0, 0.0, 1.0, (c - 1.0) / a0, 0.0])
    for k in reversed(range(n // 2)):  # zeta decreasing: quality factor 1/(2 zeta) increasing
        zeta = math.sin(math.pi * (2 * k + 1) / (2 * n))
        a0 = 1.0 + 2.0 * zeta * c + c * c
        rows.append([1.0 / a0, -2.0 / a0, 1.0 / a0, 1.0, 2.0 * (c * c - 1.0) / a0, (1.0 - 2.0 * zeta * c + c * c) / a0])
    return np.array(rows)


def frequency_weighted(accel, fs: float, kind: str = "Wk", *, method: str = "causal") -> np.ndarray:
    """Frequency-weighted acceleration ``a_w`` (m/s^2) of a record.

    Parameters
    ----------
    accel : array_like, shape (n_steps,) or (n_steps, n_envs)
        Unweighted acceleration in m/s^2, time along axis 0.
    fs : float
        Sampling rate in Hz.
    kind : str
        Weighting name (see :func:`weighting_magnitude`).
    method : {"causal", "fft"}
        ``"causal"`` (default): the digital filter of :func:`weighting_sos`
        run forward from rest with ``scipy.signal.sosfilt`` -- identical to
        stepping :class:`CausalWeighting` through the record.
        ``"fft"``: zero-phase, multiplies the (periodic) spectrum by the
        analytic ``|W(f)|``; same RMS for stationary signals but different
        peaks/VDV/MTVV because the phase of the weighting is dropped.
    """
    x = np.asarray(accel, dtype=float)
    if x.ndim not in (1, 2):
        raise ValueError(f"accel: expected 1-D or 2-D (n_steps, n_envs) array, got shape {x.shape}")
    fs = _check_fs(fs)
    _check_kind(kind)
    if method == "causal":
        from scipy import signal

        return signal.sosfilt(weighting_sos(kind, fs), x, axis=0)
    if method == "fft":
        n = x.shape[0]
        spec = np.fft.rfft(x, axis=0)
        w = weighting_magnitude(np.fft.rfftfreq(n, 1.0 / fs), kind)
        if x.ndim == 2:
            w = w[:, None]
        return np.fft.irfft(spec * w, n=n, axis=0)
    raise ValueError(f"method: expected 'causal' or 'fft', got {method!r}")


class CausalSOS:
    """Vectorised per-step second-order-section filter (``sosfilt`` semantics).

    State ``zi`` (C-contiguous float64) has shape ``(n_sections, 2, n_envs)``
    (modify it in place; if rebound, keep that layout); each call to
    :meth:`step` advances every environment by one sample using the
    direct-form-II-transposed recursion of ``scipy.signal.sosfilt``::

        y    = b0 x + z0
        z0'  = b1 x - a1 y + z1
        z1'  = b2 x - a2 y

    One compiled (numba) call per step over sections and envs; the state is
    env-innermost so large batches vectorise.

    Parameters
    ----------
    sos : ndarray, shape (n_sections, 6)
        Second-order sections (scipy layout, ``a0 = 1``).
    n_envs : int
        Number of parallel environments.
    """

    def __init__(self, sos: np.ndarray, n_envs: int):
        sos = np.asarray(sos, dtype=float)
        if sos.ndim != 2 or sos.shape[1] != 6:
            raise ValueError(f"sos: expected shape (n_sections, 6), got {sos.shape}")
        if not np.allclose(sos[:, 3], 1.0):
            raise ValueError("sos: a0 coefficients must be 1")
        n_envs = int(n_envs)
        if n_envs < 1:
            raise ValueError(f"n_envs: must be >= 1, got {n_envs}")
        self.sos = sos
        self.n_envs = n_envs
        # private C-contiguous snapshot of the coefficients used by the kernel
        self._sos = np.array(sos, dtype=np.float64, order="C")
        self._shape = (n_envs,)
        self.zi = np.zeros((sos.shape[0], 2, n_envs))

    def reset(self, mask=None) -> None:
        """Zero the filter state of the selected envs (all when ``mask`` is None).

        ``mask`` is a boolean array of shape (n_envs,) or an index array.
        """
        if mask is None:
            self.zi[...] = 0.0
        else:
            self.zi[:, :, np.asarray(mask)] = 0.0

    def step(self, x) -> np.ndarray:
        """Filter one sample per env; ``x`` shape (n_envs,), returns a new (n_envs,) array.

        One compiled call (:func:`seat_env.metrics._kernels.sos_step`); the
        returned array is freshly allocated and owned by the caller.
        """
        u = np.asarray(x, dtype=float)
        if u.shape != self._shape:
            raise ValueError(f"x: expected shape ({self.n_envs},), got {u.shape}")
        if not u.flags.carray:          # one compiled specialisation (see as_kernel_vec)
            u = as_kernel_vec(u)
        return _sos_step(self._sos, self.zi, u)


class CausalWeighting(CausalSOS):
    """Causal per-step ISO 2631-1 weighting filter for ``n_envs`` parallel signals.

    Same coefficients as :func:`weighting_sos` and same state convention as
    ``scipy.signal.sosfilt``; stepping a record through it reproduces
    :func:`frequency_weighted` (``method="causal"``).

    Parameters
    ----------
    kind : str
        Weighting name (``"Wk"``, ``"Wd"``, ...).
    fs : float
        Sampling rate in Hz.
    n_envs : int
        Number of parallel environments.

    Examples
    --------
    >>> w = CausalWeighting("Wk", 1000.0, n_envs=4)
    >>> aw = w.step(np.zeros(4))        # m/s^2 in, weighted m/s^2 out
    >>> w.reset(np.array([True, False, False, False]))
    """

    def __init__(self, kind: str, fs: float, n_envs: int = 1):
        self.kind = kind
        self.fs = _check_fs(fs)
        super().__init__(weighting_sos(kind, self.fs), n_envs)
