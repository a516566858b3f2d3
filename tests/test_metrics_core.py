"""Offline metrics: hand-computed cases, chattering discrimination, statistics, episode API."""

import math

import numpy as np
import pytest

from seat_env.metrics import (
    REQUIRED_RECORD_KEYS,
    chattering_energy,
    compute_time_stats,
    crest_factor,
    end_stop_hits,
    episode_metrics,
    force_increment_ms,
    force_total_variation_rate,
    hydraulic_energy,
    hydraulic_power,
    mean_ci95,
    mtvv,
    rms,
    seat_ratio,
    supply_energy,
    time_at_force_limit,
    tracking_error_stats,
    vdv,
    window_mask,
)

FS = 1000.0
DT = 1.0 / FS


def _t(seconds):
    return np.arange(int(round(seconds * FS))) * DT


# ------------------------------------------------------------------ statistics
def test_mean_ci95_known_case():
    m, h = mean_ci95([1, 2, 3, 4, 5])
    assert m == 3.0
    # t_{0.975,4} = 2.776445, s = sqrt(2.5) = 1.581139  -> 2.776445*1.581139/sqrt(5)
    assert h == pytest.approx(2.776445 * 1.581139 / math.sqrt(5), rel=1e-5)
    assert h == pytest.approx(1.963, abs=1e-3)


def test_mean_ci95_edge_cases():
    m, h = mean_ci95([4.2])
    assert m == 4.2 and math.isnan(h)
    assert mean_ci95([2.0, 2.0, 2.0]) == (2.0, 0.0)
    with pytest.raises(ValueError, match="values"):
        mean_ci95([])
    with pytest.raises(ValueError, match="values"):
        mean_ci95([1.0, np.nan])


def test_compute_time_stats():
    r = compute_time_stats([1e-6, 2e-6, 6e-6])
    assert r["compute_mean_us"] == pytest.approx(3.0)
    assert r["compute_max_us"] == pytest.approx(6.0)
    with pytest.raises(ValueError, match="times_s"):
        compute_time_stats([])


# ------------------------------------------------------------------ chattering
def test_chattering_switching_vs_smooth():
    rng = np.random.default_rng(0)
    t = _t(5.0)
    m = window_mask(t, 1.0)
    F0 = 1000.0
    smooth = F0 * math.sqrt(2) * np.sin(2 * np.pi * 0.5 * t)       # RMS F0
    # sign switching: hold +/-F0 for 1 or 2 samples at random (RMS F0 exactly)
    hold = rng.integers(1, 3, size=len(t))
    signs, k = np.empty(len(t)), 0
    s = 1.0
    while k < len(t):
        signs[k:k + hold[k]] = s
        k += hold[k]
        s = -s if rng.random() < 0.9 else s
    switching = F0 * signs
    # smooth force plus a 10 % high-frequency (100 Hz) square wave
    square = smooth + 0.1 * F0 * np.sign(np.sin(2 * np.pi * 100 * t + 0.1))
    assert rms(switching, m) == pytest.approx(F0)
    assert rms(smooth, m) == pytest.approx(F0, rel=1e-3)
    e_sm = chattering_energy(smooth, FS, 20.0, m)
    e_sw = chattering_energy(switching, FS, 20.0, m)
    e_sq = chattering_energy(square, FS, 20.0, m)
    assert e_sw > 1e6 * e_sm            # measured ratio ~7e12 (smooth leaks ~1e-7 N^2)
    assert e_sq > 1e3 * e_sm            # measured ~7e10
    assert e_sw > 0.3 * F0 ** 2         # most switching power sits above 20 Hz
    assert e_sq == pytest.approx((0.1 * F0) ** 2, rel=0.1)
    # the auxiliary figures discriminate too
    assert force_total_variation_rate(switching, FS, m) > 100 * force_total_variation_rate(smooth, FS, m)
    assert force_increment_ms(switching, m) > 1e5 * force_increment_ms(smooth, m)


def test_increment_hand_case():
    F = np.array([0.0, 1.0, 0.0, 1.0, 3.0])
    # increments 1, -1, 1, 2 -> sum|dF| = 5 over 4 increments of dt
    assert force_total_variation_rate(F, 10.0) == pytest.approx(5 / (4 * 0.1))
    assert force_increment_ms(F) == pytest.approx((1 + 1 + 1 + 4) / 4)
    m = np.array([False, False, False, True, True])   # increments ending at 3, 4
    assert force_total_variation_rate(F, 10.0, m) == pytest.approx(3 / 0.2)
    assert force_increment_ms(F, m) == pytest.approx(2.5)


def test_chattering_bad_cutoff():
    with pytest.raises(ValueError, match="f_c"):
        chattering_energy(np.zeros(100), 100.0, f_c=60.0)


# ------------------------------------------------------------------ comfort
def test_vdv_crest_seat_of_sine():
    t = _t(8.0)
    A = 0.7
    aw = A * np.sin(2 * np.pi * 5 * t)
    # integral of sin^4 over whole periods = 3/8 T
    assert vdv(aw, FS) == pytest.approx((A ** 4 * 3 / 8 * 8.0) ** 0.25, rel=1e-9)
    assert crest_factor(aw) == pytest.approx(math.sqrt(2), rel=1e-6)
    assert seat_ratio(0.5 * aw, aw) == pytest.approx(0.5)


def test_mtvv_exponential_step_and_burst():
    t = _t(3.0)
    c = 2.0
    aw = np.full(len(t), c)
    n = np.arange(1, len(t) + 1)
    expected = c * np.sqrt(1 - np.exp(-n * DT / 1.0))       # m[n] = c^2 (1 - alpha^(n+1))
    assert mtvv(aw, FS) == pytest.approx(expected[-1], rel=1e-12)
    # a short burst: MTVV >> overall rms, and bounded by the burst amplitude
    burst = np.zeros(len(t))
    burst[1000:1200] = 5.0
    val = mtvv(burst, FS)
    assert val == pytest.approx(5.0 * math.sqrt(1 - math.exp(-0.2)), rel=1e-3)
    assert val > 1.5 * rms(burst)


def test_tracking_window_vs_all():
    t = _t(3.0)
    xhd = np.zeros_like(t)
    xh = np.where(t < 1.0, 0.05, 0.001)
    r = tracking_error_stats(xh, xhd, window_mask(t, 1.0))
    assert r["tracking_max"] == pytest.approx(0.001)
    assert r["tracking_rms"] == pytest.approx(0.001)
    assert r["tracking_max_all"] == pytest.approx(0.05)
    assert r["tracking_rms_all"] == pytest.approx(math.sqrt((0.05 ** 2 + 2 * 0.001 ** 2) / 3), rel=1e-3)


def test_window_includes_t_reach_with_rounding():
    t = np.arange(0, 2001) * 1e-3            # 1000*1e-3 may round below 1.0
    m = window_mask(t, 1.0)
    assert m.sum() == 1001 and m[1000] and not m[999]


def test_2d_batches():
    rng = np.random.default_rng(3)
    x = rng.standard_normal((500, 4))
    np.testing.assert_allclose(rms(x), [rms(x[:, i]) for i in range(4)])
    np.testing.assert_allclose(vdv(x, FS), [vdv(x[:, i], FS) for i in range(4)])


# ------------------------------------------------------------------ actuator / stroke
def test_time_at_limit_and_stroke_hits():
    F = np.array([0.0, 999.5, 1000.0, -1000.0, 500.0])
    assert time_at_force_limit(F, 1000.0, rtol=1e-3) == pytest.approx(3 / 5)
    assert time_at_force_limit(F, 1000.0, rtol=0.0) == pytest.approx(2 / 5)
    s = np.array([0.06, 0.06, 0.0, -0.07, 0.0, 0.049, 0.05])
    assert end_stop_hits(s, 0.05) == 3           # starts at the stop, then two more
    with pytest.raises(ValueError, match="stroke_limit"):
        end_stop_hits(s, 0.0)


def test_hydraulic_energy():
    n = 2000
    p = np.full(n, 1e6)
    q = np.full(n, 1e-4)
    q[n // 2:] = -1e-4
    assert np.all(hydraulic_power(p, q)[: n // 2] == 100.0)
    assert hydraulic_energy(p, q, DT) == pytest.approx(0.0, abs=1e-9)
    assert hydraulic_energy(p, q, DT, absolute=True) == pytest.approx(200.0)
    assert supply_energy(2e7, q, DT) == pytest.approx(2e7 * 1e-4 * 2.0)
    with pytest.raises(ValueError, match="load_flow"):
        hydraulic_power(p, q[:-1])


# ------------------------------------------------------------------ episode
def _record(seconds=3.0, seed=0, hydraulics=False):
    rng = np.random.default_rng(seed)
    t = _t(seconds)
    n = len(t)
    rec = dict(
        t=t,
        x_h=0.01 * np.sin(2 * np.pi * 1.0 * t) + 1e-3 * rng.standard_normal(n),
        x_hd=0.01 * np.sin(2 * np.pi * 1.0 * t),
        seat_accel=0.5 * rng.standard_normal(n),
        floor_accel=rng.standard_normal(n),
        actuator_force=500 * np.sin(2 * np.pi * 2 * t) + 50 * rng.standard_normal(n),
        stroke=0.06 * np.sin(2 * np.pi * 1.5 * t),
    )
    if hydraulics:
        rec["load_pressure"] = 5e6 * np.sin(2 * np.pi * 2 * t)
        rec["load_flow"] = 1e-4 * np.cos(2 * np.pi * 2 * t)
    return rec


REQUIRED_OUT = {
    "tracking_rms", "tracking_max", "tracking_rms_all", "tracking_max_all", "peak_force",
    "peak_force_all", "rms_force", "chattering_energy", "force_total_variation_rate",
    "force_increment_ms", "time_at_force_limit", "awk_rms", "vdv", "mtvv", "crest_factor",
    "seat_ratio", "max_stroke", "end_stop_hits",
}
HYD_OUT = {"hydraulic_energy", "hydraulic_energy_abs", "hydraulic_power_peak", "hydraulic_power_mean"}


def test_episode_metrics_keys_and_values():
    rec = _record()
    r = episode_metrics(rec, DT, force_limit=600.0, stroke_limit=0.05)
    assert set(r) == REQUIRED_OUT
    assert all(isinstance(v, float) for v in r.values())
    m = window_mask(rec["t"], 1.0)
    assert r["tracking_max"] == pytest.approx(np.abs(rec["x_h"] - rec["x_hd"])[m].max())
    assert r["peak_force_all"] >= r["peak_force"] > 0
    assert 0 < r["seat_ratio"] < 1                      # seat accel is half the floor's
    assert r["seat_ratio"] == pytest.approx(0.5, rel=0.1)
    assert r["end_stop_hits"] == 9.0      # 1.5 Hz x 3 s: 4.5 periods, both stops, 0.06 > 0.05
    assert 0 < r["time_at_force_limit"] < 0.2
    r2 = episode_metrics(_record(hydraulics=True), DT, supply_pressure=2e7)
    assert HYD_OUT | {"supply_energy"} <= set(r2)
    assert math.isnan(r2["time_at_force_limit"]) and math.isnan(r2["end_stop_hits"])
    assert r2["hydraulic_energy"] == pytest.approx(0.0, abs=1e-6)     # P and Q in quadrature


def test_episode_metrics_t_reach_changes_window():
    rec = _record()
    a = episode_metrics(rec, DT, t_reach=0.0)
    b = episode_metrics(rec, DT, t_reach=2.0)
    assert a["tracking_max_all"] == b["tracking_max_all"]
    assert a["tracking_max"] >= b["tracking_max"]
    c = episode_metrics(rec, DT, t_reach=10.0)           # empty window -> nan, no crash
    assert math.isnan(c["tracking_rms"]) and not math.isnan(c["tracking_rms_all"])


def test_episode_metrics_bad_input():
    rec = _record()
    with pytest.raises(ValueError, match="dt"):
        episode_metrics(rec, 0.0)
    bad = dict(rec)
    bad["seat_accel"] = bad["seat_accel"][:-1]
    with pytest.raises(ValueError, match="seat_accel"):
        episode_metrics(bad, DT)
    missing = {k: v for k, v in rec.items() if k != "x_hd"}
    with pytest.raises(ValueError, match="x_hd"):
        episode_metrics(missing, DT)
    assert "x_hd" in REQUIRED_RECORD_KEYS
