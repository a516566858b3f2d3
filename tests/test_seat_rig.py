"""The seat-test rig: physics against independent solutions, the env's contract, the certificate."""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest
from scipy import integrate, signal

import seat_env  # noqa: F401  (registers the rig)
from seat_env.dynamics.rig import (RIG_PARAM_NAMES, RIG_SUBSTEPS, pack_rig, platform_knots, rig_rhs, rig_step,
                                   rig_substep_analysis)
from seat_env.dynamics.truck import truck_rhs
from seat_env.envs.seat_test import RIG_ID, SeatTestEnv, damping_sweep
from seat_env.metrics import seat_value_spectral
from seat_env.params import HydraulicParams, ModelParams, RigParams, pack_truck
from seat_env.road.shaker import platform_acceleration, target_psd

DT = 1e-3


def _reference_rhs(p, plat, u):
    """The rig's equations written out afresh (module docstring of seat_env.dynamics.rig)."""
    m, k1, k2, c1, c2 = p["m_h"], p["k_h1"], p["k_h2"], p["c_h1"], p["c_h2"]

    def rhs(t, y):
        zp, vp, _ = plat(t)
        xh, vh, pl, xv = y
        pl = np.clip(pl, -p["P_relief"], p["P_relief"])
        d, dd = xh - zp, vh - vp
        fh = k1 * d + k2 * d**3 + c1 * dd + c2 * dd * abs(dd)
        fs = p["k_stop"] * (abs(d) - p["stroke_limit"]) * np.sign(d) if abs(d) > p["stroke_limit"] else 0.0
        dp = p["P_s"] - np.sign(xv if xv != 0 else 1.0) * pl
        q = p["gamma"] * xv * np.sign(dp) * math.sqrt(abs(dp))
        dpl = -p["beta"] * pl - p["alpha"] * p["A"] * dd + q
        if abs(pl) >= p["P_relief"] and dpl * pl > 0:  # the ideal relief valve holds the pressure
            dpl = 0.0
        return [vh, (p["A"] * pl - fh - fs) / m, dpl, (u - xv) / p["tau"]]
    return rhs


def test_rig_matches_solve_ivp_through_the_end_stop():
    """RK4 at 1 kHz, 4 substeps, against DOP853 (rtol 1e-11) per control period, on an EM6 record
    with a spool command that drives the seat into its upper end stop."""
    col = pack_rig(ModelParams(), load_mass=75.0)
    p = dict(zip(RIG_PARAM_NAMES, col))
    a = platform_acceleration("EM6", 1.2, 1000.0, seed=3)
    z, v = platform_knots(a, DT)
    n = a.size - 1
    y = np.array([[z[0]], [v[0]], [0.0], [0.0]])
    ref = y[:, 0].copy()
    out = np.empty((7, 1))
    strokes, errs, peaks = [], [], np.zeros(4)
    for k in range(n):
        u = 0.8 * p["x_v_max"] if k < 400 else -0.3 * p["x_v_max"]

        def plat(t, k=k):
            s = t - k * DT
            j = (a[k + 1] - a[k]) / DT
            return z[k] + v[k] * s + a[k] * s * s / 2 + j * s**3 / 6, v[k] + a[k] * s + j * s * s / 2, a[k] + j * s
        sol = integrate.solve_ivp(_reference_rhs(p, plat, u), (k * DT, (k + 1) * DT), ref, method="DOP853",
                                  rtol=1e-11, atol=[1e-12, 1e-11, 1e-2, 1e-14])
        ref = sol.y[:, -1]
        ref[2] = np.clip(ref[2], -p["P_relief"], p["P_relief"])
        rig_step(y, col[:, None], np.array([[z[k]], [v[k]], [a[k]], [a[k + 1]]]), np.array([u]), DT, RIG_SUBSTEPS, out)
        strokes.append(out[4, 0])
        errs.append(np.abs(y[:, 0] - ref))
        peaks = np.maximum(peaks, np.abs(ref))
    assert max(strokes) > p["stroke_limit"] + 1e-3, "the run must reach the end stop"
    rel = np.max(np.array(errs), axis=0) / peaks
    assert np.all(rel < 1e-5), rel


def test_rig_right_hand_side_is_the_truck_seat_subsystem():
    """With the sprung mass level and the floor moving as the platform, the truck's seat,
    pressure and spool derivatives are the rig's (inside the stroke: no end-stop force)."""
    mp = ModelParams()
    rng = np.random.default_rng(0)
    for _ in range(20):
        xs, vs = rng.uniform(-0.05, 0.05), rng.uniform(-0.5, 0.5)
        xh, vh = xs + rng.uniform(-0.09, 0.09), rng.uniform(-0.5, 0.5)
        pl, xv, u = rng.uniform(-8e6, 8e6), rng.uniform(-3e-3, 3e-3), rng.uniform(-3e-3, 3e-3)
        truck = np.zeros((12, 1))
        truck[[2, 4, 7, 9, 10, 11], 0] = xs, xh, vs, vh, pl, xv
        dt = truck_rhs(truck, pack_truck(mp)[:, None], np.zeros((2, 1)), np.zeros((2, 1)), np.array([u]))[:, 0]
        dr = rig_rhs(np.array([[xh], [vh], [pl], [xv]]), pack_rig(mp, load_mass=mp.seat.mass)[:, None],
                     np.array([[xs], [vs], [0.0]]), np.array([u]))[:, 0]
        np.testing.assert_allclose(dr, dt[[4, 9, 10, 11]], rtol=1e-12, atol=1e-9)


def test_rig_substeps_meet_the_trucks_criterion():
    n_sub, stiffest = rig_substep_analysis()
    assert n_sub <= RIG_SUBSTEPS
    assert 1000.0 < abs(stiffest) < 4000.0  # the valve-pressure pole near the relief setting


def test_platform_knots_are_the_exact_integrals_without_drift():
    a = platform_acceleration("EM1", 30.0, 1000.0, seed=5)
    z, v = platform_knots(a, DT)
    # the acceleration is unchanged: the knots' second difference is the record's (FOH exact)
    zz = z[2:] - 2 * z[1:-1] + z[:-2]
    np.testing.assert_allclose(zz / DT**2, (a[:-2] + 4 * a[1:-1] + a[2:]) / 6, atol=1e-6)
    np.testing.assert_allclose(np.diff(v) / DT, (a[:-1] + a[1:]) / 2, atol=1e-9)
    t = np.arange(a.size) * DT
    assert abs(np.polyfit(t, z, 1)[0]) < 1e-9  # no linear drift left
    assert 0.02 < np.max(np.abs(z)) < 0.15  # EM1's few centimetres of travel


def _run(env, action=0.0):
    obs, info = env.reset(seed=7)
    done = False
    while not done:
        obs, r, term, trunc, info = env.step(np.array([action], dtype=np.float32))
        done = term or trunc
    return env, info


def _linear_seat(m, k, c, oil=0.0, beta=0.0):
    """Absolute transmissibility of the linearised seat (k1, c1) with a locked oil column αA²."""
    def h(f):
        s = 2j * np.pi * np.asarray(f)
        den = m * s * s + c * s + k + (oil * s / (s + beta) if oil else 0.0)
        return 1.0 - m * s * s / den
    return h


@pytest.mark.parametrize("case", ["seat_alone_EM1", "locked_EM6"])
def test_env_seat_value_is_the_linear_seats(case):
    """The seat without actuator force (piston area 1e-9 m²) on EM1, and the locked cylinder (spool
    centred: the oil column a spring) on EM6, with the seat law's cubic and quadratic terms off, are
    linear: SEAT from the env matches SEAT of the same record through scipy.signal.lsim of the
    linear seat to 0.5 %, seat_value_spectral of the record's Welch PSD within 3 % and of the class's
    target PSD within 8 % (one 60 s record)."""
    seat = ModelParams().seat.replace(k2=0.0, c2=0.0)
    mp = ModelParams(seat=seat)
    if case == "seat_alone_EM1":
        cls, mp = "EM1", ModelParams(seat=seat, hydraulic=HydraulicParams(piston_area=1e-9))
        h = _linear_seat(75.0, seat.k1, seat.c1)
        sys_ = signal.TransferFunction([seat.c1, seat.k1], [75.0, seat.c1, seat.k1])
    else:
        cls = "EM6"
        hy = mp.hydraulic
        h = _linear_seat(75.0, seat.k1, seat.c1, hy.oil_stiffness, hy.beta)
        # cushion / platform = 1 - m s^2 (s + beta) / (m s^3 + (m beta + c) s^2 + (c beta + k + oil) s + k beta)
        den = [75.0, 75.0 * hy.beta + seat.c1, seat.c1 * hy.beta + seat.k1 + hy.oil_stiffness, seat.k1 * hy.beta]
        num = np.trim_zeros(np.polysub(den, [75.0, 75.0 * hy.beta, 0.0, 0.0]), "f")  # its s³ terms cancel
        sys_ = signal.StateSpace(*signal.tf2ss(num, den))
    env, info = _run(SeatTestEnv(input_class=cls, load="rigid_75", episode_duration=60.0, params=mp))
    seat_env_value = info["episode_metrics"]["seat_value"]
    t = np.arange(env.platform_accel.size) * DT
    _, y, _ = signal.lsim(sys_, env.platform_accel, t)
    from seat_env.metrics import seat_value
    assert seat_env_value == pytest.approx(seat_value(env.platform_accel, y, 1000.0), rel=0.005)
    # the record's own PSD (Welch; a 60 s record's spectrum scatters about the class's) ...
    fw, pw = signal.welch(env.platform_accel, fs=1000.0, nperseg=8192)
    f = np.linspace(0.2, 80.0, 40_000)
    assert seat_env_value == pytest.approx(seat_value_spectral(lambda x: np.interp(x, fw, pw), h, f), rel=0.03)
    # ... and the class's: the same seat within 8 %
    assert seat_env_value == pytest.approx(seat_value_spectral(lambda x: target_psd(cls, x), h, f), rel=0.08)
    assert info["episode_metrics"]["end_stop_hits"] == 0


def test_env_passes_the_checkers():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(RIG_ID, input_class="EM1", episode_duration=2.0)
    check_env(env.unwrapped)
    sb3_check_env(SeatTestEnv(input_class="EM6", load="rigid_60", episode_duration=2.0))


def test_env_runs_the_truck_baselines_unchanged():
    import baselines

    env = SeatTestEnv(input_class="EM1", episode_duration=3.0)
    obs, info = env.reset(seed=1)
    truck_keys = {"model", "dt", "episode_duration", "action_scale", "action_unit", "max_force", "seat_force_law",
                  "m_h_min", "m_h_max", "m_hes", "b_es", "gain_margin", "seat", "bounds", "reference",
                  "observation_names", "observation_units", "observation_scales", "sensor_noise_std",
                  "action_delay", "hydraulic"}  # SeatSimulation.nominal_params on the truck tasks
    assert set(info["nominal_params"]) == truck_keys
    for name in ("passive", "skyhook", "smc", "smc_qft"):
        pol = baselines.make(name, env)
        obs, info = env.reset(seed=1)
        pol.reset(info["nominal_params"])
        for _ in range(200):
            a, _ = pol.predict(obs)
            obs, r, term, trunc, info = env.step(a)
        assert 0.0 < r <= 1.0 and not term
        assert {"platform_accel", "cushion_accel"} <= set(info)
    # the passive inner loop vents the cylinder: far less force than the locked seat's
    assert abs(info["actuator_force"]) < 500.0


def test_env_records_are_seeded_and_metrics_complete():
    env = SeatTestEnv(input_class="EM6", episode_duration=2.0)
    _, info = _run(env)
    m = info["episode_metrics"]
    assert set(m) == {"seat_value", "awk_platform", "awk_seat", "max_stroke", "end_stop_hits"}
    assert m["seat_value"] == pytest.approx(m["awk_seat"] / m["awk_platform"], rel=1e-12)
    first = env.platform_accel.copy()
    env.reset(seed=7)
    np.testing.assert_array_equal(env.platform_accel, first)
    np.testing.assert_array_equal(first, platform_acceleration("EM6", 2.001, 1000.0, seed=7))
    sweep = damping_sweep(10.0)
    assert np.max(np.abs(sweep)) <= 2.0 + 1e-12 and sweep[0] == 0.0


@pytest.mark.parametrize("kwargs, match", [
    (dict(input_class="EM10"), "unknown input_class 'EM10'"),
    (dict(load="rigid_90"), "unknown load 'rigid_90'"),
    (dict(load="body_light"), "not built yet"),
    (dict(load=120.0), "outside the seat model's validity"),
    (dict(load=float("nan")), "load must be finite"),
    (dict(episode_duration=0.5), "episode_duration"),
    (dict(n_substeps=0), "n_substeps"),
    (dict(params="truck"), "params must be"),
    (dict(rig=RigParams(), render_mode="human"), "render_mode"),
])
def test_bad_input_is_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SeatTestEnv(**kwargs)


def test_the_truck_layout_is_the_truck_tasks_observation():
    truck = gym.make("SeatEnv/TruckSeat-v2")
    names = truck.unwrapped.nominal_params()["observation_names"] if hasattr(truck.unwrapped, "nominal_params") \
        else truck.reset(seed=0)[1]["nominal_params"]["observation_names"]
    rig = SeatTestEnv(episode_duration=2.0, observation="truck")
    assert rig.observation_names == names and rig.observation_space.shape == truck.observation_space.shape
    full = SeatTestEnv(episode_duration=2.0)
    assert full.observation_names == [*names, "xddot_h"]
    o_truck, _ = rig.reset(seed=3)
    o_full, _ = full.reset(seed=3)
    np.testing.assert_array_equal(o_truck, o_full[:-1])
    with pytest.raises(ValueError, match="unknown observation 'seat'"):
        SeatTestEnv(observation="seat")


class _Policy:
    """A user policy: a linear map of ``n_obs`` inputs to ``n_act`` outputs, per row of a batch."""

    def __init__(self, n_obs, n_act=1, trained_on=None):
        self.w, self.trained_on = np.zeros((n_act, n_obs)), trained_on

    def reset(self, nominal_params, n_envs=1):
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.atleast_2d(obs) @ self.w.T, None  # a batch of observations, one row per env


def test_a_policy_reads_the_rig_in_the_layout_it_was_trained_in_or_is_refused():
    from train.seat_test import check_fits_rig, run_episode

    assert check_fits_rig("skyhook") == "rig"
    assert check_fits_rig(_Policy(13)) == "rig"
    truck_agent = _Policy(12, trained_on="SeatEnv/TruckSeat-v1")
    assert check_fits_rig(truck_agent) == "truck"
    assert run_episode(truck_agent, {"input_class": "EM6", "episode_duration": 2.0}, 0)["metrics"]["seat_value"] > 0
    assert check_fits_rig("learned:TruckSeat") == "truck"  # a shipped agent: where it trained, from its sidecar
    with pytest.raises(ValueError, match=r"policy .* does not fit the rig: it cannot act on the rig's observation "
                                         r"\(13 entries"):
        check_fits_rig(_Policy(12))  # a truck-sized input that does not say where it was trained
    with pytest.raises(ValueError, match=r"trained on 'SeatEnv/PaperSeat-v2' does not fit the rig: .*seat_only model"):
        check_fits_rig(_Policy(12, trained_on="SeatEnv/PaperSeat-v2"))  # the seat-only model's scales and force
    with pytest.raises(ValueError, match=r"trained on 'SeatEnv/Moon-v0': not a registered env"):
        check_fits_rig(_Policy(12, trained_on="SeatEnv/Moon-v0"))
    with pytest.raises(ValueError, match=r"action of shape \(1, 2\), the rig takes one spool command per env"):
        check_fits_rig(_Policy(13, n_act=2))


def test_bad_actions_and_rig_params_are_refused():
    env = SeatTestEnv(episode_duration=2.0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan]))
    for wrong in (np.zeros(2), np.zeros((1, 1, 1)), np.float64(0.1)):  # the truck envs' shapes: (1,) or (1, 1)
        with pytest.raises(ValueError, match=r"action must have shape \(1,\), got"):
            env.step(wrong)
    with pytest.raises(ValueError, match="end_stop_stiffness"):
        RigParams(end_stop_stiffness=-1.0)
    with pytest.raises(TypeError):
        gym.make(RIG_ID, colour="red")


def test_cli_writes_the_certificate(tmp_path, capsys):
    from train.seat_test import main

    assert main(["--policy", "passive", "--classes", "EM6", "--loads", "rigid_75", "--duration", "3",
                 "--damping-duration", "20", "--out", str(tmp_path)]) == 0
    cert = json.loads((tmp_path / "certificate.json").read_text())
    (row,) = cert["runs"]
    assert len(row["seat_values"]) == 3 and row["seat_within"] == (row["seat_max_deviation"] <= 0.05)
    assert row["seat_mean"] == pytest.approx(np.mean(row["seat_values"]))
    d = cert["damping"]
    assert d["load_mass_kg"] == 75.0 and 0.2 < d["resonance_hz"] < 1.0 and d["peak"] > 1.0
    md = (tmp_path / "certificate.md").read_text()
    assert "EM6" in md and "resonance" in md and "pass" not in md.replace("pass/fail", "").replace("`passive`", "")
    assert (tmp_path / "transmissibility.png").stat().st_size > 1000
    assert "damping sweep" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--policy", "passive", "--classes", "XX1", "--out", str(tmp_path)])


def _actions(t, n):
    """A deterministic spool command per env (rad offsets so that the envs differ)."""
    return (0.3 * np.sin(2 * np.pi * 1.5 * t * 1e-3 + np.arange(n)))[:, None]


def test_vector_env_steps_each_rig_as_the_single_env_across_autoresets():
    from seat_env.envs.seat_test import SeatTestVectorEnv

    n, seeds, steps = 3, [3, 4, 9], 2000  # 1.5 episodes of 1.2 s (1200 periods), an autoreset between
    venv = SeatTestVectorEnv(num_envs=n, input_class="EM1", episode_duration=1.2, observation="truck")
    singles = [SeatTestEnv(input_class="EM1", episode_duration=1.2, observation="truck") for _ in range(n)]
    def same_reset_info(info, i, single_info):  # the single rig's reset info, env i's masked entries
        assert info["_record_seed"][i] and info["record_seed"][i] == single_info["record_seed"]
        assert info["_true_params"][i] and info["true_params"]["seat"]["k1"][i] == single_info["true_params"]["seat"]["k1"]
        assert info["load_mass"][i] == single_info["load_mass"] and info["nominal_params"]["model"][i] == "rig"

    obs, info = venv.reset(seed=seeds)
    assert list(info["record_seed"]) == seeds
    firsts = [env.reset(seed=s) for env, s in zip(singles, seeds)]
    np.testing.assert_array_equal(obs, np.stack([o for o, _ in firsts]))
    for i, (_, single_info) in enumerate(firsts):
        same_reset_info(info, i, single_info)
    ended = np.zeros(n, dtype=bool)
    metrics_seen = 0
    for t in range(steps):
        acts = _actions(t, n)
        obs, rew, term, trunc, info = venv.step(acts)
        for i, env in enumerate(singles):
            if ended[i]:  # the vector env resets env i in this step: the single env's reset()
                o, single_info = env.reset()
                r_, te, tr = 0.0, False, False
                same_reset_info(info, i, single_info)
            else:
                assert not info.get("_record_seed", np.zeros(n, dtype=bool))[i]  # reset info only where reset
                o, r_, te, tr, inf = env.step(acts[i])
                assert info["cushion_accel"][i] == inf["cushion_accel"] and info["_cushion_accel"][i]
                if te or tr:
                    assert info["_episode_metrics"][i]
                    assert info["episode_metrics"]["seat_value"][i] == inf["episode_metrics"]["seat_value"]
                    metrics_seen += 1
            np.testing.assert_array_equal(obs[i], o)
            assert (rew[i], term[i], trunc[i]) == (r_, te, tr)
        ended = term | trunc
    assert metrics_seen == n
    obs, info = venv.reset()  # no seed: every env continues its generator, as each single env does
    for i, env in enumerate(singles):
        o, single_info = env.reset()
        np.testing.assert_array_equal(obs[i], o)
        same_reset_info(info, i, single_info)


def test_vector_env_is_made_by_gymnasium_and_refuses_bad_input():
    from seat_env.envs.seat_test import SeatTestVectorEnv

    venv = gym.make_vec(RIG_ID, num_envs=2, vectorization_mode="vector_entry_point", input_class="EM6",
                        episode_duration=2.0)
    assert isinstance(venv.unwrapped, SeatTestVectorEnv)
    assert venv.observation_space.shape == (2, 13) and venv.action_space.shape == (2, 1)
    obs, _ = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    single = gym.make(RIG_ID, input_class="EM6", episode_duration=2.0, observation="truck").unwrapped
    truck = gym.make_vec(RIG_ID, num_envs=2, vectorization_mode="vector_entry_point", input_class="EM6",
                         episode_duration=2.0, observation="truck").unwrapped
    for name in ("input_class", "load", "load_mass", "observation", "episode_duration", "n_steps", "dt",
                 "observation_names", "observation_units"):  # the rig's configuration, read alike
        assert getattr(truck, name) == getattr(single, name), name
    assert truck.observation == "truck" and venv.unwrapped.observation == "rig"
    with pytest.raises(ValueError, match=r"action must have shape \(2, 1\)"):
        venv.step(np.zeros((3, 1)))
    with pytest.raises(ValueError, match="action must be finite"):
        venv.step(np.array([[0.0], [np.inf]]))
    with pytest.raises(ValueError, match="a list of seeds must have num_envs = 2 entries"):
        venv.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="num_envs must be an int >= 1"):
        SeatTestVectorEnv(num_envs=0)
    with pytest.raises(ValueError, match="unknown input_class 'EM10'"):
        SeatTestVectorEnv(num_envs=2, input_class="EM10")
    with pytest.raises(RuntimeError, match="before reset"):
        SeatTestVectorEnv(num_envs=2, episode_duration=2.0).step(np.zeros((2, 1)))


@pytest.mark.parametrize("copier", ["copy", "deepcopy", "pickle"])
@pytest.mark.parametrize("kind", ["single", "vector"])
def test_copies_step_as_the_original_and_independently(kind, copier):
    import copy
    import pickle

    from seat_env.envs.seat_test import SeatTestVectorEnv

    clone = {"copy": copy.copy, "deepcopy": copy.deepcopy, "pickle": lambda e: pickle.loads(pickle.dumps(e))}[copier]
    n = 1 if kind == "single" else 2
    env = SeatTestEnv(input_class="EM6", episode_duration=1.2) if kind == "single" else \
        SeatTestVectorEnv(num_envs=n, input_class="EM6", episode_duration=1.2)
    env.reset(seed=5)

    def act(t):
        a = _actions(t, n).astype(np.float32)
        return a[0] if kind == "single" else a

    for t in range(300):  # the fused step's compiled entry bound, records part-written
        env.step(act(t))
    other, twin = clone(env), clone(env)
    for t in range(100):  # stepping one copy with other commands touches neither the original nor its twin
        other.step(-act(t))
    for t in range(300, 1250):  # an episode's end included: the vector env's autoreset, the single env's reset
        got, want = env.step(act(t)), twin.step(act(t))
        np.testing.assert_array_equal(got[0], want[0])
        assert [np.asarray(x).tolist() for x in got[1:4]] == [np.asarray(x).tolist() for x in want[1:4]]
        assert json.dumps(got[4], default=str) == json.dumps(want[4], default=str)
        if kind == "single" and (got[2] or got[3]):  # the next record's seed from each one's generator
            np.testing.assert_array_equal(env.reset()[0], twin.reset()[0])
            assert env.record_seed == twin.record_seed


def test_the_rig_reads_actions_as_the_truck_envs_do():
    torch = pytest.importorskip("torch")
    base = SeatTestEnv(input_class="EM6", episode_duration=2.0)
    base.reset(seed=2)
    import copy

    for action in (torch.tensor([0.4], requires_grad=True), [0.4], (0.4,), np.array([0.4], dtype=np.float64)):
        env, twin = copy.deepcopy(base), copy.deepcopy(base)
        value = np.asarray(action.detach() if isinstance(action, torch.Tensor) else action)
        got, want = env.step(action), twin.step(value)  # each as its numpy value
        np.testing.assert_array_equal(got[0], want[0])
        assert got[1:4] == want[1:4] and got[4] == want[4]
    clipped = copy.deepcopy(base).step(np.array([3.0], dtype=np.float32))[4]
    assert clipped["action_clipped"] and clipped["action_applied"] == 1.0
    with pytest.raises(TypeError, match="action"):
        copy.deepcopy(base).step("up")
    with pytest.raises(ValueError, match="finite"):
        copy.deepcopy(base).step(np.array([np.inf], dtype=np.float32))
