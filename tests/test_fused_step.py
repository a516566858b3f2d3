"""The environments' fused compiled step against the pieces it fuses, run one by one.

The fused step (``seat_env.envs._shell``) evaluates the sweep, the physics kernel, the
reference, the comfort filter (and the chattering high-pass), the reward and the streaming
metrics in one call. Here each piece runs through its own public API instead
(``excitation.sample``, ``truck_step`` / ``seat_only_step``, ``reference.sample``,
``CausalWeighting``, ``CausalSOS``, ``episode_metrics`` on the recorded trace) and the results must agree: bit for bit where the same arithmetic runs, to
rounding where the fused step uses its own vectorisable ``exp``.
"""

from __future__ import annotations

import math
from fractions import Fraction

import gymnasium as gym
import numpy as np
import pytest
from numba import njit

from seat_env.dynamics.seat_only import seat_only_step
from seat_env.dynamics.truck import truck_step
from seat_env.envs import make_config
from seat_env.metrics import CHATTER_FILTER_ORDER, CausalWeighting, episode_metrics
from seat_env.metrics.weighting import CausalSOS, butter_highpass_sos

N_STEPS = 400


def _drive(env_id: str, seed: int = 3, **kw):
    env = gym.make(env_id, episode_duration=N_STEPS * 1e-3, t_reach=0.05, **kw)
    env.reset(seed=seed)
    sim = env.unwrapped.sim
    rng = np.random.default_rng(seed)
    acts = rng.uniform(-1.2, 1.2, (N_STEPS, 1)).astype(np.float32)
    infos = [env.step(a) for a in acts]
    return env, sim, acts, [i[1:] for i in infos], [i[0] for i in infos]


# all five tasks (the ISO road and the randomised parameters included), the nonlinear seat, and
# sensor noise with an action delay
@pytest.mark.legacy_id  # the pieces recompute the -v0 ids' exp(−c) reward
@pytest.mark.parametrize("env_id,kw", [
    ("SeatEnv/TruckSeat-v0", {}), ("SeatEnv/PaperSeat-v0", {}), ("SeatEnv/TruckSeatBump-v0", {}),
    ("SeatEnv/TruckSeatRoad-v0", {}), ("SeatEnv/TruckSeatRandom-v0", {}),
    ("SeatEnv/PaperSeat-v0", dict(seat_force_law="nonlinear", sensor_noise=True, action_delay=2)),
    ("SeatEnv/TruckSeat-v0", dict(sensor_noise=True, action_delay=3)),
    # the chattering term on the high-passed force (truck and seat-only force)
    ("SeatEnv/TruckSeatBump-v0", dict(reward_weights={"chattering_signal": "force"})),
    ("SeatEnv/PaperSeat-v0", dict(reward_weights={"chattering_signal": "force"})),
])
def test_fused_step_equals_the_pieces(env_id, kw):
    env, sim, acts, steps, observations = _drive(env_id, **kw)
    cfg = make_config(env.unwrapped.task, episode_duration=N_STEPS * 1e-3, **kw)
    delay = [0.0] * cfg.action_delay
    if cfg.sensor_noise is not None:  # the env's noise stream: the third child of its seed
        from seat_env.envs.schema import NOISE_CHANNELS, noise_std

        rng = np.random.default_rng(np.random.SeedSequence(3).spawn(3)[2])  # refilled 64 draws at a time
        draws = np.concatenate([rng.standard_normal((64, len(NOISE_CHANNELS))) for _ in range(N_STEPS // 64 + 1)])
        draws = draws * np.array(noise_std(cfg))
    x_h_scale = sim.table[0]["scale"]
    truck = sim.truck
    exc, ref = sim.excitation, sim.reference
    n_state = 12 if truck else 2
    state = np.zeros((n_state, 1))
    if not truck:
        state[:, 0] = cfg.initial_state
    params = sim.params.copy()
    dt, n_sub = sim.dt, sim.n_sub
    comfort = CausalWeighting("Wk", 1.0 / dt, 1)
    chatter_hp = CausalSOS(butter_highpass_sos(cfg.chattering_cutoff_hz, 1.0 / dt, CHATTER_FILTER_ORDER), 1)
    z, zd = exc.sample(np.zeros(1))
    knots0 = np.vstack([z, zd])
    prev = 0.0
    record = {k: [] for k in ("t", "x_h", "x_hd", "seat_accel", "floor_accel", "actuator_force", "stroke")
              + (("tire_lift_off", "tire_force_ratio") if truck else ())}
    for k, (a, (reward, term, trunc, info)) in enumerate(zip(acts, steps)):
        t1 = np.array([(k + 1) * dt]) if k == 0 else np.array([steps[k - 1][3]["t"] + dt])
        z, zd = exc.sample(t1)
        knots1 = np.vstack([z, zd])
        u = float(np.clip(a[0], -1.0, 1.0))
        delay.append(u)
        cmd = np.array([delay.pop(0) * sim.action_scale])
        if truck:
            out = truck_step(state, params, knots0, knots1, cmd, dt, n_sub)
            x_h, seat_acc, force = state[4, 0], out[0, 0], out[4, 0]
            assert info["tire_lift_off"] == out[7, 0] and info["tire_force_ratio"] == out[8, 0]
            assert info["floor_position"] == info["x_s"] == out[1, 0]
        else:
            out = seat_only_step(state, params, knots0, knots1, cmd, dt, n_sub,
                                 nonlinear=cfg.seat_force_law == "nonlinear")
            x_h, seat_acc, force = state[0, 0], out[0, 0], cmd[0]
        x_hd = ref.sample(t1)[0][0]
        # the first observation entry: the seat position (with its noise channel's draw)
        noisy = x_h + (0.0 if cfg.sensor_noise is None else draws[k + 1, 0])
        assert observations[k][0] == np.float32(np.clip(noisy / x_h_scale, -10, 10))
        # the same arithmetic: bit-identical
        assert info["t"] == t1[0]
        assert info["x_h"] == x_h and info["seat_accel"] == seat_acc and info["actuator_force"] == force
        assert info["x_hd"] == x_hd and info["action_applied"] == cmd[0]
        assert info["action_clipped"] == (abs(float(a[0])) > 1.0)
        a_wk = comfort.step(np.array([seat_acc]))[0]
        w = cfg.reward_weights
        e = (x_h - x_hd) / 0.01
        assert info["cost_comfort"] == w.comfort * (a_wk * a_wk)
        assert info["cost_tracking"] == w.tracking * (e * e)
        f_hp = chatter_hp.step(np.array([force]))[0]
        ch = f_hp / sim.force_limit if w.chattering_signal == "force" else u - prev
        assert info["cost_chattering"] == w.chattering * ch * ch
        assert info["cost_effort"] == w.effort * ((force / sim.force_limit) * (force / sim.force_limit))
        # the fused reward uses its own exp: within 2 ulp of libm's
        cost = info["cost_tracking"] + info["cost_comfort"] + info["cost_chattering"] + info["cost_effort"]
        assert not term
        assert reward == pytest.approx(math.exp(-min(cost, 80.0)), rel=4.5e-16, abs=0)
        for key in record:
            record[key].append(info[key])
        knots0, prev = knots1, u
    # the streaming metrics equal the offline ones on the recorded trace
    assert steps[-1][2]  # truncated: the last step carries the episode's metrics
    rec = {k: np.array(v) for k, v in record.items()}
    offline = episode_metrics(rec, dt, t_reach=0.05, f_c=cfg.chattering_cutoff_hz,
                              force_limit=sim.force_limit, stroke_limit=sim.stroke_limit)
    online = steps[-1][3]["episode_metrics"]
    keys = ("tracking_rms", "tracking_max", "peak_force", "chattering_energy", "awk_rms", "vdv")
    if truck:
        keys += ("tire_lift_off_time", "peak_tire_force_ratio")
        assert online["peak_tire_force_ratio"] > 1.0
    for key in keys:
        assert online[key] == pytest.approx(offline[key], rel=1e-12, abs=1e-300), key


def test_exp_neg_matches_libm():
    from seat_env.envs._shell import MAX_COST, _exp_neg

    @njit
    def batch(c):
        out = np.empty_like(c)
        for i in range(c.shape[0]):
            out[i] = _exp_neg(c[i])
        return out

    c = np.concatenate([np.linspace(0.0, MAX_COST, 200001), np.random.default_rng(1).uniform(0, MAX_COST, 100000),
                        [0.0, 0.5, 1e-300, 79.99999999, MAX_COST]])
    ref = np.exp(-c)
    assert np.all(np.abs(batch(c) - ref) <= 4.5e-16 * ref)


def test_fma_is_exactly_rounded():
    from seat_env._numerics import fma

    @njit
    def batch(a, b, c):
        out = np.empty_like(a)
        for i in range(a.shape[0]):
            out[i] = fma(a[i], b[i], c[i])
        return out

    rng = np.random.default_rng(2)
    a, b, c = (rng.normal(0, 1, 2000) * 10.0 ** rng.integers(-8, 8, 2000) for _ in range(3))
    got = batch(a, b, c)
    for x, y, z, g in zip(a, b, c, got):
        assert g == float(Fraction(x) * Fraction(y) + Fraction(z))
    # the point of an fma: one rounding, where a*b + c rounds twice
    x = 1.0 + 2.0 ** -30
    assert batch(np.array([x]), np.array([x]), np.array([-1.0]))[0] == 2.0 ** -29 + 2.0 ** -60
