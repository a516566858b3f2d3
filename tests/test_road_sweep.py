"""Tests of the chapter's sweep (section 4.2) and its errata reading (integrated phase)."""

import numpy as np
import pytest
from scipy import integrate

from seat_env.road import (
    RoadSweep,
    SprungMassSweep,
    sweep_angular_frequency,
    sweep_angular_frequency_rate,
    sweep_frequency_hz,
    sweep_phase,
)


def test_phase_closed_form_matches_quadrature():
    # Φ(t) = ∫₀ᵗ ω dτ, checked against adaptive quadrature (breakpoints at the |sin| kinks).
    for t in [0.0, 0.13, 0.5, 0.77, 1.0, 2.31, 7.9]:
        pts = [k / 2 for k in range(1, int(2 * t) + 1) if k / 2 < t]
        val, _ = integrate.quad(sweep_angular_frequency, 0.0, t, points=pts or None, limit=200,
                                epsabs=1e-12, epsrel=1e-12)
        assert sweep_phase(np.array([t]))[0] == pytest.approx(val, rel=1e-10, abs=1e-10)


def test_phase_is_odd_and_continuous_at_kinks():
    for k in range(1, 9):  # each kink t = k/2, where floor(2t) steps
        ph = sweep_phase(np.array([k / 2 - 1e-12, k / 2, k / 2 + 1e-12]))
        assert np.all(np.abs(np.diff(ph)) < 1e-9)
    tt = np.linspace(0, 3, 101)
    np.testing.assert_allclose(sweep_phase(-tt), -sweep_phase(tt), atol=1e-12)


def test_integrated_instantaneous_frequency_in_band_and_reaches_ends():
    dt = 1e-5
    t = np.arange(0.0, 5.0, dt)
    f_inst = np.diff(sweep_phase(t)) / dt / (2 * np.pi)
    assert f_inst.min() >= 0.1 - 1e-6
    assert f_inst.max() <= 10.0 + 1e-6
    assert f_inst.min() < 0.1 + 1e-3
    assert f_inst.max() > 10.0 - 1e-3
    # and it agrees with the stated sweep frequency
    np.testing.assert_allclose(f_inst, sweep_frequency_hz(t[:-1] + dt / 2), atol=1e-6)


def test_literal_instantaneous_frequency_exceeds_band():
    s = SprungMassSweep(mode="literal")
    dt = 1e-5
    t = np.arange(0.0, 5.0, dt)
    # numerical derivative of the literal phase ω(t)·t
    f_inst = np.diff(sweep_angular_frequency(t) * t) / dt / (2 * np.pi)
    assert f_inst.max() > 100.0  # hundreds of Hz: why the literal form is wrong
    assert s.instantaneous_frequency_hz(np.array([4.75]))[0] > 10.0
    # frequency_hz reports the nominal sweep in both modes
    np.testing.assert_allclose(s.frequency_hz(t[:100]), sweep_frequency_hz(t[:100]))


def test_angular_frequency_rate_matches_finite_difference():
    t = np.linspace(0.01, 3.0, 777)
    t = t[np.abs(np.sin(2 * np.pi * t)) > 1e-3]  # away from the kinks
    h = 1e-6
    fd = (sweep_angular_frequency(t + h) - sweep_angular_frequency(t - h)) / (2 * h)
    np.testing.assert_allclose(sweep_angular_frequency_rate(t), fd, rtol=1e-5, atol=1e-3)


@pytest.mark.parametrize("exc", [SprungMassSweep(), SprungMassSweep(mode="literal"),
                                 RoadSweep(), RoadSweep(mode="literal", right_phase=1.0)])
def test_sweep_zdot_matches_finite_difference(exc):
    t = np.linspace(0.003, 4.0, 1001)
    # The literal mode's derivative jumps at the kinks t = k/2 (ω̇ changes sign): stay off them.
    t = t[np.abs(t * 2 - np.round(t * 2)) > 1e-4]
    h = 1e-7
    z, zd = exc.sample(t)
    zp, _ = exc.sample(t + h)
    zm, _ = exc.sample(t - h)
    fd = (zp - zm) / (2 * h)
    scale = np.abs(zd).max()
    np.testing.assert_allclose(zd, fd, atol=1e-5 * scale)
    assert z.shape == (exc.n_tracks, t.size) and z.dtype == np.float64
    assert zd.shape == (exc.n_tracks, t.size)


def test_sprung_sweep_values_and_defaults():
    s = SprungMassSweep()
    assert s.n_tracks == 1 and s.amplitude == 0.3 and s.n_envs == 1
    t = np.array([0.0, 0.37, 2.2])
    z, _ = s.sample(t)
    np.testing.assert_allclose(z[0], 0.3 * np.sin(sweep_phase(t)))
    zl, _ = SprungMassSweep(mode="literal").sample(t)
    np.testing.assert_allclose(zl[0], 0.3 * np.sin(sweep_angular_frequency(t) * t))


def test_road_sweep_tracks_and_roll():
    r = RoadSweep()
    assert r.n_tracks == 2 and r.amplitude == 0.003 and r.right_phase == pytest.approx(np.pi / 2)
    t = np.linspace(0, 3, 301)
    z, _ = r.sample(t)
    ph = sweep_phase(t)
    np.testing.assert_allclose(z[0], 0.003 * np.sin(ph))
    np.testing.assert_allclose(z[1], 0.003 * np.sin(ph - np.pi / 2))
    assert np.abs(z[0] - z[1]).max() > 0.003  # roll is excited
    z0, _ = RoadSweep(right_phase=0.0).sample(t)
    np.testing.assert_array_equal(z0[0], z0[1])


def test_sweep_bad_input():
    with pytest.raises(ValueError, match="amplitude"):
        SprungMassSweep(amplitude=np.nan)
    with pytest.raises(ValueError, match="mode"):
        RoadSweep(mode="wrong")
    with pytest.raises(ValueError, match="right_phase"):
        RoadSweep(right_phase=np.inf)
    with pytest.raises(ValueError, match="n_envs"):
        RoadSweep(n_envs=0)
    with pytest.raises(ValueError, match="t must"):
        SprungMassSweep().sample(np.zeros((2, 2)))


def test_deterministic_resample_is_noop():
    s = RoadSweep(n_envs=3)
    t = np.array([0.1, 0.2, 0.3])
    before = s.sample(t)
    s.resample(1, np.random.default_rng(0))
    after = s.sample(t)
    np.testing.assert_array_equal(before[0], after[0])
    with pytest.raises(ValueError, match="index"):
        s.resample(3, np.random.default_rng(0))


@pytest.mark.parametrize("mode", ["integrated", "literal"])
def test_compiled_sweep_equals_closed_form(mode):
    """The compiled per-step kernel gives the numpy closed form of sweep_phase / _phase_and_rate."""
    from seat_env.road.sweep import _phase_and_rate

    t = np.linspace(-0.3, 7.3, 5001)
    phase, rate = _phase_and_rate(t, mode)
    z, zd = RoadSweep(amplitude=0.004, right_phase=0.7, mode=mode).sample(t)
    np.testing.assert_allclose(z[0], 0.004 * np.sin(phase), rtol=0, atol=1e-15)
    np.testing.assert_allclose(z[1], 0.004 * np.sin(phase - 0.7), rtol=0, atol=1e-15)
    # The kernel's sin/cos agree with libm within ulp = 4.5e-16 absolute. Propagated: the sweep
    # frequency's error d_omega (and, literal, t·d(omega_dot)), the phase error it integrates
    # to over |t|, and both multiplied by the rate in zd = A cos(phase) rate.
    ulp = 4.5e-16
    d_omega = 2 * np.pi * 9.9 * ulp * (1 + 2 * np.pi * np.abs(t))
    d_phase = d_omega * (1 + np.abs(t))

    def assert_rate_close(actual, amplitude):
        ref = amplitude * np.cos(phase) * rate
        bound = amplitude * (np.abs(rate) * (ulp + d_phase) + d_omega * (1 + np.abs(t))) + 1e-12 * np.abs(ref)
        assert np.all(np.abs(actual - ref) <= bound)

    assert_rate_close(zd[0], 0.004)
    x, xd = SprungMassSweep(amplitude=0.3, mode=mode).sample(t)
    np.testing.assert_allclose(x[0], 0.3 * np.sin(phase), rtol=0, atol=1e-13)
    assert_rate_close(xd[0], 0.3)
