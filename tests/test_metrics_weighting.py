"""ISO 2631-1 weightings: analytic curve vs the standard's table, digital filter, causal stepper."""

import numpy as np
import pytest
from scipy import signal

from seat_env.metrics import (
    WEIGHTING_PARAMETERS,
    CausalWeighting,
    frequency_weighted,
    weighting_magnitude,
    weighting_sos,
)

# ISO 2631-1:1997, Table 3 "Principal frequency weightings in one-third
# octaves" (factors x 1000 at the nominal one-third-octave band centres;
# transcribed, cross-checked against two independent public transcriptions).
# Wd at 10 Hz is printed as 212 while the Annex A formula gives 201.7
# (-0.43 dB): the only entry off by more than 0.15 dB.
TABLE_F = np.array([0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3,
                    8.0, 10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0])
TABLE_WK = np.array([418, 459, 477, 482, 484, 494, 531, 631, 804, 967, 1039, 1054,
                     1036, 988, 902, 768, 636, 513, 405, 314, 246, 186, 132]) / 1000.0
TABLE_WD = np.array([853, 944, 992, 1011, 1008, 968, 890, 776, 642, 512, 409, 323,
                     253, 212, 161, 125, 100, 80.0, 63.2, 49.4, 38.8, 29.5, 21.1]) / 1000.0


@pytest.mark.parametrize("kind,table", [("Wk", TABLE_WK), ("Wd", TABLE_WD)])
def test_analytic_matches_iso_table(kind, table):
    db = 20 * np.log10(weighting_magnitude(TABLE_F, kind) / table)
    assert np.all(np.abs(db) <= 0.5), db
    # all but the known Wd 10 Hz entry agree to rounding of the table
    tight = np.ones_like(db, bool)
    if kind == "Wd":
        tight[TABLE_F == 10.0] = False
    assert np.all(np.abs(db[tight]) <= 0.15), db


def test_analytic_shape_features():
    # Wk: DC->0, unit-ish plateau, peak ~ 1.05 near 6 Hz; Wd peak ~ 1.01 near 1 Hz
    f = np.logspace(-2, 3, 5001)
    wk, wd = weighting_magnitude(f, "Wk"), weighting_magnitude(f, "Wd")
    assert 5.0 < f[np.argmax(wk)] < 7.5 and 1.04 < wk.max() < 1.07
    assert 0.8 < f[np.argmax(wd)] < 1.3 and 1.0 < wd.max() < 1.03
    assert wk[0] < 1e-3 and wk[-1] < 2e-2
    # Wb carries ISO 8041's gain K = 1.024
    assert WEIGHTING_PARAMETERS["Wb"]["K"] == pytest.approx(1.024)


@pytest.mark.parametrize("kind", ["Wk", "Wd"])
def test_digital_matches_analytic_at_1khz(kind):
    fs = 1000.0
    f = np.linspace(0.05, fs / 2, 50001)
    _, h = signal.sosfreqz(weighting_sos(kind, fs), worN=f, fs=fs)
    a = weighting_magnitude(f, kind)
    band = (f >= 0.5) & (f <= 80.0)
    db = 20 * np.log10(np.abs(h[band]) / a[band])
    assert np.max(np.abs(db)) < 0.15
    low = (f >= 0.5) & (f <= 31.5)
    assert np.max(np.abs(20 * np.log10(np.abs(h[low]) / a[low]))) < 0.03
    # absolute error small all the way to Nyquist
    assert np.max(np.abs(np.abs(h) - a)) < 6e-3


@pytest.mark.parametrize("kind", sorted(WEIGHTING_PARAMETERS))
def test_all_kinds_stable_and_close(kind):
    fs = 1000.0
    sos = weighting_sos(kind, fs)
    assert np.all(np.abs(np.roots([1.0, *sos[0, 4:]])) < 1)
    for row in sos:
        assert np.all(np.abs(np.roots(row[3:])) < 1.0)
    f = np.logspace(-2, np.log10(80), 400)
    _, h = signal.sosfreqz(sos, worN=f, fs=fs)
    a = weighting_magnitude(f, kind)
    sig = a > 1e-2 * a.max()
    assert np.max(np.abs(20 * np.log10(np.abs(h[sig]) / a[sig]))) < 0.3


@pytest.mark.parametrize("freq", [1.0, 4.0, 8.0, 16.0, 50.0])
def test_weighted_rms_of_sine(freq):
    fs, amp = 1000.0, 1.5
    t = np.arange(int(30 * fs)) / fs
    x = amp * np.sin(2 * np.pi * freq * t)
    aw = frequency_weighted(x, fs, "Wk")
    tail = aw[int(10 * fs):]                 # 20 s: integer number of periods
    got = np.sqrt(np.mean(tail ** 2))
    _, h = signal.sosfreqz(weighting_sos("Wk", fs), worN=[freq], fs=fs)
    assert got == pytest.approx(abs(h[0]) * amp / np.sqrt(2), rel=1e-3)
    assert got == pytest.approx(weighting_magnitude(freq, "Wk") * amp / np.sqrt(2), rel=1e-2)


def test_fft_method_rms_of_sine():
    fs, amp, freq = 1000.0, 2.0, 6.0
    t = np.arange(10000) / fs
    aw = frequency_weighted(amp * np.sin(2 * np.pi * freq * t), fs, "Wk", method="fft")
    assert np.sqrt(np.mean(aw ** 2)) == pytest.approx(weighting_magnitude(freq, "Wk") * amp / np.sqrt(2), rel=1e-9)


def test_causal_matches_offline_and_reset():
    fs, n, n_envs = 1000.0, 2000, 3
    rng = np.random.default_rng(1)
    x = rng.standard_normal((n, n_envs))
    off = frequency_weighted(x, fs, "Wk")
    cw = CausalWeighting("Wk", fs, n_envs)
    y = np.empty_like(x)
    k_reset = 1200
    for k in range(n):
        if k == k_reset:
            cw.reset(np.array([True, False, False]))
        y[k] = cw.step(x[k])
    np.testing.assert_allclose(y[:k_reset], off[:k_reset], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(y[:, 1:], off[:, 1:], rtol=1e-12, atol=1e-14)
    # env 0 restarted from rest at k_reset
    np.testing.assert_allclose(y[k_reset:, 0], frequency_weighted(x[k_reset:, 0], fs, "Wk"), rtol=1e-12, atol=1e-14)
    assert not np.allclose(y[k_reset:, 0], off[k_reset:, 0])


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="kind"):
        weighting_magnitude(1.0, "Wz")
    with pytest.raises(ValueError, match="fs"):
        weighting_sos("Wk", 0.0)
    with pytest.raises(ValueError, match="fs"):
        frequency_weighted(np.zeros(10), -1.0)
    with pytest.raises(ValueError, match="method"):
        frequency_weighted(np.zeros(10), 100.0, method="zero")
    cw = CausalWeighting("Wd", 500.0, 2)
    with pytest.raises(ValueError, match="x"):
        cw.step(np.zeros(3))
    with pytest.raises(ValueError, match="n_envs"):
        CausalWeighting("Wk", 500.0, 0)


@pytest.mark.parametrize("kind", sorted(WEIGHTING_PARAMETERS))
def test_bilinear_sections_equal_scipys(kind):
    """weighting_sos's own bilinear transform (numpy only) gives scipy.signal.bilinear's sections."""
    import math

    from seat_env.metrics.weighting import _analog_sections, _bilinear, _check_kind, _section_poly

    fs = 1000.0
    p = _check_kind(kind)
    for name, args in _analog_sections(p):
        num, den = _section_poly(name, args, lambda f: 2.0 * fs * math.tan(math.pi * f / fs))
        b_ref, a_ref = signal.bilinear(num, den, fs)
        b, a = _bilinear(num, den, fs)
        np.testing.assert_allclose(b, b_ref, rtol=1e-13, atol=1e-13 * np.max(np.abs(b_ref)))
        np.testing.assert_allclose(a, a_ref, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("f_c,fs", [(1.0, 1000.0), (10.0, 1000.0), (0.5, 100.0), (200.0, 1000.0)])
def test_butter_highpass_is_scipys_butterworth(order, f_c, fs):
    """butter_highpass_sos (closed form) against scipy.signal.butter and the analytic Butterworth
    magnitude of the pre-warped bilinear design, |H|² = 1 / (1 + (tan(π f_c/fs) / tan(π f/fs))^(2N))."""
    from seat_env.metrics import butter_highpass_sos

    sos = butter_highpass_sos(f_c, fs, order)
    ref = signal.butter(order, f_c, btype="highpass", fs=fs, output="sos")
    assert sos.shape == ref.shape
    x = np.random.default_rng(order).standard_normal(4000)
    y_ref = signal.sosfilt(ref, x)
    np.testing.assert_allclose(signal.sosfilt(sos, x), y_ref, rtol=0, atol=1e-11 * np.max(np.abs(y_ref)))
    f = np.linspace(0.01, 0.49, 200) * fs
    _, h = signal.sosfreqz(sos, worN=f, fs=fs)
    expected = 1.0 / np.sqrt(1.0 + (np.tan(np.pi * f_c / fs) / np.tan(np.pi * f / fs)) ** (2 * order))
    np.testing.assert_allclose(np.abs(h), expected, rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError, match="f_c"):
        butter_highpass_sos(0.6 * fs, fs, order)
    with pytest.raises(ValueError, match="order"):
        butter_highpass_sos(f_c, fs, 0)


def test_making_an_env_does_not_import_scipy_signal():
    """The filters of an env's reward and metrics are built with numpy: ``make`` skips importing
    scipy.signal (most of its cost)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    code = ("import sys, gymnasium as gym, seat_env; gym.make('SeatEnv/TruckSeat-v2'); "
            "gym.make('SeatEnv/PaperSeat-v2'); print('scipy.signal' in sys.modules)")
    env = {**os.environ, "PYTHONPATH": str(root) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    out = subprocess.run([sys.executable, "-W", "ignore", "-c", code], cwd=root, env=env, capture_output=True,
                         text=True, timeout=300)
    assert out.stdout.split() == ["False"], out.stderr
