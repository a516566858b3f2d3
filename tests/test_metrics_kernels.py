"""Compiled per-step paths: non-contiguous / read-only / float32 inputs give the same numbers."""

import numpy as np

from seat_env.metrics import CausalWeighting, EpisodeMetricsAccumulator, frequency_weighted

DT = 1e-3


def _odd_layouts(v):
    """Same values as float64 contiguous, strided, read-only and float32-exact."""
    strided = np.repeat(v, 2)[::2]
    ro = v.copy()
    ro.setflags(write=False)
    return [v, strided, ro, np.broadcast_to(v, v.shape)]


def test_causal_step_accepts_any_layout():
    rng = np.random.default_rng(3)
    x = rng.standard_normal((400, 3)).astype(np.float32).astype(float)
    ref = frequency_weighted(x, 1000.0, "Wk")
    for k_layout in range(4):
        cw = CausalWeighting("Wk", 1000.0, 3)
        y = np.array([cw.step(_odd_layouts(x[k])[k_layout]) for k in range(len(x))])
        np.testing.assert_allclose(y, ref, rtol=1e-12, atol=1e-14)
    cw = CausalWeighting("Wk", 1000.0, 3)
    y32 = np.array([cw.step(x[k].astype(np.float32)) for k in range(len(x))])
    np.testing.assert_allclose(y32, ref, rtol=1e-12, atol=1e-14)
    # returned array is new each call (caller owns it)
    a, b = cw.step(x[0]), cw.step(x[1])
    assert a is not b and not np.shares_memory(a, cw.zi)


def test_accumulator_update_layout_independent():
    rng = np.random.default_rng(4)
    n, n_envs = 1300, 2
    data = [[np.full(n_envs, k * DT)] + list(rng.standard_normal((8, n_envs))) for k in range(n)]
    kw = dict(force_limit=1.0, stroke_limit=0.5, supply_pressure=2e7)
    ref = EpisodeMetricsAccumulator(n_envs, DT, t_reach=0.3, **kw)
    odd = EpisodeMetricsAccumulator(n_envs, DT, t_reach=0.3, **kw)
    for k, row in enumerate(data):
        ref.update(*row[:6], stroke=row[6], load_pressure=row[7], load_flow=row[8])
        lay = [_odd_layouts(v)[(k + i) % 4] for i, v in enumerate(row)]
        odd.update(*lay[:6], stroke=lay[6], load_pressure=lay[7], load_flow=lay[8])
    r0, r1 = ref.results(), odd.results()
    assert set(r0) == set(r1)
    for key in r0:
        np.testing.assert_array_equal(r0[key], r1[key], err_msg=key)
    # index-array reset == boolean-mask reset
    ref.reset(np.array([False, True]))
    odd.reset(np.array([1]))
    np.testing.assert_array_equal(ref._S, odd._S)
    assert np.all(ref._S[:, 1] == 0.0) and np.all(ref._w_seat.zi[:, :, 1] == 0.0)
