"""Random road profiles of ISO 8608 classes A–H under the left and right tires.

Spectrum (ISO 8608:2016, displacement PSD fitted by a straight line on log-log axes)::

    G_d(n) = G_d(n0) (n / n0)^(−w),   n0 = 0.1 cycles/m,  w = 2,

with the class geometric-mean values ``G_d(n0) = 16·4^k × 10⁻⁶ m³`` for classes A … H
(k = 0 … 7: 16, 64, 256, 1024, 4096, 16384, 65536, 262144 × 10⁻⁶ m³), one-sided, over the
spatial band 0.011 ≤ n ≤ 2.83 cycles/m.

Generation: spectral representation with random phases (Shinozuka & Jan, "Digital simulation of
random processes and its applications", J. Sound Vib. 25(1), 1972)::

    z(x) = Σ_k sqrt(2 G_d(n_k) Δn) cos(2π n_k x + φ_k),  φ_k ~ U[0, 2π),

on the grid of an inverse real FFT, with ``G_d = 0`` outside the band.

Left/right correlation (``lr_coherence``):

* ``"isotropic"`` (default): the isotropic-surface hypothesis (Dodds & Robson, "The description of
  road surface roughness", J. Sound Vib. 31(2), 1973; Robson, "Road surface description and
  vehicle response", Int. J. Vehicle Design 1(1), 1979). For a profile PSD ``∝ n^−w`` the 2-D
  isotropic spectrum is ``∝ |κ|^−(w+1)``, and the coherency between two parallel tracks a distance
  ``b`` apart (real, the cross-spectrum over the auto-spectrum) is

      ``γ(n) = 2^(1−ν)/Γ(ν) · (2πnb)^ν K_ν(2πnb)``,  ``ν = w/2``,

  (``= 2πnb·K₁(2πnb)`` for ``w = 2``): 1 at long wavelengths, → 0 for wavelengths short
  compared with ``b``. The closed form follows from ``∫ cos(am)(n² + m²)^−(ν+½) dm``; it is
  checked against numerical quadrature in the tests.
* a float ``ρ ∈ [−1, 1]``: constant coherency ``γ(n) = ρ``, i.e. the two tracks have
  cross-correlation coefficient ρ (0 independent, 1 identical).

Each wavenumber component of the right track is ``c_R = γ c_L + sqrt(1 − γ²) c_2`` with ``c_2`` an
independent draw of the same spectrum, so each track keeps the class PSD (in expectation) and the
cross-spectrum is ``γ(n) G_d(n)``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import fft as sp_fft
from scipy import special

from .._jit import kernel
from .._views import ViewOwner
from ._base import Excitation, as_time, check_finite, check_nonnegative, check_positive

__all__ = ["ISO8608_CLASSES", "ISO8608_N0", "ISO8608_BAND", "iso8608_psd", "isotropic_coherence",
           "ISO8608Road"]

#: ISO 8608:2016 class geometric-mean ``G_d(n0)`` [m³] at ``n0 = 0.1 cycles/m``.
ISO8608_CLASSES: dict[str, float] = {c: 16e-6 * 4.0 ** k for k, c in enumerate("ABCDEFGH")}
#: Reference spatial frequency ``n0`` [cycles/m] (ISO 8608:2016).
ISO8608_N0: float = 0.1
#: Spatial band [cycles/m] over which the classification applies (ISO 8608:2016).
ISO8608_BAND: tuple[float, float] = (0.011, 2.83)


def iso8608_psd(n: np.ndarray, gd_n0: float, waviness: float = 2.0,
                band: tuple[float, float] | None = ISO8608_BAND) -> np.ndarray:
    """One-sided displacement PSD ``G_d(n) = G_d(n0)(n/n0)^−w`` [m³] (ISO 8608:2016).

    ``n`` in cycles/m; zero outside ``band`` (``None``: no band limit, n > 0 only).
    """
    n = np.asarray(n, dtype=np.float64)
    with np.errstate(divide="ignore"):
        g = np.where(n > 0, gd_n0 * (np.abs(n) / ISO8608_N0) ** (-waviness), 0.0)
    if band is not None:
        g = np.where((n >= band[0]) & (n <= band[1]), g, 0.0)
    return g


def isotropic_coherence(n: np.ndarray, track_width: float, waviness: float = 2.0) -> np.ndarray:
    """Coherency of two parallel tracks ``track_width`` [m] apart on an isotropic surface.

    ``γ(n) = 2^(1−ν)/Γ(ν) (2πnb)^ν K_ν(2πnb)``, ``ν = w/2`` (Dodds & Robson 1973 isotropy
    hypothesis applied to ``G_d ∝ n^−w``; see module docstring). ``n`` in cycles/m; γ(0) = 1.
    """
    n = np.asarray(n, dtype=np.float64)
    nu = 0.5 * waviness
    a = 2.0 * np.pi * np.abs(n) * track_width
    with np.errstate(invalid="ignore", over="ignore"):
        g = 2.0 ** (1.0 - nu) / special.gamma(nu) * a ** nu * special.kv(nu, a)
    # a → 0 limit is 1; for large a, K_ν underflows to 0 (a**nu*0 = 0) — keep it finite.
    return np.where(a > 0, np.nan_to_num(g, nan=0.0), 1.0)


@kernel(error_model="numpy")
def _catmull_rom_at(flat, base, u, dx):
    """Catmull-Rom value and slope ``(z, dz/dx)`` at the fraction ``u`` of the cell whose
    stencil's first node (``x_{i-1}``) is ``flat[base]``: tangents ``m1 = (p2 − p0)/2``,
    ``m2 = (p3 − p1)/2`` and the cubic Hermite basis in ``u``."""
    u2 = u * u
    u3 = u2 * u
    p0 = np.float64(flat[base])
    p1 = np.float64(flat[base + 1])
    p2 = np.float64(flat[base + 2])
    p3 = np.float64(flat[base + 3])
    m1 = 0.5 * (p2 - p0)
    m2 = 0.5 * (p3 - p1)
    z = (2 * u3 - 3 * u2 + 1) * p1 + (u3 - 2 * u2 + u) * m1 + (-2 * u3 + 3 * u2) * p2 + (u3 - u2) * m2
    dz = ((6 * u2 - 6 * u) * (p1 - p2) + (3 * u2 - 4 * u + 1) * m1 + (3 * u2 - 2 * u) * m2) / dx
    return z, dz


@kernel(error_model="numpy")
def _cell(x, dx, n_cells):
    """``(i, u)``: the cell of distance ``x`` [m] from x = 0 (nodes at ``(i − 1)·dx``) and the
    fraction of it, with the position clamped to ``[0, n_cells]`` cells whatever ``x`` is (NaN
    included), so a stencil starting at node ``i`` stays inside the buffer by construction."""
    s = min(x / dx, float(n_cells)) if x > 0.0 else 0.0
    i = int(math.floor(s))
    return i, s - i


@kernel(python=True)
def _catmull_rom(flat, offsets, x, dx, n_cells):
    """Catmull-Rom value and slope ``(z, dz/dx)`` at distances ``x`` (M,) [m], each (tracks, M).

    Track ``k`` starts at ``flat[offsets[k, j]]`` for column ``j`` (``offsets`` (tracks, M), or
    (tracks, 1) for one env at every ``x``); :func:`_catmull_rom_at` in each cell.
    """
    m = offsets.shape[0]
    cols = x.shape[0]
    one = offsets.shape[1] == 1
    z = np.empty((m, cols))
    dz = np.empty((m, cols))
    for j in range(cols):
        i, u = _cell(x[j], dx, n_cells)
        for k in range(m):
            z[k, j], dz[k, j] = _catmull_rom_at(flat, offsets[k, 0 if one else j] + i, u, dx)
    return z, dz


# allocates nothing, so it takes its arrays without NRT records (seat_env._jit.kernel): the
# environments sample the road every control period
@kernel(python=True, nrt=False, error_model="numpy")
def _road_knots(flat, offsets, t, speed, dx, n_cells, t_max, out):
    """Rows ``(z_L, z_R, ż_L, ż_R)`` of ``out`` at times ``t`` (N,): the profile at ``x = speed·t``.

    Flat road (zeros) for ``t < 0``. Returns False (and writes nothing) if some ``t`` is not
    finite or ``t > t_max``.
    """
    n = t.shape[0]
    for j in range(n):
        if not (-np.inf < t[j] <= t_max):  # NaN fails both comparisons
            return False
    for j in range(n):
        i, u = _cell(speed * t[j], dx, n_cells)
        before = t[j] < 0.0
        for k in range(2):
            z, dz_dx = _catmull_rom_at(flat, offsets[k, j] + i, u, dx)
            out[k, j] = 0.0 if before else z
            out[2 + k, j] = 0.0 if before else dz_dx * speed
    return True


class ISO8608Road(ViewOwner, Excitation):
    """Random ISO 8608 road profiles under the left and right tires, ``n_tracks = 2``.

    Each environment holds its own pair of profiles on a uniform spatial grid (spacing ``dx``)
    covering ``0 ≤ x ≤ speed·duration``. ``sample(t)`` evaluates them at ``x = speed·t`` (env ``i``
    at ``t[i]``) with Catmull-Rom (cubic Hermite, C¹) interpolation, vectorised over envs, and
    returns ``ż = speed · dz/dx`` of the same interpolant (exact derivative).

    Profiles are drawn only by :meth:`resample` (the environment calls it on reset); sampling an
    env that was never resampled raises ``RuntimeError``. The same ``rng`` state gives the same
    profile. Copies and pickles are independent and sample the same profiles
    (:class:`seat_env._views.ViewOwner`).

    Parameters
    ----------
    road_class : str
        ISO 8608 class letter "A" … "H" (case-insensitive); default "C" (an average-to-poor road,
        a fair test for a heavy truck seat). Ignored if ``gd_n0`` is given.
    speed : float
        Vehicle speed [m/s] (> 0); default 20 m/s (72 km/h).
    duration : float
        Longest episode time that will be sampled [s] (> 0); default 10 s. ``t > duration`` raises
        ``ValueError``; ``t < 0`` gives a flat road (``z = ż = 0``).
    n_envs : int
        Number of parallel environments; default 1.
    lr_coherence : "isotropic" or float
        Left/right model (see module docstring); default "isotropic".
    track_width : float
        Lateral distance between the left and right tire tracks [m]; default 2.0 m (a typical
        heavy-truck track width). Used by the isotropic model only.
    dx : float
        Grid spacing [m]; default 0.05 m (≈ 7 nodes per wavelength at the band top, 2.83
        cycles/m, where Catmull-Rom interpolation loses < 0.15 dB; at 0.1 m it loses up to
        ≈ 1.7 dB half-way between nodes). Must satisfy ``dx ≤ 1/(2·2.83)``.
    gd_n0 : float or None
        Override of ``G_d(n0)`` [m³] (> 0).
    waviness : float
        ``w``; default 2 (ISO 8608:2016).
    fade_in_time : float
        The first ``speed·fade_in_time`` metres are multiplied by ``(1 − cos(πx/L_f))/2`` so the road
        starts at ``z = 0`` with zero slope (no initial step). Default 0.5 s; 0 disables it.
    dtype : ``float32`` (default) or ``float64``
        Storage type of the profiles (interpolation is done in float64).

    Memory
    ------
    ``2 · (ceil(speed·duration/dx) + 4) · itemsize`` bytes per env: with the defaults
    (200 m, dx = 0.05 m, float32) 4004 points per track ≈ 32 kB per env, ≈ 131 MB for 4096 envs
    (:attr:`nbytes`). Use ``dx = 0.1`` or a shorter ``duration`` to halve it.
    """

    n_tracks = 2

    def __init__(self, road_class: str = "C", speed: float = 20.0, duration: float = 10.0,
                 n_envs: int = 1, lr_coherence: str | float = "isotropic",
                 track_width: float = 2.0, dx: float = 0.05, gd_n0: float | None = None,
                 waviness: float = 2.0, fade_in_time: float = 0.5,
                 dtype: Any = np.float32) -> None:
        super().__init__(n_envs)
        if gd_n0 is None:
            key = road_class.upper() if isinstance(road_class, str) else road_class
            if key not in ISO8608_CLASSES:
                raise ValueError(f"road_class must be one of {tuple(ISO8608_CLASSES)}, "
                                 f"got {road_class!r}")
            self.road_class: str | None = key
            self.gd_n0 = ISO8608_CLASSES[key]
        else:
            self.road_class = None
            self.gd_n0 = check_positive("gd_n0", gd_n0)
        self.speed = check_positive("speed", speed)
        self.duration = check_positive("duration", duration)
        self.track_width = check_positive("track_width", track_width)
        self.dx = check_positive("dx", dx)
        self.waviness = check_positive("waviness", waviness)
        self.fade_in_time = check_nonnegative("fade_in_time", fade_in_time)
        self.band = ISO8608_BAND
        if self.dx > 0.5 / self.band[1]:
            raise ValueError(f"dx must be <= {0.5 / self.band[1]:.4f} m (Nyquist above the band "
                             f"top {self.band[1]} cycles/m), got {dx!r}")
        if isinstance(lr_coherence, str):
            if lr_coherence != "isotropic":
                raise ValueError("lr_coherence must be 'isotropic' or a float in [-1, 1], "
                                 f"got {lr_coherence!r}")
        else:
            rho = check_finite("lr_coherence", lr_coherence)
            if not -1.0 <= rho <= 1.0:
                raise ValueError(f"lr_coherence must be in [-1, 1], got {lr_coherence!r}")
            lr_coherence = rho
        self.lr_coherence = lr_coherence
        try:
            self.dtype = np.dtype(dtype)
        except TypeError:
            self.dtype = None
        if self.dtype not in (np.float32, np.float64):  # what the compiled sampler reads
            raise ValueError(f"dtype must be one of 'float32', 'float64', got {dtype!r}")

        self.length = self.speed * self.duration  # [m] profile length needed
        # Grid: node j at x = (j − 1)·dx; one node before x = 0 and two after the end so every
        # Catmull-Rom stencil (i−1, i, i+1, i+2) stays inside.
        self._n_cells = int(math.ceil(self.length / self.dx - 1e-9))
        self.n_points = self._n_cells + 4
        # FFT period: at least 10 wavelengths of the band bottom so the lowest decade is
        # resolved by many spectral lines (Δn ≤ n_low/10), even on short profiles.
        n_fft = max(self.n_points, int(math.ceil(10.0 / (self.band[0] * self.dx))))
        # A 5-smooth, even length keeps each resample's FFT fast (a prime factor costs 100×).
        n_fft = sp_fft.next_fast_len(n_fft + (n_fft % 2), real=True)
        while n_fft % 2:
            n_fft = sp_fft.next_fast_len(n_fft + 1, real=True)
        self._n_fft = n_fft
        n_k = np.fft.rfftfreq(self._n_fft, d=self.dx)
        dn = 1.0 / (self._n_fft * self.dx)
        g = iso8608_psd(n_k, self.gd_n0, self.waviness, self.band)
        # irfft: x_j = (2/M) Σ |X_k| cos(...) for 0 < k < M/2, so |X_k| = (M/2)·sqrt(2 G Δn).
        self._amp = 0.5 * self._n_fft * np.sqrt(2.0 * g * dn)
        nz = np.flatnonzero(g > 0)
        self._k_band = (int(nz[0]), int(nz[-1]) + 1)
        if self.lr_coherence == "isotropic":
            gam = isotropic_coherence(n_k, self.track_width, self.waviness)
        else:
            gam = np.full_like(n_k, float(self.lr_coherence))
        self._gamma = gam
        self._gamma_c = np.sqrt(np.clip(1.0 - gam * gam, 0.0, None))
        x = (np.arange(self.n_points) - 1) * self.dx
        l_f = self.speed * self.fade_in_time
        if l_f > 0:
            ramp = np.where(x < l_f, 0.5 * (1.0 - np.cos(np.pi * np.clip(x, 0.0, l_f) / l_f)), 1.0)
        else:
            ramp = np.where(x < 0, 0.0, 1.0)
        self._ramp = ramp
        self._z = np.zeros((self.n_envs, 2, self.n_points), dtype=self.dtype)
        self._bind_views()
        self._ready = np.zeros(self.n_envs, dtype=bool)
        self._all_ready = False
        self._offsets = (np.arange(self.n_envs) * 2)[None, :] + np.array([[0], [1]])
        self._offsets = self._offsets * self.n_points  # (2, n_envs) start of each track

    _VIEWS = ("_flat",)

    def _bind_views(self) -> None:
        self._flat = self._z.reshape(-1)  # a view: per-env writes show through

    # ------------------------------------------------------------------ generation
    def _draw(self, rng: np.random.Generator) -> np.ndarray:
        """Draw one (2, n_points) float64 left/right pair (Shinozuka & Jan 1972)."""
        lo, hi = self._k_band
        # Only in-band lines are drawn (the PSD is zero elsewhere): 2 phases per line.
        phases = rng.uniform(0.0, 2.0 * np.pi, size=(2, hi - lo))
        c = self._amp[lo:hi] * np.exp(1j * phases)
        spec = np.zeros((2, self._amp.shape[0]), dtype=np.complex128)
        spec[0, lo:hi] = c[0]
        spec[1, lo:hi] = self._gamma[lo:hi] * c[0] + self._gamma_c[lo:hi] * c[1]
        pair = sp_fft.irfft(spec, n=self._n_fft, axis=-1)[:, : self.n_points] * self._ramp
        # Node 0 sits at x = −dx: mirror node 2 so the Catmull-Rom slope at x = 0 is zero,
        # matching the flat road for x < 0 (C¹ join).
        pair[:, 0] = pair[:, 2] if self.fade_in_time > 0 else pair[:, 1]
        return pair

    def resample(self, index: int, rng: np.random.Generator) -> None:
        """Draw a new left/right profile pair for env ``index`` from ``rng`` (others untouched)."""
        i = self._check_index(index)
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self._z[i] = self._draw(rng)
        self._ready[i] = True
        self._all_ready = bool(self._ready.all())

    def profile(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """``(x, z)`` of env ``index``'s grid: ``x`` (n_points,) [m], ``z`` (2, n_points) [m] (a copy)."""
        i = self._check_index(index)
        return (np.arange(self.n_points) - 1) * self.dx, self._z[i].astype(np.float64)

    @property
    def nbytes(self) -> int:
        """Memory held by the stored profiles [bytes]."""
        return int(self._z.nbytes)

    # -------------------------------------------------------------------- sampling
    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(z, ż)`` of shape (2, n_envs) [m, m/s]; ``t`` of shape (n_envs,) [s], env i at t[i]."""
        t = as_time(t)
        if t.shape != (self.n_envs,):
            raise ValueError(f"t must have shape (n_envs,) = ({self.n_envs},), got {t.shape}")
        if not self._all_ready:
            missing = np.flatnonzero(~self._ready)
            raise RuntimeError(f"ISO8608Road: env(s) {missing[:8].tolist()}"
                               f"{'...' if missing.size > 8 else ''} have no profile yet; "
                               "call resample(index, rng) first (the env does it on reset)")
        out = np.empty((4, self.n_envs))
        self._knots(t, out)
        return out[:2], out[2:]

    def sample_into(self, t: np.ndarray, out: np.ndarray) -> None:
        """:meth:`sample` written into the rows ``(z_L, z_R, ż_L, ż_R)`` of ``out`` (4, n_envs)."""
        t = as_time(t, checked=False)  # _road_knots refuses a non-finite time
        if t.shape != (self.n_envs,):
            raise ValueError(f"t must have shape (n_envs,) = ({self.n_envs},), got {t.shape}")
        if not self._all_ready:
            self.sample(t)  # raises, naming the envs without a profile
        self._knots(t, out)

    def _knots(self, t: np.ndarray, out: np.ndarray) -> None:
        if not _road_knots(self._flat, self._offsets, t, self.speed, self.dx, self._n_cells,
                           self.duration * (1.0 + 1e-12), out):
            as_time(t)  # raises if a time is not finite
            raise ValueError(f"t must be <= duration = {self.duration} s, got max {t.max()}")

    def evaluate(self, index: int, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Profile of env ``index`` at distances ``x`` (M,) [m]: ``(z, dz/dx)``, each (2, M) [m, –].

        The same Catmull-Rom interpolant as :meth:`sample` (for plots and spectral checks);
        ``x < 0`` gives the flat road, ``x > speed·duration`` raises ``ValueError``.
        """
        i = self._check_index(index)
        if not self._ready[i]:
            raise RuntimeError(f"ISO8608Road: env {i} has no profile yet; call resample first")
        x = as_time(x)
        if np.any(x > self.length * (1.0 + 1e-12)):
            raise ValueError(f"x must be <= speed*duration = {self.length} m, got max {x.max()}")
        z, dz = self._interp(self._offsets[:, i: i + 1], x)
        flat = x < 0.0
        return np.where(flat, 0.0, z), np.where(flat, 0.0, dz)

    def _interp(self, offsets: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Catmull-Rom value and slope at distances ``x`` [m]; ``offsets`` (2, 1 or N) track starts."""
        return _catmull_rom(self._flat, np.ascontiguousarray(offsets), x, self.dx, self._n_cells)

    def __repr__(self) -> str:
        cls = self.road_class if self.road_class is not None else f"gd_n0={self.gd_n0:g}"
        return (f"ISO8608Road({cls!r}, speed={self.speed}, duration={self.duration}, "
                f"n_envs={self.n_envs}, lr_coherence={self.lr_coherence!r})")
