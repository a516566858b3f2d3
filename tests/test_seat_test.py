"""The seat-test pieces (ISO 10326-1): the laboratory input classes' generator against their
definitions, the SEAT value against its spectral formula, ISO 5982's seated-body curve."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from seat_env.metrics.seat_test import iso5982_seat_to_head, seat_value, seat_value_spectral
from seat_env.road.shaker import INPUT_CLASSES, PSD_TOLERANCE, _band_rms, platform_acceleration, target_psd


@pytest.mark.parametrize("name", list(INPUT_CLASSES))
def test_a_generated_input_has_its_class_psd_and_rms(name):
    """Over the class's band the Welch PSD of a 4 h signal (20 s segments: 0.05 Hz bins, ~700
    averages) lies within the toolbox's ±10 % of the class PSD's maximum; a 60 s test run at the
    envs' 1 kHz has the class's r.m.s. in the band within ±5 % (tapers included)."""
    c = INPUT_CLASSES[name]
    fs = 200.0
    x = platform_acceleration(name, 4 * 3600.0, fs, seed=0)
    f, p = signal.welch(x, fs, nperseg=int(20 * fs))
    band = (f >= c.band[0]) & (f <= c.band[1])
    target = target_psd(name, f)
    assert np.max(np.abs(p[band] - target[band])) <= PSD_TOLERANCE * target.max()
    run = platform_acceleration(name, 60.0, 1000.0, seed=1)
    assert _band_rms(run, 1000.0, c.band) == pytest.approx(c.rms, rel=0.05)
    assert run[0] == 0.0 and run[-1] == pytest.approx(0.0, abs=1e-3 * c.rms)  # the cosine tapers


def test_the_class_definitions_agree_with_their_r_m_s_but_em7_s_print():
    """Each class's printed r.m.s. is its PSD integrated over its band, to 0.5 %; EM7's printed
    2.36 m/s² is not (its PSD gives 2.25), while AG1, with EM7's filters and G0, prints 2.26:
    2.36 is read as a misprint of 2.26 (seat_env.road.shaker)."""
    f = np.linspace(0.01, 60.0, 600_001)
    for name, c in INPUT_CLASSES.items():
        inside = (f >= c.band[0]) & (f <= c.band[1])
        rms = math.sqrt(np.trapezoid(target_psd(name, f)[inside], f[inside]))
        assert rms == pytest.approx(c.rms, rel=0.005), name
    em7, ag1 = INPUT_CLASSES["EM7"], INPUT_CLASSES["AG1"]
    assert (em7.hp_hz, em7.hp_poles, em7.lp_hz, em7.lp_poles, em7.g0) == (ag1.hp_hz, ag1.hp_poles, ag1.lp_hz,
                                                                           ag1.lp_poles, ag1.g0)
    assert abs(2.36 / em7.rms - 1) > 0.04 and em7.rms == ag1.rms == 2.26


def test_the_generator_is_seeded():
    a, b, c = (platform_acceleration("EM6", 5.0, 1000.0, seed=s) for s in (4, 4, 5))
    assert np.array_equal(a, b) and not np.array_equal(a, c)


@pytest.mark.parametrize("call, error", [
    (lambda: platform_acceleration("EM10", 10.0), "unknown input class 'EM10'; known: EM1, "),
    (lambda: platform_acceleration("EM1", 0.8), "duration must be a number of seconds > 1.0"),
    (lambda: platform_acceleration("EM5", 10.0, fs=50.0), "fs must be a sampling rate well above the band's top 17.78"),
    (lambda: iso5982_seat_to_head([0.2, 4.0]), "over 0.5-20.0 Hz only"),
    (lambda: seat_value(np.zeros(100), np.zeros(100), 100.0), "the platform did not move"),
    (lambda: seat_value(np.zeros(100), np.zeros(50), 100.0), "1-D records of one length"),
])
def test_bad_input_is_refused_naming_it(call, error):
    with pytest.raises(ValueError, match=error):
        call()


@pytest.mark.parametrize("name", ["EM1", "EM6", "EM8"])
def test_seat_of_a_linear_seat_by_simulation_is_the_spectral_formula(name):
    """A passive seat (80 kg, 1.5 Hz, 30 % damping: the resonance of real passive seats), its
    cushion acceleration simulated (scipy.signal.lsim) on an hour of the class's input: SEAT from
    the records equals the spectral formula over the class's PSD within 2 %."""
    m, wn, zeta = 80.0, 2 * math.pi * 1.5, 0.3
    k, c = m * wn ** 2, 2 * zeta * m * wn

    def h(f):
        s = 2j * math.pi * np.asarray(f)
        return (c * s + k) / (m * s * s + c * s + k)

    fs = 200.0
    a = platform_acceleration(name, 3600.0, fs, seed=3)
    _, cushion, _ = signal.lsim(signal.lti([c, k], [m, c, k]), a, np.arange(a.size) / fs)
    simulated = seat_value(a, cushion, fs, t_start=1.0)
    spectral = seat_value_spectral(lambda f: target_psd(name, f), h, np.linspace(0.05, 50.0, 20_000))
    assert simulated == pytest.approx(spectral, rel=0.02)


def test_iso5982_seat_to_head_curve():
    """The standard's own figures: |H| 1.472 at 4 Hz, its peak 1.50 near 4.48 Hz, about 1 at 0.5 Hz."""
    assert abs(iso5982_seat_to_head(4.0)) == pytest.approx(1.472, abs=1e-3)
    f = np.linspace(0.5, 20.0, 39_001)
    mag = np.abs(iso5982_seat_to_head(f))
    assert mag.max() == pytest.approx(1.50, abs=0.005) and f[mag.argmax()] == pytest.approx(4.48, abs=0.05)
    assert mag[0] == pytest.approx(1.0, abs=0.01) and mag[-1] < 0.6
