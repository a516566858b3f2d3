"""Tests of the bump, the references, the factories and the common interface."""

import numpy as np
import pytest

from seat_env.road import (
    Bump,
    Excitation,
    ISO8608Road,
    Reference,
    RoadSweep,
    SineReference,
    SprungMassSweep,
    ZeroReference,
    make_excitation,
    make_reference,
)


def test_bump_shape_and_values():
    b = Bump()  # 5 cm, 0.5 m, 10 m/s, t_start 1 s: on the bump for 0.05 s
    assert b.n_tracks == 2 and b.duration == pytest.approx(0.05)
    z, zd = b.sample(np.array([0.0, 0.99, 1.025, 1.0125, 1.05, 1.2]))
    np.testing.assert_allclose(z[0], [0, 0, 0.05, 0.025, 0, 0], atol=1e-15)
    np.testing.assert_array_equal(z[0], z[1])
    assert zd[0, 3] == pytest.approx(0.025 * 2 * np.pi / 0.5 * 10.0)  # peak slope × speed
    zp, _ = Bump(height=-0.03, tracks="left").sample(np.array([1.025]))
    np.testing.assert_allclose(zp[:, 0], [-0.03, 0.0])
    zr, _ = Bump(tracks="right").sample(np.array([1.025]))
    np.testing.assert_allclose(zr[:, 0], [0.0, 0.05])


@pytest.mark.parametrize("exc", [Bump(), Bump(height=-0.1, length=2.0, speed=3.0, tracks="left")])
def test_bump_zdot_matches_finite_difference(exc):
    t = np.linspace(0.9, 1.0 + exc.duration + 0.1, 2001)
    h = 1e-8
    _, zd = exc.sample(t)
    fd = (exc.sample(t + h)[0] - exc.sample(t - h)[0]) / (2 * h)
    np.testing.assert_allclose(zd, fd, atol=1e-5 * np.abs(zd).max())
    assert np.abs(zd).max() > 0


def test_bump_bad_input():
    for kw, name in [({"length": 0.0}, "length"), ({"speed": -5.0}, "speed"),
                     ({"height": np.nan}, "height"), ({"t_start": -1.0}, "t_start"),
                     ({"tracks": "middle"}, "tracks")]:
        with pytest.raises(ValueError, match=name):
            Bump(**kw)


def test_sine_reference():
    r = SineReference()
    assert r.amplitude == 0.05 and r.omega == pytest.approx(2 * np.pi * 0.5)
    t = np.linspace(0, 4, 4001)
    x, v, a = r.sample(t)
    np.testing.assert_allclose(x, 0.05 * np.sin(np.pi * t))
    h = 1e-6
    xp, vp, _ = r.sample(t + h)
    xm, vm, _ = r.sample(t - h)
    np.testing.assert_allclose(v, (xp - xm) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(a, (vp - vm) / (2 * h), atol=1e-7)
    with pytest.raises(ValueError, match="omega"):
        SineReference(omega=np.nan)


def test_zero_reference():
    out = ZeroReference().sample(np.linspace(0, 1, 7))
    assert len(out) == 3
    for arr in out:
        assert arr.shape == (7,) and np.all(arr == 0)


def test_factories():
    assert isinstance(make_excitation("sprung_sweep"), SprungMassSweep)
    rs = make_excitation("road_sweep", amplitude=0.02)
    assert isinstance(rs, RoadSweep) and rs.amplitude == 0.02
    road = make_excitation("iso8608", road_class="A", n_envs=2)
    assert isinstance(road, ISO8608Road) and road.n_envs == 2
    assert isinstance(make_excitation("bump", tracks="left"), Bump)
    assert isinstance(make_reference("sine", amplitude=0.01), SineReference)
    assert isinstance(make_reference("zero"), ZeroReference)
    with pytest.raises(ValueError, match="nope"):
        make_excitation("nope")
    with pytest.raises(ValueError, match="chirp"):
        make_reference("chirp")
    with pytest.raises(TypeError, match="amplitud"):
        make_excitation("road_sweep", amplitud=0.01)
    with pytest.raises(TypeError, match="speed"):
        make_reference("zero", speed=1.0)
    with pytest.raises(ValueError, match="speed"):
        make_excitation("iso8608", speed=-1.0)


@pytest.mark.parametrize("name", ["sprung_sweep", "road_sweep", "iso8608", "bump"])
def test_common_interface(name):
    exc = make_excitation(name, n_envs=5)
    assert isinstance(exc, Excitation) and exc.n_envs == 5
    rng = np.random.default_rng(0)
    for i in range(5):
        exc.resample(i, rng)
    t = np.linspace(0.0, 2.0, 5)
    z, zd = exc.sample(t)
    assert z.shape == zd.shape == (exc.n_tracks, 5)
    assert z.dtype == zd.dtype == np.float64
    f = exc.frequency_hz(t)
    assert f.shape == (5,)
    if "sweep" in name:
        assert np.all((f >= 0.1) & (f <= 10.0))
    else:
        assert np.all(np.isnan(f))
    assert isinstance(make_reference("sine"), Reference)


def test_sample_cost_is_vectorised():
    # 4096 envs: a handful of numpy ops, well under a millisecond each on a desktop CPU
    import time
    road = ISO8608Road(n_envs=4096, duration=2.0)
    rng = np.random.default_rng(1)
    for i in range(4096):
        road.resample(i, rng)
    t = rng.uniform(0, 2.0, 4096)
    for exc in (road, RoadSweep(n_envs=4096), SprungMassSweep(n_envs=4096), Bump(n_envs=4096)):
        exc.sample(t)
        t0 = time.perf_counter()
        for _ in range(20):
            exc.sample(t)
        assert (time.perf_counter() - t0) / 20 < 0.02  # generous bound: a loop over envs is ~100×


@pytest.mark.parametrize("name, kwargs", [("iso8608", {"road_class": "C", "speed": 20.0, "duration": 2.0}),
                                          ("bump", {"tracks": "left"}), ("road_sweep", {}), ("sprung_sweep", {})])
def test_sample_into_equals_sample(name, kwargs):
    """The environments' per-step path (``sample_into``) writes exactly what ``sample`` returns."""
    from seat_env.road import make_excitation

    exc = make_excitation(name, n_envs=3, **kwargs)
    for i in range(3):
        exc.resample(i, np.random.default_rng(i))
    t = np.array([-0.01, 0.7, 1.02])
    z, z_dot = exc.sample(t)
    out = np.full((2 * z.shape[0], 3), np.nan)
    exc.sample_into(t, out)
    assert np.array_equal(out, np.vstack([z, z_dot]))
    if name == "iso8608":
        assert np.all(out[:, 0] == 0.0)  # flat road before the start
        with pytest.raises(ValueError, match="duration"):
            exc.sample_into(np.array([0.0, 0.0, 2.5]), out)


@pytest.mark.parametrize("name, kwargs", [("iso8608", {"road_class": "C", "speed": 20.0, "duration": 2.0}),
                                          ("bump", {"tracks": "left"}), ("road_sweep", {}), ("sprung_sweep", {})])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_time_is_refused_and_nothing_is_written(name, kwargs, bad):
    """``sample`` and the per-step ``sample_into`` (whose compiled code makes the check for the
    bump and the ISO road) both refuse a non-finite time by name, and ``out`` is left as it was."""
    exc = make_excitation(name, n_envs=3, **kwargs)
    for i in range(3):
        exc.resample(i, np.random.default_rng(i))
    t = np.array([0.1, bad, 0.3])
    with pytest.raises(ValueError, match="t must be finite"):
        exc.sample(t)
    out = np.full((2 * exc.n_tracks, 3), 7.0)
    with pytest.raises(ValueError, match="t must be finite"):
        exc.sample_into(t, out)
    assert np.all(out == 7.0)
