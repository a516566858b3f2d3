"""The declared layout of the fused step (``seat_env.envs.schema``) and the one reset/step path.

* every layout derived from the schema agrees with it (kernel constants, ``C``, ``W``, the
  observation table, the noise vector, the info dicts);
* a row added to :data:`~seat_env.envs.schema.OBSERVATIONS` appears in the observation space and
  carries its signal (the docs' worked example);
* every observation entry and the reset info equal the physical signal computed independently,
  through the public piecewise APIs (``truck_outputs``, ``seat_only_rhs``, ``excitation.sample``,
  ``reference.sample``, the env's seeded noise stream), at reset and after steps, for every
  task and every option that changes the physics or the observation.
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import seat_env  # noqa: F401  (registers the ids)
from seat_env.dynamics.seat_only import seat_only_rhs
from seat_env.dynamics.truck import TRUCK_OUTPUT_NAMES, TRUCK_STATE_NAMES, truck_outputs
from seat_env.envs import _shell, schema
from seat_env.envs.core import observation_table
from seat_env.envs.schema import Observation

_OUT = {k: j for j, k in enumerate(TRUCK_OUTPUT_NAMES)}
_ST = {k: j for j, k in enumerate(TRUCK_STATE_NAMES)}

CASES = [
    ("SeatEnv/PaperSeat-v2", {}),
    ("SeatEnv/PaperSeat-v2", dict(seat_force_law="nonlinear", initial_state=(0.02, -0.1))),
    ("SeatEnv/PaperSeat-v2", dict(sensor_noise=True, action_delay=2, observation_mode="full_state")),
    ("SeatEnv/TruckSeat-v2", {}),
    ("SeatEnv/TruckSeat-v2", dict(sensor_noise=True, action_delay=3, observation_mode="full_state")),
    ("SeatEnv/TruckSeatRandom-v2", dict(tire_contact="unilateral")),
    ("SeatEnv/TruckSeatRoad-v2", dict(observation_mode="full_state")),
    ("SeatEnv/TruckSeatBump-v2", dict(sensor_noise=True)),
]


# ---------------------------------------------------------------------------- layouts agree
def test_kernel_constants_name_their_slots():
    for prefix, names in (("R_", schema.INFO_ROWS), ("C_", schema.CONSTS), ("W_", schema.W_FIXED)):
        consts = {k: v for k, v in vars(_shell).items() if k.startswith(prefix) and isinstance(v, int)}
        assert consts, prefix
        assert len(set(consts.values())) == len(consts), f"two {prefix}* constants share a slot"
        assert all(0 <= v < len(names) for v in consts.values())
    assert _shell.N_INFO == len(schema.INFO_ROWS)
    assert schema.CONSTS[_shell.C_OFF_OBS_SOURCE] == "off_obs_source"
    assert schema.INFO_ROWS[_shell.R_XHD] == "x_hd" and schema.INFO_ROWS[_shell.R_TRATIO] == "tire_force_ratio"
    assert schema.W_FIXED[_shell.W_TFRAC] == "time_fraction"


@pytest.mark.parametrize("env_id,kw", CASES[:5])
def test_allocations_follow_the_schema(env_id, kw):
    env = gym.make(env_id, **kw)
    sim = env.unwrapped.sim
    cfg = sim.config
    entries = schema.observations_for(cfg)
    table = observation_table(cfg)
    # the observation table, the space, the env's names and the kernel's gather tables agree
    assert [r["name"] for r in table] == [e.name for e in entries] == env.unwrapped.observation_names
    assert env.observation_space.shape == (len(entries),) == (int(sim.C[_shell.C_N_OBS]),)
    c = {name: sim.C[k] for k, name in enumerate(schema.CONSTS)}
    n = len(entries)
    for tab, want in (("obs_scale", [schema.scale_of(e, cfg) for e in entries]),
                      ("obs_noise", [-1 if e.noise is None else e.noise for e in entries])):
        o = int(c[f"off_{tab}"])
        assert sim.C[o:o + n].tolist() == want, tab
    # C: the scalars, then exactly the declared tables back to back
    offsets = [int(c[f"off_{t}"]) for t in schema.C_TABLES]
    assert offsets[0] == len(schema.CONSTS) and offsets == sorted(offsets)
    # W: fixed rows, then the blocks in order, ending at the array's last row
    blocks = sim._blocks
    assert list(blocks) == list(schema.W_BLOCKS)
    assert blocks["state"][0] == len(schema.W_FIXED) and blocks["delay"][1] == sim.W.shape[0]
    assert all(blocks[a][1] == blocks[b][0] for a, b in zip(schema.W_BLOCKS, schema.W_BLOCKS[1:]))
    for b in schema.W_BLOCKS:
        assert c[f"row_{b}"] == blocks[b][0]
    assert sim.delay.shape[0] == cfg.action_delay
    # the noise vector has one std per declared channel
    assert sim._noise.shape[1] == len(schema.NOISE_CHANNELS)
    # the step's info dict (single and vector) has the declared keys
    env.reset(seed=0)
    info = env.step(np.zeros(1, np.float32))[4]
    assert set(info) == set(schema.INFO_KEYS) | set(schema.BOOL_KEYS)
    assert list(info) == list(schema.STEP_KEYS) and len(set(schema.STEP_KEYS)) == len(schema.STEP_KEYS)
    assert list(info)[:17] == list(schema.INFO_KEYS[:17])
    venv = gym.make_vec(env.spec.id, num_envs=2)
    venv.reset(seed=0)
    vinfo = venv.step(np.zeros((2, 1), np.float32))[4]
    assert list(vinfo) == list(schema.STEP_KEYS) + [f"_{k}" for k in schema.STEP_KEYS]


# ---------------------------------------------------------------------------- adding one row
def test_one_added_row_is_observed(monkeypatch):
    """The worked example of docs/environments.md: one Observation row, nothing else."""
    row = Observation("seat_accel", "m/s^2", "seat acceleration", "seat_accel",
                      {"truck": 9.81, "seat_only": 9.81}, noise=None)
    monkeypatch.setattr(schema, "OBSERVATIONS", schema.OBSERVATIONS + (row,))
    for env_id in ("SeatEnv/TruckSeat-v2", "SeatEnv/PaperSeat-v2"):
        env = gym.make(env_id)
        assert env.observation_space.shape == (13,)
        assert env.unwrapped.observation_names[-1] == "seat_accel"
        assert env.unwrapped.observation_table[-1]["scale"] == 9.81
        obs, _ = env.reset(seed=1)
        assert obs[-1] == np.float32(env.unwrapped.sim._info[_shell.R_ACC, 0] / 9.81)
        for a in np.linspace(-1, 1, 30, dtype=np.float32):
            obs, _, _, _, info = env.step(np.array([a]))
            assert obs[-1] == np.float32(np.clip(info["seat_accel"] / 9.81, -10, 10))
            assert info["seat_accel"] != 0.0
        venv = gym.make_vec(env_id, num_envs=3)
        assert venv.single_observation_space.shape == (13,)
        obs, _ = venv.reset(seed=1)
        obs, _, _, _, info = venv.step(np.zeros((3, 1), np.float32))
        assert np.array_equal(obs[:, -1], np.clip(info["seat_accel"] / 9.81, -10, 10).astype(np.float32))


def test_a_row_with_an_unknown_source_is_refused(monkeypatch):
    row = Observation("oops", "1", "", "W.no_such_row", {"truck": 1.0})
    monkeypatch.setattr(schema, "OBSERVATIONS", schema.OBSERVATIONS + (row,))
    with pytest.raises(ValueError, match="oops.*W.no_such_row"):
        gym.make("SeatEnv/TruckSeat-v2")


# ---------------------------------------------------------------------------- every entry's signal
def _signals(sim, prev_t, prev_action):
    """Env 0's physical signals at its current state, by entry name, from the public pieces."""
    cfg = sim.config
    t = sim.t.copy()
    s = sim.state.copy()
    z, zd = sim.excitation.sample(t + sim.excitation_shift)  # the -v2 episode's drawn shifts (0 before)
    x_hd, xd_hd, xdd_hd = sim.reference.sample(t + sim.reference_shift)
    sig = dict(x_hd=x_hd[0], xdot_hd=xd_hd[0], xddot_hd=xdd_hd[0], prev_action=prev_action,
               time_fraction=t[0] / cfg.episode_duration)
    if sim.truck:
        out = truck_outputs(s, sim.params.copy(), z, zd, tire_contact=cfg.tire_contact)[:, 0]
        sig.update(x_h=s[_ST["x_h"], 0], xdot_h=s[_ST["xdot_h"], 0], x_s=out[_OUT["floor_pos"]],
                   xdot_s=out[_OUT["floor_vel"]], xddot_s=out[_OUT["floor_accel"]],
                   load_pressure=s[_ST["load_pressure"], 0], spool_position=s[_ST["spool_position"], 0],
                   x_u=s[0, 0], theta_u=s[1, 0], x_cg=s[2, 0], theta_s=s[3, 0], xdot_u=s[5, 0], thetadot_u=s[6, 0],
                   xdot_cg=s[7, 0], thetadot_s=s[8, 0], road_left=z[0, 0], road_right=z[1, 0],
                   roaddot_left=zd[0, 0], roaddot_right=zd[1, 0])
        info = dict(seat_accel=out[_OUT["seat_accel"]], actuator_force=out[_OUT["actuator_force"]],
                    load_flow=out[_OUT["load_flow"]], tire_lift_off=out[_OUT["tire_lift_off"]],
                    tire_force_ratio=out[_OUT["tire_force_ratio"]])
    else:
        if prev_t is None:  # at reset the floor acceleration is reported as 0
            facc = 0.0
        else:
            facc = (zd[0, 0] - sim.excitation.sample(np.array([prev_t]) + sim.excitation_shift)[1][0, 0]) / sim.dt
        sig.update(x_h=s[0, 0], xdot_h=s[1, 0], x_s=z[0, 0], xdot_s=zd[0, 0], xddot_s=facc, load_pressure=0.0,
                   spool_position=0.0)
        acc = seat_only_rhs(s, sim.params.copy(), z[0], zd[0], np.zeros(1), cfg.seat_force_law == "nonlinear")
        info = dict(seat_accel=acc[1, 0], actuator_force=0.0, load_flow=0.0, tire_lift_off=0.0,
                    tire_force_ratio=0.0)
    sig["stroke"] = sig["x_h"] - sig["x_s"]
    info.update(t=t[0], x_h=sig["x_h"], x_hd=sig["x_hd"], tracking_error=sig["x_h"] - sig["x_hd"], x_s=sig["x_s"],
                floor_position=sig["x_s"], floor_accel=sig["xddot_s"], load_pressure=sig["load_pressure"],
                spool_position=sig["spool_position"], stroke=sig["stroke"], xdot_h=sig["xdot_h"],
                floor_vel=sig["xdot_s"])
    return sig, info


def _noise_draws(env_seed, cfg):
    """The env's pre-drawn noise chunk, rebuilt from its seed (the third child stream)."""
    rng = np.random.default_rng(np.random.SeedSequence(env_seed).spawn(3)[2])
    return rng.standard_normal((64, len(schema.NOISE_CHANNELS))) * np.array(schema.noise_std(cfg))


def _expected_obs(sim, sig, noise_row):
    vals = []
    for e, r in zip(schema.observations_for(sim.config), sim.table):
        v = sig[e.name] + (0.0 if noise_row is None or e.noise is None else noise_row[e.noise])
        vals.append(v / r["scale"])
    return np.clip(np.nan_to_num(np.array(vals), nan=0.0), -10, 10).astype(np.float32)


@pytest.mark.parametrize("env_id,kw", CASES)
def test_every_entry_is_its_physical_signal(env_id, kw):
    env = gym.make(env_id, **kw)
    sim = env.unwrapped.sim
    noise = None if sim.config.sensor_noise is None else _noise_draws(7, sim.config)
    obs, _ = env.reset(seed=7)
    sig, info = _signals(sim, None, 0.0)
    reset_obs = _expected_obs(sim, sig, None if noise is None else noise[0])
    assert np.array_equal(obs, reset_obs)
    first = sim._info.copy()  # the reset's info rows
    for k, v in info.items():
        row = schema.INFO_ROWS.index(schema.INFO_ALIASES.get(k, k))
        assert first[row, 0] == v, k
    rng = np.random.default_rng(3)
    prev_t = 0.0
    for step in range(1, 40):
        a = rng.uniform(-1, 1, 1).astype(np.float32)
        obs, _, term, trunc, got = env.step(a)
        assert not (term or trunc)
        sig, info = _signals(sim, prev_t, float(a[0]))
        assert np.array_equal(obs, _expected_obs(sim, sig, None if noise is None else noise[step])), step
        for k in ("t", "x_h", "x_hd", "tracking_error", "x_s", "floor_position", "load_pressure", "spool_position",
                  "stroke", "floor_accel"):
            assert got[k] == info[k], (k, step)
        prev_t = got["t"]


@pytest.mark.parametrize("env_id,kw", [CASES[1], CASES[4], CASES[5]])
def test_vector_reset_equals_single_reset(env_id, kw):
    """Autoresets of some envs run the same compiled reset; the others' streams do not move."""
    venv = gym.make_vec(env_id, num_envs=3, episode_duration=0.01, **kw)
    obs, _ = venv.reset(seed=10)
    singles = [gym.make(env_id, episode_duration=0.01, **kw) for _ in range(3)]
    for i, e in enumerate(singles):
        assert np.array_equal(e.reset(seed=10 + i)[0], obs[i])
    rng = np.random.default_rng(0)
    for _ in range(25):
        a = rng.uniform(-1, 1, (3, 1)).astype(np.float32)
        obs, r, te, tr, info = venv.step(a)
        for i, e in enumerate(singles):
            if "_true_params" in info and info["_true_params"][i]:
                o1, _ = e.reset()
                assert np.array_equal(o1, obs[i])
                assert info["seat_accel"][i] == e.unwrapped.sim._info[_shell.R_ACC, 0]
            else:
                o1, r1, _, _, i1 = e.step(a[i])
                assert np.array_equal(o1, obs[i]) and r1 == r[i] and i1["seat_accel"] == info["seat_accel"][i]
