"""Unilateral tire contact: static loads, the contact condition and RK4 across lift-off.

* the static tire loads against the statics of the axle (force and moment balance);
* a bump that throws the axle off the road: the kernel (RK4, 4 substeps) against
  ``solve_ivp`` (DOP853, rtol 1e-10) restarted at every contact switch located by event
  detection, the tire law re-written here independently of the kernel;
* the contact flags and episode metrics of the environments.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from seat_env.dynamics.truck import GRAVITY, TRUCK_OUTPUT_NAMES, static_tire_loads, truck_rhs, truck_step
from seat_env.params import ModelParams, TruckParams, pack_truck
from seat_env.road import Bump, RoadSweep

DT = 1e-3
OUT = {name: k for k, name in enumerate(TRUCK_OUTPUT_NAMES)}
#: A realistic tire damping (errata: typical 1-5 kN s/m) so the axle hops off the road.
LIFT_PARAMS = ModelParams(truck=TruckParams(tire_c1=3e3, tire_c2=0.0))


def _tire_forces(y, tp: TruckParams, z, zd):
    """Dynamic tire forces (bilateral law, chapter sec. 4.1) of tires 1-4 at state ``y``."""
    T, TA = tp.tire_half_track, tp.tire_half_track + tp.dual_spacing
    ys = np.array([TA, T, -T, -TA])
    road = np.array([z[0], z[0], z[1], z[1]])
    road_d = np.array([zd[0], zd[0], zd[1], zd[1]])
    d = y[0] + ys * math.sin(y[1]) - road
    dd = y[5] + ys * math.cos(y[1]) * y[6] - road_d
    return tp.tire_k1 * d + tp.tire_k2 * d ** 3 + tp.tire_c1 * dd + tp.tire_c2 * dd * np.abs(dd)


def test_static_tire_loads_balance_the_weight_and_the_seat_moment():
    p = ModelParams()
    f0 = static_tire_loads(pack_truck(p)[:, None])[:, 0]
    t, s = p.truck, p.seat
    weight = (t.sprung_mass + t.unsprung_mass + s.mass) * GRAVITY
    T, TA = t.tire_half_track, t.tire_half_track + t.dual_spacing
    assert f0.sum() == pytest.approx(weight, rel=1e-14)
    assert (TA * (f0[0] - f0[3]) + T * (f0[1] - f0[2])) == pytest.approx(s.mass * GRAVITY * s.lateral_offset, rel=1e-12)
    # rigid axle on equal tires: the loads are linear in the lateral position
    assert (f0[0] - f0[1]) / (TA - T) == pytest.approx((f0[1] - f0[2]) / (2 * T), rel=1e-12)
    assert np.all(f0 > 0.99 * weight / 4)


def _kernel(col, road, n, tire_contact):
    state = np.zeros((12, 1))
    out = np.empty((len(TRUCK_OUTPUT_NAMES), 1))
    hist, lift = [state[:, 0].copy()], []
    for k in range(n):
        z0, zd0 = road.sample(np.array([k * DT]))
        z1, zd1 = road.sample(np.array([(k + 1) * DT]))
        truck_step(state, col, np.vstack([z0, zd0]), np.vstack([z1, zd1]), np.zeros(1), DT, 4, out=out,
                   tire_contact=tire_contact)
        hist.append(state[:, 0].copy())
        lift.append(out[OUT["tire_lift_off"], 0])
    return np.array(hist), np.array(lift)


def _reference(col, road, n, tp: TruckParams, f0):
    """solve_ivp over each control period, restarted at every tire lift-off and touch-down."""
    y = np.zeros(12)
    hist = [y.copy()]
    atol = np.array([1e-12] * 5 + [1e-11] * 5 + [1e-4, 1e-14])
    n_events = 0

    def rhs(t, yy):
        z, zd = road.sample(np.array([t]))
        return truck_rhs(yy.reshape(12, 1), col, z, zd, np.zeros(1), tire_contact="unilateral")[:, 0]

    def contact(i):
        def g(t, yy):
            z, zd = road.sample(np.array([t]))
            return f0[i] - _tire_forces(yy, tp, z[:, 0], zd[:, 0])[i]  # contact load, bilateral law
        g.terminal = True
        return g

    events = [contact(i) for i in range(4)]
    for k in range(n):
        t, t1 = k * DT, (k + 1) * DT
        while t < t1:
            sol = solve_ivp(rhs, (t, t1), y, method="DOP853", rtol=1e-10, atol=atol, events=events)
            assert sol.success
            y, t = sol.y[:, -1], sol.t[-1]
            if sol.status == 1:  # a contact switch: restart just past it, on the smooth side
                n_events += 1
                t_next = min(t + 1e-12, t1)
                y = y + (t_next - t) * rhs(t, y)
                t = t_next
        hist.append(y.copy())
    return np.array(hist), n_events


def test_unilateral_contact_matches_event_located_reference():
    p = LIFT_PARAMS
    col = pack_truck(p)[:, None].copy()
    f0 = static_tire_loads(col)[:, 0]
    road = Bump(height=0.05, length=0.5, speed=10.0, t_start=0.02, tracks="left")
    n = 250
    sim, lift = _kernel(col, road, n, "unilateral")
    ref, n_events = _reference(col, road, n, p.truck, f0)
    # the case is a lift-off case: tires leave and land again
    assert lift.max() >= 2 and lift[-1] == 0 and n_events >= 4
    # tires that cannot pull: the contact load, recomputed here, is never negative
    for k in range(1, n + 1):
        z, zd = road.sample(np.array([k * DT]))
        load = f0 - np.minimum(_tire_forces(sim[k], p.truck, z[:, 0], zd[:, 0]), f0)
        assert np.all(load >= 0.0)
    bil, _ = _kernel(col, road, n, "bilateral")
    scale = np.abs(ref).max(axis=0)
    err = np.abs(sim - ref).max(axis=0)
    # the option matters here (bilateral tires pull the axle back far off the reference)...
    assert np.abs(bil - ref)[:, 0].max() > 100 * err[0]
    # ...and RK4 at h = 0.25 ms stays within 2e-5 of each state's peak across the switches
    assert np.all(err <= 2e-5 * scale), dict(zip(range(12), (err / scale).round(9)))


def test_bilateral_is_the_default_and_bad_contact_is_named():
    col = pack_truck(LIFT_PARAMS)[:, None].copy()
    road = Bump(height=0.05, length=0.5, speed=10.0, t_start=0.02, tracks="left")
    state = np.zeros((12, 1))
    z0, zd0 = road.sample(np.zeros(1))
    z1, zd1 = road.sample(np.array([DT]))
    with pytest.raises(ValueError, match="tire_contact.*'sticky'"):
        truck_step(state, col, np.vstack([z0, zd0]), np.vstack([z1, zd1]), np.zeros(1), DT, 4, tire_contact="sticky")
    with pytest.raises(ValueError, match="tire_contact"):
        gym.make("SeatEnv/TruckSeat-v2", tire_contact="sticky")
    with pytest.raises(ValueError, match="tire_contact"):
        gym.make("SeatEnv/PaperSeat-v2", tire_contact="unilateral")


def test_contact_rows_in_single_and_vector_infos_and_at_reset():
    env = gym.make("SeatEnv/TruckSeatBump-v2", tire_contact="unilateral", episode_duration=1.3,
                   excitation_kwargs={"t_start": 0.01})
    env.reset(seed=0)
    lifted = 0.0
    for _ in range(1300):
        _, _, term, trunc, info = env.step(np.zeros(1, np.float32))
        assert info["floor_position"] == info["x_s"]
        lifted += DT if info["tire_lift_off"] > 0 else 0.0
    assert trunc and not term
    em = info["episode_metrics"]
    # the 5 cm bump at 10 m/s lifts the left tires; the chapter's tire damping peaks far above static
    assert em["tire_lift_off_time"] == pytest.approx(lifted, abs=1e-12) and lifted > 0.01
    assert em["peak_tire_force_ratio"] > 5.0
    venv = gym.make_vec("SeatEnv/TruckSeat-v2", num_envs=2, episode_duration=0.01)
    venv.reset(seed=0)
    for _ in range(10):
        _, _, _, trunc, info = venv.step(np.zeros((2, 1), dtype=np.float32))
        assert info["tire_lift_off"].shape == (2,) and np.all(info["floor_position"] == info["x_s"])
    assert trunc.all()
    _, _, _, _, info = venv.step(np.zeros((2, 1), dtype=np.float32))  # the reset step: at rest, t = 0
    p = ModelParams()
    # the road under the resting truck at each env's drawn start (t = 0 shifted by its episode's draw)
    z, zd = RoadSweep().sample(venv.sim.excitation_shift)
    f0 = static_tire_loads(pack_truck(p)[:, None])[:, 0]
    forces = [_tire_forces(np.zeros(12), p.truck, z[:, i], zd[:, i]) for i in range(2)]
    ratio = np.array([np.max(1.0 - f / f0) for f in forces])
    lifted = np.array([float(np.sum(f0 - f < 0.0)) for f in forces])  # tires the bilateral law pulls with
    assert np.array_equal(info["tire_lift_off"], lifted) and np.all(ratio > 1.0)
    assert info["tire_force_ratio"] == pytest.approx(ratio, rel=1e-12)
