"""Tests of the ISO 8608 random road (spectrum, left/right coherence, reproducibility, sampling)."""

import numpy as np
import pytest
from scipy import integrate, signal

from seat_env.road import ISO8608_CLASSES, ISO8608Road, iso8608_psd, isotropic_coherence

NPERSEG = 16384  # 819.2 m segments at dx = 0.05 m: Δn = 1.22e-3 cycles/m
TEST_BAND = (0.02, 2.5)  # cycles/m: inside the generated 0.011–2.83 band, clear of its edges


def _long_road(road_class, seed0, lr_coherence="isotropic", n_envs=4):
    """4 realisations of 20 km each (speed 20 m/s × 1000 s), drawn through resample()."""
    r = ISO8608Road(road_class, speed=20.0, duration=1000.0, n_envs=n_envs, dx=0.05,
                    lr_coherence=lr_coherence)
    for i in range(n_envs):
        r.resample(i, np.random.default_rng(seed0 + i))
    return r


def _spectra(r, offset):
    """Welch auto/cross spectra over envs, from the public interpolant at x = (j + offset)·dx."""
    x = (np.arange(int(r.length / r.dx)) + offset) * r.dx
    P = 0.0
    Pxy = 0.0
    for i in range(r.n_envs):
        z, _ = r.evaluate(i, x)
        f, p = signal.welch(z, fs=1.0 / r.dx, nperseg=NPERSEG)
        _, c = signal.csd(z[0], z[1], fs=1.0 / r.dx, nperseg=NPERSEG)
        P = P + p / r.n_envs
        Pxy = Pxy + c / r.n_envs
    return f, P, Pxy


@pytest.mark.parametrize("road_class,seed0,offset", [("B", 10, 0.0), ("C", 20, 0.5),
                                                     ("E", 30, 0.25)])
def test_psd_matches_class_within_1db(road_class, seed0, offset):
    # 4 × 20 km per track, ~190 Welch segments per track: per-bin std ≈ 0.2 dB.
    # offset = 0.5 samples between grid nodes, where interpolation error is largest.
    r = _long_road(road_class, seed0)
    f, P, _ = _spectra(r, offset)
    band = (f >= TEST_BAND[0]) & (f <= TEST_BAND[1])
    target = iso8608_psd(f[band], ISO8608_CLASSES[road_class])
    err_db = 10 * np.log10(P[:, band] / target)
    assert band.sum() > 1000
    assert np.abs(err_db).max() < 1.0, np.abs(err_db).max(axis=1)  # per Welch bin, both tracks
    assert abs(err_db.mean()) < 0.2  # no overall level bias


def test_psd_wrong_class_would_fail():
    # the test above can fail: class C's estimate is 6 dB off class B's target
    r = _long_road("C", 40, n_envs=1)
    f, P, _ = _spectra(r, 0.0)
    band = (f >= TEST_BAND[0]) & (f <= TEST_BAND[1])
    err_db = 10 * np.log10(P[0, band] / iso8608_psd(f[band], ISO8608_CLASSES["B"]))
    assert np.median(err_db) == pytest.approx(6.02, abs=0.3)


def test_gd_n0_override_and_classes():
    assert ISO8608_CLASSES["A"] == pytest.approx(16e-6)
    assert ISO8608_CLASSES["C"] == pytest.approx(256e-6)
    assert ISO8608_CLASSES["H"] == pytest.approx(16e-6 * 4**7)
    r = ISO8608Road(gd_n0=1e-4)
    assert r.gd_n0 == 1e-4 and r.road_class is None
    assert ISO8608Road("c").gd_n0 == ISO8608_CLASSES["C"]
    np.testing.assert_allclose(iso8608_psd(np.array([0.1, 0.2, 3.0, 0.005]), 1.0),
                               [1.0, 0.25, 0.0, 0.0])


def _band_coherency(f, P, Pxy, tgt_fn):
    """Coherency Re(G_LR)/sqrt(G_L G_R) and its target in 1/6-octave bands of TEST_BAND."""
    edges = TEST_BAND[0] * 2 ** (np.arange(0, 6 * np.log2(TEST_BAND[1] / TEST_BAND[0]) + 1) / 6)
    est, tgt = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        m = (f >= a) & (f < b)
        est.append(Pxy[m].real.sum() / np.sqrt(P[0, m].sum() * P[1, m].sum()))
        w = iso8608_psd(f[m], 1.0)  # PSD-weighted target, as the band estimate is
        tgt.append((tgt_fn(f[m]) * w).sum() / w.sum())
    return np.array(est), np.array(tgt)


def test_isotropic_coherence_left_right():
    r = _long_road("D", 50)
    f, P, Pxy = _spectra(r, 0.0)
    est, tgt = _band_coherency(f, P, Pxy, lambda n: isotropic_coherence(n, 2.0))
    assert np.abs(est - tgt).max() < 0.08
    assert tgt.max() > 0.9 and tgt.min() < 0.01  # the model spans strongly → weakly correlated
    # right track keeps the class PSD (checked per bin in test_psd_*), and the overall
    # correlation coefficient is the PSD-weighted coherency
    n = np.linspace(0.011, 2.83, 200001)
    g = iso8608_psd(n, 1.0)
    rho_theory = (isotropic_coherence(n, 2.0) * g).sum() / g.sum()
    x = np.arange(int(r.length / r.dx)) * r.dx
    rho = np.mean([np.corrcoef(r.evaluate(i, x)[0])[0, 1] for i in range(r.n_envs)])
    assert rho == pytest.approx(rho_theory, abs=0.05)


@pytest.mark.parametrize("rho", [0.6, -0.3, 0.0])
def test_constant_correlation(rho):
    r = _long_road("C", 60, lr_coherence=rho)
    f, P, Pxy = _spectra(r, 0.0)
    est, _ = _band_coherency(f, P, Pxy, lambda n: np.full_like(n, rho))
    assert np.abs(est - rho).max() < 0.08
    x = np.arange(int(r.length / r.dx)) * r.dx
    cc = np.mean([np.corrcoef(r.evaluate(i, x)[0])[0, 1] for i in range(r.n_envs)])
    assert cc == pytest.approx(rho, abs=0.05)


def test_identical_tracks_when_rho_one():
    r = ISO8608Road(lr_coherence=1.0)
    r.resample(0, np.random.default_rng(3))
    _, z = r.profile(0)
    np.testing.assert_allclose(z[0], z[1], atol=1e-12)


@pytest.mark.parametrize("w", [2.0, 2.5, 1.8])
def test_isotropic_closed_form_matches_quadrature(w):
    # γ(n) = ∫ S2(n, m) cos(2π m b) dm / ∫ S2(n, m) dm with S2 ∝ (n² + m²)^−(w+1)/2
    b = 2.0
    for n in [0.01, 0.05, 0.1, 0.3, 0.8]:
        def s2(m):
            return (n * n + m * m) ** (-(w + 1) / 2)
        num, _ = integrate.quad(s2, 0, np.inf, weight="cos", wvar=2 * np.pi * b)
        den, _ = integrate.quad(s2, 0, np.inf)
        assert isotropic_coherence(np.array([n]), b, w)[0] == pytest.approx(num / den, rel=1e-6,
                                                                            abs=1e-9)


def test_reproducible_and_resample_changes_only_one_env():
    a = ISO8608Road(n_envs=3)
    b = ISO8608Road(n_envs=3)
    for i in range(3):
        a.resample(i, np.random.default_rng(123 + i))
        b.resample(i, np.random.default_rng(123 + i))
    for i in range(3):
        np.testing.assert_array_equal(a.profile(i)[1], b.profile(i)[1])
    assert not np.allclose(a.profile(0)[1], a.profile(1)[1])
    before = [a.profile(i)[1] for i in range(3)]
    a.resample(1, np.random.default_rng(999))
    after = [a.profile(i)[1] for i in range(3)]
    np.testing.assert_array_equal(before[0], after[0])
    np.testing.assert_array_equal(before[2], after[2])
    assert not np.allclose(before[1], after[1])
    t = np.array([2.0, 2.0, 2.0])
    za, _ = a.sample(t)
    assert za[0, 0] != za[0, 1]  # each env has its own road


def test_sample_before_resample_raises():
    r = ISO8608Road(n_envs=2)
    r.resample(0, np.random.default_rng(0))
    with pytest.raises(RuntimeError, match="resample"):
        r.sample(np.array([1.0, 1.0]))


def test_zdot_matches_finite_difference_and_c1():
    r = ISO8608Road("E", n_envs=64)
    rng = np.random.default_rng(5)
    for i in range(64):
        r.resample(i, rng)
    t = rng.uniform(0.0, r.duration - 1e-3, size=64)
    t[:8] = np.arange(8) * r.dx / r.speed  # exactly on grid nodes (C¹ joins)
    h = 1e-6
    z, zd = r.sample(t)
    fd = (r.sample(t + h)[0] - r.sample(np.maximum(t - h, 0.0))[0]) / (2 * h)
    fd[:, 0] = (r.sample(t + h)[0][:, 0] - z[:, 0]) / h  # one-sided at t = 0
    np.testing.assert_allclose(zd, fd, atol=1e-4 * np.abs(zd).max())
    assert z.shape == (2, 64) and z.dtype == np.float64 and zd.dtype == np.float64


def test_fade_in_starts_flat():
    r = ISO8608Road("H", n_envs=4)
    for i in range(4):
        r.resample(i, np.random.default_rng(i))
    z, zd = r.sample(np.zeros(4))
    np.testing.assert_allclose(z, 0.0, atol=1e-12)
    np.testing.assert_allclose(zd, 0.0, atol=1e-9)
    z, zd = r.sample(np.full(4, -0.3))  # flat before the start
    assert np.all(z == 0) and np.all(zd == 0)
    zf, _ = r.sample(np.full(4, 0.05))  # inside the fade: small
    zl = np.stack([r.sample(np.full(4, tt))[0] for tt in np.linspace(1, 9, 200)])
    assert np.abs(zf).max() < 0.1 * np.abs(zl).max()
    r0 = ISO8608Road("H", fade_in_time=0.0)
    r0.resample(0, np.random.default_rng(0))
    assert abs(r0.profile(0)[1][0, 1]) > 0  # without the fade the road starts off zero


def test_memory_footprint():
    r = ISO8608Road(n_envs=8)
    assert r.n_points == 4004
    assert r.nbytes == 8 * 2 * 4004 * 4  # float32: 32 kB per env
    assert ISO8608Road(dx=0.1, dtype=np.float64).nbytes == 2 * 2004 * 8


def test_bad_input():
    with pytest.raises(ValueError, match="road_class"):
        ISO8608Road("Z")
    with pytest.raises(ValueError, match="speed"):
        ISO8608Road(speed=-1.0)
    with pytest.raises(ValueError, match="duration"):
        ISO8608Road(duration=0.0)
    with pytest.raises(ValueError, match="dx"):
        ISO8608Road(dx=0.5)
    with pytest.raises(ValueError, match="lr_coherence"):
        ISO8608Road(lr_coherence=1.5)
    with pytest.raises(ValueError, match="lr_coherence"):
        ISO8608Road(lr_coherence="gaussian")
    with pytest.raises(ValueError, match="gd_n0"):
        ISO8608Road(gd_n0=-1e-6)
    with pytest.raises(ValueError, match="track_width"):
        ISO8608Road(track_width=np.nan)
    with pytest.raises(ValueError, match="n_envs"):
        ISO8608Road(n_envs=0)
    r = ISO8608Road(n_envs=2)
    with pytest.raises(ValueError, match="index"):
        r.resample(2, np.random.default_rng(0))
    with pytest.raises(ValueError, match="rng"):
        r.resample(0, 42)
    r.resample(0, np.random.default_rng(0))
    r.resample(1, np.random.default_rng(1))
    with pytest.raises(ValueError, match="shape"):
        r.sample(np.zeros(3))
    with pytest.raises(ValueError, match="duration"):
        r.sample(np.array([1.0, 10.5]))
    assert np.all(np.isnan(r.frequency_hz(np.zeros(2))))
