"""The chapter's road-frequency sweep (Happawana 2011, section 4.2).

The chapter drives the sprung mass with ``x_s = A sin(ω t)``, ``ω(t) = 2π(0.1 + |9.9 sin 2πt|)``
rad/s, ``A = 0.3 m``, "in order to vary the sprung mass frequency from 0.1 to 10 Hz". Taken
literally, ``sin(ω(t)·t)`` has instantaneous angular frequency ``d(ωt)/dt = ω + t·ω̇``, which grows
without bound with ``t`` (hundreds of Hz after a few seconds; see ``docs/excitation.md`` and the
project errata, "The road-frequency sweep"). The physically meaningful reading integrates the
phase, ``Φ̇ = ω(t)``, so the instantaneous frequency is exactly ``ω(t)/2π ∈ [0.1, 10] Hz``. That is
the default (``mode="integrated"``); the literal form is kept as ``mode="literal"``, a
reproduction mode that is physically wrong.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import kernel
from .._numerics import sincos
from ._base import Excitation, as_time, check_finite

__all__ = [
    "sweep_frequency_hz",
    "sweep_angular_frequency",
    "sweep_angular_frequency_rate",
    "sweep_phase",
    "SprungMassSweep",
    "RoadSweep",
    "SWEEP_CYCLE_S",
]

# Chapter section 4.2: ω = 2π(F0 + |F1 sin 2π t / T0|), F0 = 0.1 Hz, F1 = 9.9 Hz, T0 = 1 s.
_F0_HZ = 0.1
_F1_HZ = 9.9
_TWO_PI = 2.0 * np.pi

_MODES = ("integrated", "literal")
#: Period of the sweep's frequency cycle ``|sin 2πt|`` (s): the episode time shift of
#: ``random_phase=True`` is drawn over one cycle, so an episode may start anywhere in it.
SWEEP_CYCLE_S = 0.5
_NO_OFFSET = np.zeros(1)


def sweep_frequency_hz(t: np.ndarray) -> np.ndarray:
    """Sweep frequency ``f(t) = 0.1 + 9.9|sin 2πt|`` [Hz] (chapter section 4.2, ``ω = 2πf``).

    ``t`` in s; returns an array of the same shape, in [0.1, 10] Hz.
    """
    t = np.asarray(t, dtype=np.float64)
    return _F0_HZ + _F1_HZ * np.abs(np.sin(_TWO_PI * t))


def sweep_angular_frequency(t: np.ndarray) -> np.ndarray:
    """Sweep angular frequency ``ω(t) = 2π(0.1 + |9.9 sin 2πt|)`` [rad/s] (chapter section 4.2)."""
    return _TWO_PI * sweep_frequency_hz(t)


def sweep_angular_frequency_rate(t: np.ndarray) -> np.ndarray:
    """Time derivative ``ω̇(t)`` [rad/s²] of :func:`sweep_angular_frequency`.

    ``ω̇ = 2π·9.9·2π cos(2πt)·sgn(sin 2πt)``. It is piecewise smooth: it jumps sign at the kinks of
    ``|sin 2πt|`` (``t = k/2``), where ``np.sign`` returns 0, i.e. the mean of the two one-sided
    values (the value a central difference converges to).
    """
    t = np.asarray(t, dtype=np.float64)
    arg = _TWO_PI * t
    return _TWO_PI * _F1_HZ * _TWO_PI * np.cos(arg) * np.sign(np.sin(arg))


def _int_abs_sin(t: np.ndarray) -> np.ndarray:
    """Closed form of ``∫₀ᵗ |sin 2πτ| dτ`` [s].

    ``|sin 2πτ|`` has period 1/2 and each half-period contributes ``∫₀^{1/2} sin 2πτ dτ = 1/π``;
    with ``m = floor(2t)``, ``r = t − m/2 ∈ [0, 1/2)`` the remainder is ``(1 − cos 2πr)/(2π)``.
    The integrand is even, so the integral is odd in ``t`` (used for t < 0).
    """
    a = np.abs(t)
    m = np.floor(2.0 * a)
    r = a - 0.5 * m
    return np.sign(t) * (m / np.pi + (1.0 - np.cos(_TWO_PI * r)) / _TWO_PI)


def sweep_phase(t: np.ndarray) -> np.ndarray:
    """Integrated sweep phase ``Φ(t) = ∫₀ᵗ ω(τ) dτ`` [rad], exact closed form.

    ``Φ(t) = 2π(0.1 t + 9.9 ∫₀ᵗ |sin 2πτ| dτ)`` (chapter section 4.2 ``ω(t)``, integrated as in the
    project errata, "The road-frequency sweep"), so ``Φ̇ = ω(t)`` and the instantaneous frequency
    ``Φ̇/2π`` is exactly :func:`sweep_frequency_hz`.
    """
    t = np.asarray(t, dtype=np.float64)
    return _TWO_PI * (_F0_HZ * t + _F1_HZ * _int_abs_sin(t))


@kernel(error_model="numpy")
def sweep_phase_rate(ti, literal):
    """Phase [rad] and its rate [rad/s] of the sweep at time ``ti`` [s] (compiled, scalar).

    The formulas of :func:`sweep_phase` (integrated) or ``ω(t)·t`` (literal) and their exact
    derivatives, with the branch-free :func:`seat_env._numerics.sincos` (within 2 ulp of
    libm) so loops over envs vectorise. Shared by :meth:`RoadSweep.sample` and the
    environments' fused step.
    """
    s, c = sincos(_TWO_PI * ti)
    omega = _TWO_PI * (_F0_HZ + _F1_HZ * abs(s))
    if literal:
        sgn = 0.0 if s == 0.0 else (1.0 if s > 0.0 else -1.0)
        omega_dot = _TWO_PI * _F1_HZ * _TWO_PI * c * sgn
        return omega * ti, omega + ti * omega_dot
    a = abs(ti)
    mm = math.floor(2.0 * a)
    r = a - 0.5 * mm
    integral = mm / math.pi + (1.0 - sincos(_TWO_PI * r)[1]) / _TWO_PI
    if ti < 0.0:
        integral = -integral
    return _TWO_PI * (_F0_HZ * ti + _F1_HZ * integral), omega


@kernel(inline="always", error_model="numpy")
def sweep_knot(amp, phase, rate, offset):
    """A sweep track's road knot ``(z, ż)`` = ``(A sin(φ − offset), A cos(φ − offset)·φ̇)`` (m, m/s)
    at phase ``φ`` (rad) and phase rate ``φ̇`` (rad/s): the one formula of :meth:`RoadSweep.sample`,
    :func:`literal_road` and the environments' fused step and reset."""
    sp, cp = sincos(phase - offset)
    return amp * sp, amp * cp * rate


@kernel(error_model="numpy")
def literal_branch(ti):
    """``sgn(sin 2πt)`` at ``ti`` (s) as ±1: which smooth piece of ``|sin 2πt|`` holds there."""
    return 1.0 if sincos(_TWO_PI * ti)[0] >= 0.0 else -1.0


@kernel(error_model="numpy")
def literal_road(ti, amp, off0, off1, branch):
    """The literal sweep on two tracks at ``ti`` (s): ``(z_0, z_1, ż_0, ż_1)`` (m, m/s).

    ``z_k = A sin(ω(t)·t − off_k)`` with its exact rate (compiled, scalar, branch-free): the
    closed form the physics kernels evaluate at every integrator stage in literal mode. The
    rate ``ω + tω̇`` jumps where ``|sin 2πt|`` has its kinks (``t = k/2``); ``branch``
    (:func:`literal_branch` of a time inside the integrator substep) picks the smooth piece
    ``|sin 2πt| = branch · sin 2πt`` valid over the whole substep, so a stage at a kink sees
    the one-sided value of its own substep.
    """
    s, c = sincos(_TWO_PI * ti)
    omega = _TWO_PI * (_F0_HZ + _F1_HZ * (branch * s))
    omega_dot = _TWO_PI * _F1_HZ * _TWO_PI * (c * branch)
    phase = omega * ti
    rate = omega + ti * omega_dot
    z0, z0_dot = sweep_knot(amp, phase, rate, off0)
    z1, z1_dot = sweep_knot(amp, phase, rate, off1)
    return z0, z1, z0_dot, z1_dot


@kernel(error_model="numpy")
def sweep_frequency_scalar(ti):
    """Sweep frequency ``0.1 + 9.9|sin 2πt|`` [Hz] at ``ti`` [s] (compiled, scalar)."""
    return _F0_HZ + _F1_HZ * abs(sincos(_TWO_PI * ti)[0])


@kernel(python=True, error_model="numpy")
def _sweep_tracks(t, amplitude, offsets, literal):
    """Compiled ``(z, ż)`` of shape (len(offsets), N): ``A sin(phase − offset)`` per track."""
    n = t.shape[0]
    m = offsets.shape[0]
    z = np.empty((m, n))
    zd = np.empty((m, n))
    phase = np.empty(n)
    rate = np.empty(n)
    for i in range(n):
        phase[i], rate[i] = sweep_phase_rate(t[i], literal)
    for k in range(m):  # env loop innermost, so it vectorises
        off = offsets[k]
        for i in range(n):
            z[k, i], zd[k, i] = sweep_knot(amplitude, phase[i], rate[i], off)
    return z, zd


@kernel(python=True, error_model="numpy")
def _sweep_frequency_hz(t):
    """Compiled :func:`sweep_frequency_hz` for the environments' (N,) time arrays."""
    f = np.empty(t.shape[0])
    for i in range(t.shape[0]):
        f[i] = sweep_frequency_scalar(t[i])
    return f


def _check_mode(mode: str) -> str:
    if mode not in _MODES:
        raise ValueError(f"mode must be one of {_MODES}, got {mode!r}")
    return mode


def _phase_and_rate(t: np.ndarray, mode: str) -> tuple[np.ndarray, np.ndarray]:
    """Phase [rad] and its exact time derivative [rad/s] for the given sweep mode."""
    omega = sweep_angular_frequency(t)
    if mode == "integrated":
        return sweep_phase(t), omega
    # Literal chapter form sin(ω(t)·t): d(ωt)/dt = ω + t·ω̇ (the term that makes it wrong).
    return omega * t, omega + t * sweep_angular_frequency_rate(t)


class _SweepBase(Excitation):
    def __init__(self, amplitude: float, mode: str, n_envs: int) -> None:
        super().__init__(n_envs)
        self.amplitude = check_finite("amplitude", amplitude)
        self.mode = _check_mode(mode)

    def frequency_hz(self, t: np.ndarray) -> np.ndarray:
        """Nominal sweep frequency ``ω(t)/2π`` [Hz] (what the chapter's controller is fed).

        In ``mode="integrated"`` this is also the true instantaneous frequency. In
        ``mode="literal"`` the signal's true instantaneous frequency is
        :meth:`instantaneous_frequency_hz` instead.
        """
        return _sweep_frequency_hz(as_time(t))

    def kernel_spec(self) -> tuple[int, float, np.ndarray]:
        """``(kind, amplitude, offsets)`` for compiled callers: kind 1 integrated, 2 literal."""
        return (2 if self.mode == "literal" else 1), self.amplitude, self._offsets

    def episode_shift_range(self) -> tuple[float, float]:
        """``(0, SWEEP_CYCLE_S)`` = (0, 0.5) s in ``mode="integrated"``: one frequency cycle, so the
        episode starts anywhere in it, and the carrier's start phase ``Φ(τ)`` spans 0 to
        ``Φ(0.5 s) ≈ 3.2`` turns. The literal mode's chirp depends on absolute time: no shift
        (``TaskConfig`` refuses ``random_phase`` with it)."""
        return 0.0, (SWEEP_CYCLE_S if self.mode == "integrated" else 0.0)

    def instantaneous_frequency_hz(self, t: np.ndarray) -> np.ndarray:
        """True instantaneous frequency of the signal, ``(dphase/dt)/2π`` [Hz]."""
        return _phase_and_rate(as_time(t), self.mode)[1] / _TWO_PI

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(amplitude={self.amplitude!r}, mode={self.mode!r}, "
                f"n_envs={self.n_envs})")


class SprungMassSweep(_SweepBase):
    """Prescribed sprung-mass (cab-floor) displacement for the seat-only model, ``n_tracks = 1``.

    ``x_s = A sin Φ(t)`` (``mode="integrated"``, default, ``Φ̇ = ω(t)``) or the chapter's literal
    ``x_s = A sin(ω(t)·t)`` (``mode="literal"``: a reproduction mode only, physically wrong — its
    instantaneous frequency ``(ω + tω̇)/2π`` reaches hundreds of Hz).

    Parameters
    ----------
    amplitude : float
        ``A`` [m]. Default 0.3 m, the chapter's value (section 4.2, ``x_s ∈ [−0.3, 0.3] m``). Note
        that 0.3 m at 10 Hz is a sprung-mass acceleration of about 120 g (project errata,
        "Amplitude"); it is kept as the default only because it is the chapter's seat-only example.
    mode : {"integrated", "literal"}
    n_envs : int
        Number of parallel environments (the signal is the same for all; each is sampled at its
        own time).
    """

    n_tracks = 1

    def __init__(self, amplitude: float = 0.3, mode: str = "integrated", n_envs: int = 1) -> None:
        super().__init__(amplitude, mode, n_envs)
        self._offsets = _NO_OFFSET

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(x_s, ẋ_s)`` of shape (1, N) [m, m/s] at times ``t`` of shape (N,) [s]."""
        return _sweep_tracks(as_time(t), self.amplitude, self._offsets, self.mode == "literal")


class RoadSweep(_SweepBase):
    """The chapter's sweep as road displacements under the left and right tires, ``n_tracks = 2``.

    Left ``z_L = A sin Φ(t)``, right ``z_R = A sin(Φ(t) − right_phase)`` (``Φ`` as in
    :class:`SprungMassSweep`, integrated by default), so for ``right_phase ≠ 0`` roll is excited as
    well as bounce. This is the project's reading of errata "The tires have no road input": the
    chapter's sweep moved from the sprung mass to the tires.

    Parameters
    ----------
    amplitude : float
        ``A`` [m]. Default 0.003 m: the chapter's 0.3 m at 10 Hz would be a road acceleration of
        ~120 g (``Aω² = 0.3·(2π·10)² ≈ 1180 m/s²``). With 3 mm the default truck's cab floor under
        the seat sees a ``W_k``-weighted RMS acceleration of about 1.8 m/s², the upper end of the
        0.4–2.0 m/s² exposure range the chapter quotes for heavy-truck drivers (sec. 4), and the
        passive seat's stroke stays within ±3 mm (limit ±0.1 m); see docs/model.md.
    right_phase : float
        Phase lag of the right track [rad]. Default π/2: bounce and roll equally excited
        (0 gives pure bounce, π pure roll).
    mode : {"integrated", "literal"}
    n_envs : int
    """

    n_tracks = 2

    def __init__(self, amplitude: float = 0.003, right_phase: float = np.pi / 2,
                 mode: str = "integrated", n_envs: int = 1) -> None:
        super().__init__(amplitude, mode, n_envs)
        self.right_phase = check_finite("right_phase", right_phase)
        self._offsets = np.array([0.0, self.right_phase])

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(z, ż)`` of shape (2, N) [m, m/s]: row 0 left, row 1 right."""
        return _sweep_tracks(as_time(t), self.amplitude, self._offsets, self.mode == "literal")
