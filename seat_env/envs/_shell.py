"""Compiled per-step bookkeeping of the environment shell: reward, termination, observation, info.

One call per control step for all N envs replaces some forty small numpy operations (they
dominated the step time of the single env). Pure: every input and output is an array argument.
"""

from __future__ import annotations

import math

from numba import njit, prange

from .._jit import serial_and_parallel

__all__ = ["INFO_ROWS", "finish_step", "PARALLEL_MIN_N"]

#: Batches at least this large use the threaded variant of the per-step kernels.
PARALLEL_MIN_N = 256

#: Rows of the info array ``finish_step`` fills (all SI floats).
INFO_ROWS = ("t", "x_h", "x_hd", "tracking_error", "seat_accel", "x_s", "floor_accel", "actuator_force",
             "load_pressure", "spool_position", "stroke", "excitation_freq_hz", "action_applied",
             "cost_tracking", "cost_comfort", "cost_chattering", "cost_effort", "load_flow", "xdot_h",
             "floor_vel")
_R = {name: k for k, name in enumerate(INFO_ROWS)}
R_T, R_XH, R_XHD, R_ERR, R_ACC, R_XS, R_FACC, R_F, R_PL, R_XV, R_STROKE, R_FREQ, R_CMD, \
    R_CT, R_CC, R_CCH, R_CE, R_Q, R_VH, R_VF = range(len(INFO_ROWS))


def _finish_step(truck, state, out, knots0, knots1, dt, t1, freq, action, prev_action, command,
                x_hd, xdot_hd, xddot_hd, a_wk, weights, force_limit, stroke_limit, terminate_on_end_stop,
                steps, n_steps, max_cost, penalty, nonphysical_displacement,
                noise, noise_pos, use_noise, obs_scale, obs_bound, full_state, duration,
                info, obs, reward, terminated, truncated, end_stop, nonphysical):
    """Fill ``info`` (rows ``INFO_ROWS``), ``obs`` (N, n_obs float32), reward and flags.

    ``weights`` = (tracking, comfort, chattering, effort); reward ``exp(-min(cost, max_cost))``,
    ``penalty`` on termination. The state of an env found non-physical is zeroed (it ends).
    """
    n = state.shape[1]
    for i in prange(n):
        bad = False
        if truck:
            for k in range(12):
                if not math.isfinite(state[k, i]):
                    bad = True
            big = 0.0
            for k in range(5):
                big = max(big, abs(state[k, i]))
            x_h = state[4, i]
            xdot_h = state[9, i]
            seat_acc = out[0, i]
            floor_pos = out[1, i]
            floor_vel = out[2, i]
            floor_acc = out[3, i]
            force = out[4, i]
            load_flow = out[5, i]
            p_l = state[10, i]
            x_v = state[11, i]
        else:
            bad = not (math.isfinite(state[0, i]) and math.isfinite(state[1, i]))
            big = abs(state[0, i])
            x_h = state[0, i]
            xdot_h = state[1, i]
            seat_acc = out[0, i]
            floor_pos = knots1[0, i]
            floor_vel = knots1[1, i]
            floor_acc = (knots1[1, i] - knots0[1, i]) / dt
            force = command[i]
            load_flow = 0.0
            p_l = 0.0
            x_v = 0.0
        stroke = x_h - floor_pos
        err = x_h - x_hd[i]
        da = action[i] - prev_action[i]
        ct = weights[0] * (err / 0.01) ** 2
        cc = weights[1] * a_wk[i] ** 2
        cch = weights[2] * da * da
        ce = weights[3] * (force / force_limit) ** 2
        cost = ct + cc + cch + ce
        if not (cost <= max_cost):  # also catches NaN
            cost = max_cost
        r = math.exp(-cost)
        nonphys = bad or big > nonphysical_displacement
        stop = abs(stroke) > stroke_limit
        term = nonphys or (stop and terminate_on_end_stop)
        if term:
            r = penalty
        reward[i] = r
        terminated[i] = term
        truncated[i] = (steps[i] >= n_steps) and not term
        end_stop[i] = stop
        nonphysical[i] = nonphys

        info[R_T, i] = t1[i]
        info[R_XH, i] = x_h
        info[R_XHD, i] = x_hd[i]
        info[R_ERR, i] = err
        info[R_ACC, i] = seat_acc
        info[R_XS, i] = floor_pos
        info[R_FACC, i] = floor_acc
        info[R_F, i] = force
        info[R_PL, i] = p_l
        info[R_XV, i] = x_v
        info[R_STROKE, i] = stroke
        info[R_FREQ, i] = freq[i] if math.isfinite(freq[i]) else 0.0
        info[R_CMD, i] = command[i]
        info[R_CT, i] = ct
        info[R_CC, i] = cc
        info[R_CCH, i] = cch
        info[R_CE, i] = ce
        info[R_Q, i] = load_flow
        info[R_VH, i] = xdot_h
        info[R_VF, i] = floor_vel
        if nonphys:
            for k in range(info.shape[0]):
                if not math.isfinite(info[k, i]):
                    info[k, i] = 0.0
            for k in range(state.shape[0]):
                if not math.isfinite(state[k, i]):
                    state[k, i] = 0.0

        m = (x_h, xdot_h, x_hd[i], xdot_hd[i], xddot_hd[i], floor_pos, floor_vel, floor_acc,
             stroke, p_l, x_v, action[i])
        p = noise_pos[i]
        for k in range(12):
            v = m[k]
            if use_noise:
                v += noise[p, k, i]
            write_obs(obs, i, k, v, obs_scale, obs_bound)
        if use_noise:
            noise_pos[i] = p + 1
        if full_state:
            frac = t1[i] / duration
            if truck:
                extra = (state[0, i], state[1, i], state[2, i], state[3, i], state[5, i], state[6, i],
                         state[7, i], state[8, i], knots1[0, i], knots1[1, i], knots1[2, i], knots1[3, i], frac)
                for k in range(13):
                    write_obs(obs, i, 12 + k, extra[k], obs_scale, obs_bound)
            else:
                write_obs(obs, i, 12, frac, obs_scale, obs_bound)


_finish_serial, _finish_parallel = serial_and_parallel(_finish_step)


def finish_step(*args):
    """Run :func:`_finish_step` (arguments as there), threaded for batches of ``PARALLEL_MIN_N`` or more."""
    kernel = _finish_parallel if args[1].shape[1] >= PARALLEL_MIN_N else _finish_serial
    kernel(*args)


@njit(inline="always", cache=True)
def write_obs(obs, i, k, value, scale, bound):
    v = value / scale[k]
    if v != v:  # NaN -> 0; +-inf clip to the bound
        v = 0.0
    obs[i, k] = min(max(v, -bound), bound)
