"""Tests of the QFT toolkit (baselines.qft): eq. (7)/(8) bounds, templates, I_c, analysis, design, CLI."""
from __future__ import annotations

import contextlib
import io
import json

import control
import numpy as np
import pytest
from scipy import integrate

from baselines.qft import (
    ParameterBox,
    UncertainPlant,
    eta_bounds,
    freqresp,
    information_content,
    information_content_band,
    intersect_bounds,
    loop_shape,
    minimum_phase_allpass_split,
    robust_stability,
    sensitivity_bounds,
    stability_bounds,
    templates,
    tracking_bounds,
    worst_case_eta,
)
from baselines.qft.cli import main
from baselines.qft.example import chapter_controllers, chapter_plant, chapter_weights


def _eta_direct(P, G, w1, w2, w):
    """η = W1|S| + W2|T| from python-control closed loops (independent of eq. (7)/(8))."""
    S = control.feedback(1, P * G)
    T = control.feedback(P * G, 1)
    s = 1j * w
    return abs(w1(s)) * abs(S(s)) + abs(w2(s)) * abs(T(s))


@pytest.mark.parametrize("omega", [0.05, 0.7, 3.0, 40.0, 500.0])
def test_eq8_bounds_agree_with_direct_eta(omega):
    plant = chapter_plant()
    w1, w2 = chapter_weights()
    params = plant.box.grid(2)
    (b,) = eta_bounds(plant, [omega], w1, params=params, phases_deg=np.arange(-360, 1, 30.0))
    pm0, _ = plant.nominal_split()
    rng = np.random.default_rng(int(omega * 100))
    n_in = n_out = 0
    for _ in range(60):
        i = rng.integers(len(b.phases_deg))
        mag_db = rng.uniform(-40, 80)
        l = 10 ** (mag_db / 20) * np.exp(1j * np.radians(b.phases_deg[i]))
        # realise L_m0(iω) = l with the constant controller G = l / P_m0(iω)
        g = l / freqresp(pm0, omega)
        eta = max(
            (abs(w1(1j * omega)) + abs(w2(1j * omega)) * abs(freqresp(plant.plant(p), omega) * g))
            / abs(1 + freqresp(plant.plant(p), omega) * g)
            for p in params
        )
        if abs(eta - 1) < 1e-6:
            continue
        inside = b.grid_contains(b.phases_deg[i], mag_db)
        assert inside == (eta <= 1), (omega, b.phases_deg[i], mag_db, eta)
        assert b.contains(l) == (eta <= 1)
        n_in += inside
        n_out += not inside
    assert n_in > 0 and n_out > 0


def test_eq7_identity_against_python_control():
    """η via r = P0/(P Pa0) and L_m0 (eq. (7)) equals η from control.feedback."""
    plant = chapter_plant()
    w1, w2 = chapter_weights()
    G = chapter_controllers()["G"]
    pm0, pa0 = plant.nominal_split()
    for p in plant.box.vertices()[:4]:
        P = plant.plant(p)
        for w in (0.1, 1.3, 20.0):
            r = freqresp(plant.p0, w) / (freqresp(P, w) * freqresp(pa0, w))
            lm0 = freqresp(pm0 * G, w)
            eta7 = (abs(w1(1j * w)) * abs(r) + abs(w2(1j * w)) * abs(lm0)) / abs(r + lm0)
            assert eta7 == pytest.approx(_eta_direct(P, G, w1, w2, w), rel=1e-9)


def test_allpass_split():
    P = control.tf([-0.1 * 2, 2], [0.5, 1, 0])  # 2(1-0.1s)/(s(1+0.5s))
    pm, pa = minimum_phase_allpass_split(P)
    w = np.logspace(-2, 3, 50)
    np.testing.assert_allclose(np.abs(freqresp(pa, w)), 1.0, rtol=1e-12)
    np.testing.assert_allclose(freqresp(pm, w) * freqresp(pa, w), freqresp(P, w), rtol=1e-10)
    assert np.all(np.real(np.roots(pm.num[0][0])) < 0)
    assert freqresp(pa, 1e-9) == pytest.approx(1.0)


def _kplant(k_range=(1.0, 4.0), a=2.0):
    return UncertainPlant(lambda k: control.tf([k], [1, a, 0]), {"k": k_range}, nominal={"k": k_range[0]})


def test_template_of_gain_uncertain_plant_is_vertical_segment():
    (t,) = templates(_kplant(), [1.5], n_grid=9)
    assert t.phase_span_deg == pytest.approx(0.0, abs=1e-9)
    assert t.mag_span_db == pytest.approx(20 * np.log10(4.0), rel=1e-12)
    assert np.all(t.phase_deg == pytest.approx(-90 - np.degrees(np.arctan(1.5 / 2.0))))


def test_stability_bound_hand_computed_m_circle():
    """Single plant, |T| ≤ μ at phase −180°: allowed q ≤ μ/(1+μ) or q ≥ μ/(μ−1)."""
    mu = 1.5
    plant = _kplant((2.0, 2.0))
    (b,) = stability_bounds(plant, [1.0], mu=mu, phases_deg=np.array([-180.0, -90.0]))
    (lo1, hi1), (lo2, hi2) = b.intervals[0]
    assert lo1 == 0 and hi1 == pytest.approx(mu / (1 + mu))
    assert lo2 == pytest.approx(mu / (mu - 1)) and hi2 == np.inf
    # at −90°: |L|²/(1+|L|²) ≤ μ² always for μ > 1
    assert b.intervals[1] == [(0.0, np.inf)]


def test_sensitivity_and_tracking_and_intersection_consistent():
    plant = _kplant()
    w = [0.5, 2.0]
    ph = np.arange(-360.0, 1.0, 20.0)
    sb = sensitivity_bounds(plant, w, mu_s=2.0, phases_deg=ph, n_grid=5)
    tb = tracking_bounds(plant, w, delta_db=3.0, phases_deg=ph, n_grid=5)
    both = intersect_bounds(sb, tb)
    rng = np.random.default_rng(1)
    for k in range(2):
        for _ in range(40):
            l = 10 ** rng.uniform(-1, 3) * np.exp(1j * np.radians(rng.choice(ph)))
            r = [1.0 / freqresp(plant.plant(p), w[k]) * freqresp(plant.p0, w[k]) for p in plant.box.grid(5)]
            s_ok = max(abs(ri / (ri + l)) for ri in r) <= 2.0
            t = [20 * np.log10(abs(l / (ri + l))) for ri in r]
            t_ok = max(t) - min(t) <= 3.0
            assert sb[k].contains(l) == s_ok
            assert tb[k].contains(l) == t_ok
            assert both[k].contains(l) == (s_ok and t_ok)
    # k spread of 12 dB: tracking within 3 dB needs |L| large at low frequency
    assert not tb[0].contains(0.5 * np.exp(-1j * np.pi / 2))


def test_information_content_closed_forms():
    K, wc = 3.0, 2.0
    assert information_content(control.tf([K], [1]), wc, "e") == pytest.approx(wc * np.log(K))
    assert information_content(control.tf([K], [1]), wc, "dB") == pytest.approx(wc * 20 * np.log10(K))
    # first order K/(s/a + 1): ∫ ln K − ½ ln(1 + (ω/a)²) dω, with ∫ ln(1+x²) = x ln(1+x²) − 2x + 2 atan x
    a = 0.7
    G = control.tf([K], [1 / a, 1])
    F = lambda x: x * np.log1p(x * x) - 2 * x + 2 * np.arctan(x)
    closed = lambda w: w * np.log(K) - 0.5 * a * F(w / a)
    assert information_content(G, wc, "e") == pytest.approx(closed(wc), rel=1e-8)
    assert information_content(G, wc, "10") == pytest.approx(closed(wc) / np.log(10), rel=1e-8)
    # band reading: |G| > 1 up to ω1 = a√(K²−1)
    w1 = a * np.sqrt(K * K - 1)
    assert information_content_band(G, "e") == pytest.approx(closed(w1), rel=1e-6)
    assert information_content_band(control.tf([0.5], [1 / a, 1]), "dB") == 0.0


def test_chapter_ic_reading_independent_quad():
    """The dB band reading of G, recomputed here with plain quad between the two |G| = 1 crossings."""
    from scipy.optimize import brentq

    G = chapter_controllers()["G"]
    f = lambda lw: np.log(abs(freqresp(G, np.exp(lw))))
    w_lo, w_hi = np.exp(brentq(f, np.log(0.5), np.log(10))), np.exp(brentq(f, np.log(20), np.log(500)))
    ref = integrate.quad(lambda w: 20 * np.log10(abs(freqresp(G, w))), w_lo, w_hi)[0]
    assert information_content_band(G, "dB") == pytest.approx(ref, rel=1e-6)


def test_bad_input_raises():
    with pytest.raises(ValueError, match="bounds"):
        ParameterBox({})
    with pytest.raises(ValueError, match="lower"):
        ParameterBox({"k": (3.0, 1.0)})
    with pytest.raises(ValueError, match="nominal"):
        UncertainPlant(lambda k: control.tf([k], [1, 0]), {"k": (1, 2)}, nominal={"k": 5})
    with pytest.raises(ValueError, match="omegas"):
        templates(_kplant(), [])
    with pytest.raises(ValueError, match="base"):
        information_content(control.tf([1], [1]), 1.0, "7")
    with pytest.raises(ValueError, match="n_start"):
        loop_shape(_kplant(), 0.1, n_start=3, n_max=2)


def test_box_edges_and_vertices():
    box = ParameterBox({"k": (1, 3), "b": (0.05, 0.1), "d": (0.3, 1)})
    assert len(box.vertices()) == 8
    e = box.edges(3)  # 8 vertices + 12 edge midpoints
    assert len(e) == 20
    assert all(box.contains(p) for p in e)


def test_worst_case_matches_direct_evaluation():
    plant = chapter_plant()
    w1, w2 = chapter_weights()
    G = chapter_controllers()["G"]
    wc = worst_case_eta(plant, G, w1, omega=np.logspace(-2, 2, 200), n_grid=3, n_edge=0)
    assert wc.eta_max >= wc.eta_bar.max() - 1e-12
    assert plant.box.contains(wc.params_at_max)
    direct = _eta_direct(plant.plant(wc.params_at_max), G, w1, w2, wc.omega_at_max)
    assert direct == pytest.approx(wc.eta_max, rel=1e-9)
    # low-frequency limit: η → (1.8/2.8)/(k G(0)) + W2(0)·1 with k = 1 worst
    g0 = abs(freqresp(G, 1e-9))
    assert wc.eta_bar[0] == pytest.approx((1.8 / 2.8) / g0 + 2 / 3, rel=2e-2)


def test_robust_stability_detects_nonminimum_phase_instability():
    plant = chapter_plant()
    # char. poly d s² + (1 − kKb) s + kK: unstable iff kKb > 1
    assert robust_stability(plant, control.tf([1.0], [1])).robustly_stable
    rep = robust_stability(plant, control.tf([20.0], [1]))
    assert not rep.robustly_stable
    assert rep.worst_params["k"] * 20 * rep.worst_params["b"] > 1


def test_loop_shape_easy_feasible_problem():
    plant = UncertainPlant(lambda k: control.tf([k], [1, 1]), {"k": (1.0, 2.0)})
    res = loop_shape(plant, 0.3, 0.3, quick=True)
    assert res.feasible
    w = np.logspace(-3, 3, 300)
    eta = max(np.max(np.abs(0.3 + 0.3 * np.abs(L)) / np.abs(1 + L)) for L in
              (freqresp(plant.plant({"k": k}), w) * freqresp(res.controller, w) for k in (1.0, 1.5, 2.0)))
    assert eta <= 1.0 + 1e-9


def test_cli_example_json_quick(tmp_path, monkeypatch):
    monkeypatch.setenv("SEAT_ENV_CACHE_DIR", str(tmp_path))
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["example", "--json", "--quick"])
    assert rc == 0
    out = json.loads(buf.getvalue())
    for key in ("G", "G_bar", "designed"):
        for f in ("eta_max", "omega_at_eta_max", "meets_spec", "robustly_stable", "I_c"):
            assert f in out[key], (key, f)
    assert "I_c_readings" in out and "G" in out["I_c_readings"]
    # G's spec violation follows from the low-frequency limit computed by hand (G(0) ≈ 0.65 < 1.93)
    assert out["G"]["meets_spec"] is False
    assert out["designed"]["eta_max"] < out["G"]["eta_max"]


def test_cli_example_cache_reuses_and_refreshes(tmp_path, monkeypatch):
    """The second run reads the cached result (no recomputation); a damaged cache file or
    ``--no-cache`` recomputes; the JSON printed is the same each time."""
    import baselines.qft.example as example

    monkeypatch.setenv("SEAT_ENV_CACHE_DIR", str(tmp_path))
    calls, computed = [], []
    real = example.run_example

    def counted(**kw):  # computed once for real: what is checked is when the CLI recomputes, not the design
        calls.append(kw)
        computed[:] = computed or [real(**kw)]
        return computed[0]

    monkeypatch.setattr(example, "run_example", counted)

    def run(*extra):
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            assert main(["example", "--json", "--quick", *extra]) == 0
        return json.loads(buf.getvalue())

    first = run()
    assert len(calls) == 1
    (cached,) = tmp_path.glob("qft_example_*.json")
    assert run() == first and len(calls) == 1          # served from the cache
    cached.write_text("{not json")
    assert run() == first and len(calls) == 2          # damaged: recomputed and rewritten
    assert json.loads(cached.read_text()) == first
    assert run("--no-cache") == first and len(calls) == 3
