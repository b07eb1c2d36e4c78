"""The batched transition of the formation environment: one compiled kernel for every env.

:class:`FormationBatch` holds B independent formations (B = 1 for the scalar env, B =
``num_envs`` for the vector env) as flat arrays and advances them all with one call of the
compiled :func:`step_batch`, which for each formation

1. scales the action to reel-rate commands and a parent thrust (clipping it),
2. turns the commands into the reel actuator's length history: each rate ramps linearly
   over the interval toward its command, with |l''| bounded (so l'' is constant within an
   interval and jumps only at the control instants, which are integration breakpoints),
3. integrates the full nonlinear formation equations (:mod:`tether_gym.physics`) over the
   control interval with the compiled DOP853 stepper, recording the minimum tension,
4. computes the observation, every reward term, the SI mission metrics and the termination
   reason.

The physics is the physics core's, called from here; nothing of the dynamics is repeated.
State layout of each formation: the internal state ``y`` of :mod:`tether_gym.physics.eom`
(parent position/velocity in S_L units, each tether's unit vector and its rate), plus the
reel state (l_i, l_i') in eps*ell and eps*ell*n.  Time is tau = n t.

Random draws happen in Python at reset (:meth:`FormationBatch.reset_member`), each formation
from its own generator in a fixed order, so B formations seeded s, s+1, ... are exactly B
scalar environments seeded s, s+1, ...
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace

import numpy as np
from numba import njit, prange

from tether_gym.physics import eom, halo, statics, units
from tether_gym.physics.integrate import dop853_interval
from tether_gym.physics.laws import SEG_POLY, eval_segments

from .config import RandomizationConfig, ScenarioConfig, _check_value

# ------------------------------------------------------------------------------------------
# Layout of the parameter vector (scalars shared by the batch), nondimensional unless noted
# ------------------------------------------------------------------------------------------
P_DT = 0  # control interval [tau]
P_VMAX = 1  # reel rate at |action| = 1
P_AMAX = 2  # reel acceleration bound
P_FMAX = 3  # parent thrust at |action| = 1, per unit total mass
P_LMIN = 4
P_LMAX = 5
P_PERIOD = 6  # reference period [tau]
P_HAS_PHASE = 7  # 1 for a halo, 0 for the L2 point
P_T_REF0 = 8  # time at which the reference is at phase 0 [tau]
P_HORIZON = 9  # steps per episode
P_TARGET_SPIN = 10  # [n]
P_SPIN_SCALE = 11  # [n] scale of the rate observations
P_TENSION_REF = 12  # nominal tension per unit m_i (obs and reel-power scale)
P_MTOT = 13  # total mass [kg]
P_W_SPIN = 14
P_W_FLOOR = 15
P_SPIN_FLOOR = 16  # [n]
P_W_PLANE = 17
P_PLANE_SCALE = 18  # [deg]
P_W_CONFIG = 19
P_SPACING_SCALE = 20  # [deg]
P_W_HALO = 21
P_HALO_SCALE_KM = 22
P_W_LENGTH = 23
P_LENGTH_SCALE_M = 24
P_W_THRUST = 25
P_W_REEL = 26
P_ALIVE = 27
P_TERM_PENALTY = 28
P_SLACK_N = 29
P_MIN_SEP_M = 30
P_LIMIT_KM = 31
P_RTOL = 32
P_ATOL = 33
P_MAX_STEPS = 34
P_INTERP = 35  # 0 linear, 1 exponential
P_OBS_POS_DEN = 36  # asinh(limit / OBS_POS_SMALL_KM)
P_W_FINAL_LENGTH = 37  # weight of the length error at the horizon (last step only)
N_PARAMS = 38

#: Observation scales of the halo deviation: asinh(d / small) / asinh(max / small).
OBS_POS_SMALL_KM = 1.0
OBS_VEL_SMALL_M_S = 1e-4
OBS_VEL_MAX_M_S = 1.0

# reward terms, in info["reward_<name>"] order
REWARD_TERMS = ("spin", "plane", "config", "halo", "length", "effort", "alive", "termination")
REWARD_KEYS = tuple(f"reward_{t}" for t in REWARD_TERMS)
R_SPIN, R_PLANE, R_CONFIG, R_HALO, R_LENGTH, R_EFFORT, R_ALIVE, R_TERM = range(8)

# scalar metrics (SI), info keys
METRICS = (
    "time_days", "halo_deviation_km", "halo_velocity_deviation_m_s", "min_tension_n",
    "max_phi_deviation_deg", "max_spacing_error_deg", "spin_n", "delta_v_m_s", "thrust_n",
    "min_separation_m", "episode_max_halo_deviation_km", "episode_min_tension_n",
    "episode_max_phi_deviation_deg", "episode_max_spacing_error_deg",
)
(M_TIME, M_HALO_KM, M_HALO_VEL, M_MIN_TENSION, M_PHI, M_SPACING, M_SPIN, M_DV, M_THRUST,
 M_SEP, M_EP_HALO, M_EP_TENSION, M_EP_PHI, M_EP_SPACING) = range(len(METRICS))

# per-tether metrics (SI), info keys, each an array of N
TETHER_METRICS = ("tether_length_m", "tether_rate_m_s", "tension_n", "tether_spin_n",
                  "phi_deviation_deg", "spacing_error_deg", "scheduled_length_m")
(T_LENGTH, T_RATE, T_TENSION, T_SPIN, T_PHI, T_SPACING, T_SCHED) = range(len(TETHER_METRICS))

# termination reasons
TERMINATION_REASONS = ("", "slack_tether", "subsatellite_collision", "halo_deviation",
                       "numerical_failure")
REASON_NONE, REASON_SLACK, REASON_COLLISION, REASON_HALO, REASON_NUMERICAL = range(5)

OBS_PER_TETHER = 10

PARALLEL_MIN_BATCH = 64


def horizon_steps(task) -> int:
    """Control steps of an episode: ``horizon_days / control_interval_days``, rounded (>= 1)."""
    return max(1, int(round(task.horizon_days / task.control_interval_days)))


def observation_size(n_tethers: int) -> int:
    """6 halo deviation + 2 phase + 10 per tether + 1 horizon fraction."""
    return 6 + 2 + OBS_PER_TETHER * n_tethers + 1


#: Bound of the asinh-scaled components (asinh(x) = 50 at x ~ 2.6e21).
ASINH_BOUND = 50.0


def observation_bounds(cfg: ScenarioConfig, lscale_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) float32 bounds that no observation of the scenario can leave.

    The asinh-scaled components are bounded by ASINH_BOUND (unreachable), the trigonometric and
    angle ones by 1, the length ones by (l_max + l_min)/L_i + 1 (the reel keeps l within a
    fraction of l_min of [l_min, l_max]) and the rate ones by 1 (reels never exceed the
    commanded rate; 1.01 for round-off).
    """
    n = cfg.n_tethers
    high = np.empty(observation_size(n))
    high[0:6] = ASINH_BOUND
    high[6:8] = 1.0
    a = cfg.actuators
    for i in range(n):
        base = 8 + OBS_PER_TETHER * i
        length_bound = (a.max_tether_length_m + a.min_tether_length_m) / lscale_m[i] + 1.0
        high[base:base + OBS_PER_TETHER] = (1.0, 1.0, 1.0, 1.0, ASINH_BOUND, ASINH_BOUND,
                                            length_bound, length_bound, 1.01, ASINH_BOUND)
    high[-1] = 1.0
    low = -high
    low[-1] = 0.0
    return low.astype(np.float32), high.astype(np.float32)


# ------------------------------------------------------------------------------------------
# compiled kernel
# ------------------------------------------------------------------------------------------
@njit(cache=True)
def _wrap(a):
    """Angle wrapped to (-pi, pi]."""
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


@njit(cache=True)
def _schedule(wt, wl, interp, t, sched, target):
    """Scheduled lengths at t and the target (the next waypoint's lengths)."""
    k_last = wt.shape[0] - 1
    n = wl.shape[1]
    if t >= wt[k_last]:
        for i in range(n):
            sched[i] = wl[k_last, i]
            target[i] = wl[k_last, i]
        return
    k = 0
    while wt[k + 1] <= t:
        k += 1
    s = (t - wt[k]) / (wt[k + 1] - wt[k])
    for i in range(n):
        a = wl[k, i]
        b = wl[k + 1, i]
        if interp == 1:
            sched[i] = a * math.exp(s * math.log(b / a))  # Eq. 27 between waypoints
        else:
            sched[i] = a + s * (b - a)  # Eq. 26
        target[i] = b


@njit(cache=True)
def _observe(b, y, l, ld, steps, mu, tens, tens_min, dv, thrust_frac, ep, prm, wt, wl, lscale,
             ref_states, ref_acc, obs, metrics, tm):
    """Observation row, scalar metrics and per-tether metrics of formation b."""
    n = l.shape[1]
    yb = y[b]
    dt = prm[P_DT]
    t = steps[b] * dt
    len_m = units.LENGTH_UNIT_M
    vel_m_s = units.VELOCITY_UNIT_M_S
    acc_u = units.ACCELERATION_UNIT_M_S2
    mtot = prm[P_MTOT]
    # reference halo at the same time phase
    ref = np.empty(6)
    halo.hermite_reference_state(ref_states, ref_acc, prm[P_PERIOD], t - prm[P_T_REF0], ref)
    dpos2 = 0.0
    dvel2 = 0.0
    pos_den = prm[P_OBS_POS_DEN]
    vel_den = math.asinh(OBS_VEL_MAX_M_S / OBS_VEL_SMALL_M_S)
    for c in range(3):
        dp_km = (yb[c] - ref[c]) * len_m / 1000.0
        dv_ms = (yb[3 + c] - ref[3 + c]) * vel_m_s
        dpos2 += dp_km * dp_km
        dvel2 += dv_ms * dv_ms
        obs[b, c] = math.asinh(dp_km / OBS_POS_SMALL_KM) / pos_den
        obs[b, 3 + c] = math.asinh(dv_ms / OBS_VEL_SMALL_M_S) / vel_den
    if prm[P_HAS_PHASE] > 0.0:
        ph = 2.0 * math.pi * (t - prm[P_T_REF0]) / prm[P_PERIOD]
        obs[b, 6] = math.sin(ph)
        obs[b, 7] = math.cos(ph)
    else:
        obs[b, 6] = 0.0
        obs[b, 7] = 1.0
    sched = np.empty(n)
    target = np.empty(n)
    _schedule(wt, wl, int(prm[P_INTERP]), t, sched, target)
    theta = np.empty(n)
    spin_scale = prm[P_SPIN_SCALE]
    tref = prm[P_TENSION_REF]
    spin_sum = 0.0
    max_phi = 0.0
    max_sp = 0.0
    min_t = math.inf
    for i in range(n):
        o = 6 + 6 * i
        ux, uy, uz = yb[o], yb[o + 1], yb[o + 2]
        vx, vy, vz = yb[o + 3], yb[o + 4], yb[o + 5]
        sp2 = max(ux * ux + uy * uy, 1e-24)
        sp = math.sqrt(sp2)
        theta[i] = math.atan2(uy, ux)
        phi = math.atan2(sp, uz)
        thd = (ux * vy - uy * vx) / sp2
        phd = -vz / sp
        dphi = phi - 0.5 * math.pi
        base = 8 + OBS_PER_TETHER * i
        obs[b, base] = uy / sp
        obs[b, base + 1] = ux / sp
        obs[b, base + 3] = dphi / (0.5 * math.pi)
        obs[b, base + 4] = math.asinh(thd / spin_scale)
        obs[b, base + 5] = math.asinh(phd / spin_scale)
        obs[b, base + 6] = (l[b, i] - target[i]) / lscale[i]
        obs[b, base + 7] = (l[b, i] - sched[i]) / lscale[i]
        obs[b, base + 8] = ld[b, i] / prm[P_VMAX]
        obs[b, base + 9] = math.asinh(tens[b, i] / tref)
        m_i = mu[b, i] * mtot
        tm[b, T_LENGTH, i] = l[b, i] * len_m
        tm[b, T_RATE, i] = ld[b, i] * vel_m_s
        tm[b, T_TENSION, i] = tens[b, i] * m_i * acc_u
        tm[b, T_SPIN, i] = thd
        tm[b, T_PHI, i] = math.degrees(dphi)
        tm[b, T_SCHED, i] = sched[i] * len_m
        spin_sum += thd
        max_phi = max(max_phi, abs(math.degrees(dphi)))
        min_t = min(min_t, tens_min[b, i] * m_i * acc_u)
    for i in range(n):
        if n > 1:
            sp_err = _wrap(theta[(i + 1) % n] - theta[i] - 2.0 * math.pi / n)
        else:
            sp_err = 0.0
        obs[b, 8 + OBS_PER_TETHER * i + 2] = sp_err / math.pi
        tm[b, T_SPACING, i] = math.degrees(sp_err)
        max_sp = max(max_sp, abs(math.degrees(sp_err)))
    # closest pair of subsatellites
    sep = math.inf
    for i in range(n):
        for j in range(i + 1, n):
            d2 = 0.0
            for c in range(3):
                d = l[b, i] * yb[6 + 6 * i + c] - l[b, j] * yb[6 + 6 * j + c]
                d2 += d * d
            sep = min(sep, math.sqrt(d2) * len_m)
    obs[b, obs.shape[1] - 1] = 1.0 - steps[b] / prm[P_HORIZON]
    halo_km = math.sqrt(dpos2)
    metrics[b, M_TIME] = t / units.TAU_PER_DAY
    metrics[b, M_HALO_KM] = halo_km
    metrics[b, M_HALO_VEL] = math.sqrt(dvel2)
    metrics[b, M_MIN_TENSION] = min_t
    metrics[b, M_PHI] = max_phi
    metrics[b, M_SPACING] = max_sp
    metrics[b, M_SPIN] = spin_sum / n
    metrics[b, M_DV] = dv[b] * vel_m_s
    metrics[b, M_THRUST] = thrust_frac * prm[P_FMAX] * mtot * acc_u
    metrics[b, M_SEP] = sep
    ep[b, 0] = max(ep[b, 0], halo_km)
    ep[b, 1] = min(ep[b, 1], min_t)
    ep[b, 2] = max(ep[b, 2], max_phi)
    ep[b, 3] = max(ep[b, 3], max_sp)
    metrics[b, M_EP_HALO] = ep[b, 0]
    metrics[b, M_EP_TENSION] = ep[b, 1]
    metrics[b, M_EP_PHI] = ep[b, 2]
    metrics[b, M_EP_SPACING] = ep[b, 3]


@njit(cache=True)
def _reward(b, l, ld, tens, prm, metrics, tm, thrust_frac, reason, terms, wl, at_end):
    """Reward terms of formation b from its fresh metrics (see the env's docstring)."""
    n = l.shape[1]
    target = prm[P_TARGET_SPIN]
    floor = prm[P_SPIN_FLOOR]
    spin_min = math.inf
    plane = 0.0
    config = 0.0
    length = 0.0
    reel = 0.0
    for i in range(n):
        spin_min = min(spin_min, tm[b, T_SPIN, i])
        plane += min(1.0, (tm[b, T_PHI, i] / prm[P_PLANE_SCALE]) ** 2)
        if n > 1:
            config += min(1.0, (tm[b, T_SPACING, i] / prm[P_SPACING_SCALE]) ** 2)
        err_m = abs(tm[b, T_LENGTH, i] - tm[b, T_SCHED, i])
        length += min(1.0, err_m / prm[P_LENGTH_SCALE_M])
        reel += min(1.0, abs(tens[b, i] * ld[b, i]) / (prm[P_TENSION_REF] * prm[P_VMAX]))
    spin = 0.0
    if target > 0.0:
        spin -= prm[P_W_SPIN] * min(1.0, max(0.0, (target - metrics[b, M_SPIN]) / target))
    spin -= prm[P_W_FLOOR] * min(1.0, max(0.0, (2.0 * floor - spin_min) / floor))
    d = metrics[b, M_HALO_KM]
    terms[b, R_SPIN] = spin
    terms[b, R_PLANE] = -prm[P_W_PLANE] * plane / n
    terms[b, R_CONFIG] = -prm[P_W_CONFIG] * config / n
    terms[b, R_HALO] = -prm[P_W_HALO] * d / (d + prm[P_HALO_SCALE_KM])
    terms[b, R_LENGTH] = -prm[P_W_LENGTH] * length / n
    if at_end and reason == REASON_NONE:
        # the step that reaches the horizon also pays for the distance to the final targets
        final = 0.0
        k_last = wl.shape[0] - 1
        for i in range(n):
            err_m = abs(l[b, i] - wl[k_last, i]) * units.LENGTH_UNIT_M
            final += min(1.0, err_m / prm[P_LENGTH_SCALE_M])
        terms[b, R_LENGTH] -= prm[P_W_FINAL_LENGTH] * final / n
    terms[b, R_EFFORT] = -prm[P_W_THRUST] * thrust_frac - prm[P_W_REEL] * reel / n
    if reason == REASON_NONE:
        terms[b, R_ALIVE] = prm[P_ALIVE]
        terms[b, R_TERM] = 0.0
    else:
        terms[b, R_ALIVE] = 0.0
        terms[b, R_TERM] = -prm[P_TERM_PENALTY]


@njit(cache=True)
def _step_member(b, actions, y, l, ld, steps, hs, mu, dv, tens, tens_min, ep, prm, model, wt, wl,
                 lscale, ref_states, ref_acc, obs, terms, metrics, tm, reason):
    n = l.shape[1]
    dim = y.shape[1]
    dt = prm[P_DT]
    vmax = prm[P_VMAX]
    amax = prm[P_AMAX]
    lmin = prm[P_LMIN]
    lmax = prm[P_LMAX]
    t0 = steps[b] * dt
    t1 = t0 + dt
    a = actions[b]
    # 1. reel commands, clipped to the rate limit and to what keeps the length in range: the
    #    end-of-interval length, and a discrete braking curve (from the end of this interval
    #    the reel can still stop, one interval late, at the bounded deceleration:
    #    s^2/(2a) + 1.5 s dt <= distance left, s the speed toward the limit)
    seg = np.zeros((n, 5))
    for i in range(n):
        c = min(1.0, max(-1.0, a[i])) * vmax
        li = l[b, i]
        ldi = ld[b, i]
        room_in = max(li - lmin + 0.5 * ldi * dt, 0.0)
        room_out = max(lmax - li - 0.5 * ldi * dt, 0.0)
        s_in = amax * (math.sqrt(2.25 * dt * dt + 2.0 * room_in / amax) - 1.5 * dt)
        s_out = amax * (math.sqrt(2.25 * dt * dt + 2.0 * room_out / amax) - 1.5 * dt)
        lo = max(-s_in, 2.0 * (lmin - li) / dt - ldi)
        hi = min(s_out, 2.0 * (lmax - li) / dt - ldi)
        c = max(min(c, hi), lo)
        # 2. reel actuator: the rate ramps linearly over the interval toward the command,
        #    |l''| <= amax (one smooth polynomial piece per interval: l'' is constant)
        acc = min(amax, max(-amax, (c - ldi) / dt))
        seg[i, 0] = SEG_POLY
        seg[i, 1] = t0
        seg[i, 2] = li
        seg[i, 3] = ldi
        seg[i, 4] = acc
    # parent thrust: the action's last three components, clipped to the unit ball
    fp = np.empty(3)
    nrm = 0.0
    for k in range(3):
        fp[k] = min(1.0, max(-1.0, a[n + k]))
        nrm += fp[k] * fp[k]
    nrm = math.sqrt(nrm)
    scale = prm[P_FMAX] * (1.0 / nrm if nrm > 1.0 else 1.0)
    thrust_frac = min(nrm, 1.0)
    for k in range(3):
        fp[k] *= scale
    # 3. integrate the interval
    y_save = y[b].copy()
    fsub = np.zeros((n, 3))
    tend = np.empty(n)
    tmin_step = np.empty(n)
    h, _, _, status = dop853_interval(y[b], t0, t1, seg, mu[b], fp, fsub, model, prm[P_RTOL],
                                      prm[P_ATOL], hs[b], int(prm[P_MAX_STEPS]), True,
                                      tmin_step, tend)
    if status == 0:
        hs[b] = h
        for i in range(n):
            tens_min[b, i] = tmin_step[i]
    if status == 0:
        l1 = np.empty(n)
        ld1 = np.empty(n)
        ldd1 = np.empty(n)
        eval_segments(seg, t1, l1, ld1, ldd1)
        for i in range(n):
            if not (l1[i] > 0.0 and math.isfinite(tend[i])):
                status = eom.STATUS_NONFINITE
        for k in range(dim):
            if not math.isfinite(y[b, k]):
                status = eom.STATUS_NONFINITE
    if status != 0:
        # the state is undefined: restore the last good one and report the failure
        for k in range(dim):
            y[b, k] = y_save[k]
        for i in range(n):
            tens_min[b, i] = tens[b, i]
        hs[b] = -1.0
        _observe(b, y, l, ld, steps, mu, tens, tens_min, dv, 0.0, ep, prm, wt, wl, lscale,
                 ref_states, ref_acc, obs, metrics, tm)
        reason[b] = REASON_NUMERICAL
        _reward(b, l, ld, tens, prm, metrics, tm, 0.0, REASON_NUMERICAL, terms, wl, False)
        return
    for i in range(n):
        l[b, i] = l1[i]
        ld[b, i] = ld1[i]
        tens[b, i] = tend[i]
    steps[b] += 1
    mu_p = 1.0
    for i in range(n):
        mu_p -= mu[b, i]
    dv[b] += thrust_frac * prm[P_FMAX] / mu_p * dt  # parent Delta-v: |F|/m_P dt
    _observe(b, y, l, ld, steps, mu, tens, tens_min, dv, thrust_frac, ep, prm, wt, wl, lscale,
             ref_states, ref_acc, obs, metrics, tm)
    r = REASON_NONE
    if metrics[b, M_MIN_TENSION] <= prm[P_SLACK_N]:
        r = REASON_SLACK
    elif metrics[b, M_SEP] < prm[P_MIN_SEP_M]:
        r = REASON_COLLISION
    elif metrics[b, M_HALO_KM] > prm[P_LIMIT_KM]:
        r = REASON_HALO
    else:
        for k in range(obs.shape[1]):
            if not math.isfinite(obs[b, k]):
                r = REASON_NUMERICAL
    reason[b] = r
    _reward(b, l, ld, tens, prm, metrics, tm, thrust_frac, r, terms, wl,
            steps[b] >= prm[P_HORIZON])


@njit(cache=True)
def step_batch_serial(active, actions, y, l, ld, steps, hs, mu, dv, tens, tens_min, ep, prm,
                      model, wt, wl, lscale, ref_states, ref_acc, obs, terms, metrics, tm, reason):
    """:func:`step_batch` on the calling thread."""
    for b in range(y.shape[0]):
        if active[b]:
            _step_member(b, actions, y, l, ld, steps, hs, mu, dv, tens, tens_min, ep, prm, model,
                         wt, wl, lscale, ref_states, ref_acc, obs, terms, metrics, tm, reason)


@njit(cache=True, parallel=True)
def step_batch(active, actions, y, l, ld, steps, hs, mu, dv, tens, tens_min, ep, prm, model,
               wt, wl, lscale, ref_states, ref_acc, obs, terms, metrics, tm, reason):
    """One control interval for every active formation b (threads over formations).

    Inputs/outputs (B leading): actions (B, N+3) in [-1, 1] (clipped here); state y (B, 6+6N),
    l, ld (B, N), steps (B,), hs (B,), mu (B, N), dv (B,), tens, tens_min (B, N), ep (B, 4);
    outputs obs (B, O) float32, terms (B, 8), metrics (B, M), tm (B, 7, N), reason (B,).
    """
    for b in prange(y.shape[0]):
        if active[b]:
            _step_member(b, actions, y, l, ld, steps, hs, mu, dv, tens, tens_min, ep, prm, model,
                         wt, wl, lscale, ref_states, ref_acc, obs, terms, metrics, tm, reason)


@njit(cache=True)
def _tensions_now(y, l, ld, mu, model, tens):
    """Tensions of one formation at rest reels-wise (l'' = 0) and no thrust; returns status."""
    n = l.shape[0]
    dy = np.empty(y.shape[0])
    return eom.formation_rhs(y, l, ld, np.zeros(n), mu, np.zeros(3), np.zeros((n, 3)), model,
                             dy, tens)


@njit(cache=True)
def observe_member(b, y, l, ld, steps, mu, tens, tens_min, dv, ep, prm, wt, wl, lscale,
                   ref_states, ref_acc, obs, metrics, tm):
    """Observation and metrics of formation b right after a reset."""
    _observe(b, y, l, ld, steps, mu, tens, tens_min, dv, 0.0, ep, prm, wt, wl, lscale,
             ref_states, ref_acc, obs, metrics, tm)


# ------------------------------------------------------------------------------------------
# Python side
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Reference:
    """The parent's reference: samples of a periodic halo, or the fixed L2 equilibrium."""

    states: np.ndarray  # (K+1, 6)
    accelerations: np.ndarray  # (K+1, 3)
    period: float  # [tau]
    has_phase: bool
    label: str

    def track_km(self, n_points: int = 256) -> np.ndarray:
        """(M, 3) positions [km] for plots."""
        idx = np.linspace(0, self.states.shape[0] - 1, min(n_points, self.states.shape[0]))
        return self.states[idx.astype(int), :3] * units.LENGTH_UNIT_M / 1000.0


def build_reference(cfg: ScenarioConfig, lengths_nd: np.ndarray, mass_ratios: np.ndarray
                    ) -> Reference:
    """The reference of ``cfg.orbit`` (a corrected halo, or the collinear equilibrium)."""
    o = cfg.orbit
    if o.reference == "l2_point":
        x_e = statics.equilibrium(lengths_nd, mass_ratios, "corrected")
        s = np.zeros((2, 6))
        s[:, 0] = x_e
        return Reference(s, np.zeros((2, 3)), 1.0, False, f"L2 equilibrium x_e = {x_e:.3e}")
    if o.reference == "family":
        orbit = halo.halo_orbit(o.az_km, o.family)
        label = f"{o.family} halo A_z = {o.az_km:g} km"
    else:
        orbit = halo.paper_orbit(o.reference)
        label = o.reference
    ref = halo.reference_halo(orbit)
    return Reference(np.ascontiguousarray(ref.states), np.ascontiguousarray(ref.accelerations),
                     float(ref.period), True, label)


class FormationBatch:
    """B formations of one scenario, advanced together by the compiled kernel.

    Args:
        cfg: the validated scenario.
        num: B >= 1.
        parallel: threads over formations (None: when B >= 64).  Results do not depend on it.
    """

    def __init__(self, cfg: ScenarioConfig, num: int, parallel: bool | None = None):
        if int(num) != num or num < 1:
            raise ValueError(f"num must be an integer >= 1, got {num!r}")
        self.cfg = cfg
        self.num = int(num)
        self.parallel = self.num >= PARALLEL_MIN_BATCH if parallel is None else bool(parallel)
        n = cfg.n_tethers
        self.n_tethers = n
        f, task, act, rw, term, ph = (cfg.formation, cfg.task, cfg.actuators, cfg.reward,
                                      cfg.termination, cfg.physics)
        self.model = eom._equation_model(ph.equations)
        masses = np.asarray(f.sub_masses_kg, dtype=np.float64)
        self.total_mass_kg = f.parent_mass_kg + float(masses.sum())
        self.nominal_mass_ratios = masses / self.total_mass_kg
        self.l0 = units.m_to_nd(np.asarray(f.tether_length_m, dtype=np.float64))
        self.reference = build_reference(cfg, self.l0, self.nominal_mass_ratios)
        dt = units.days_to_tau(task.control_interval_days)
        self.dt = dt
        self.horizon_steps = horizon_steps(task)
        # schedule
        self.wt = units.days_to_tau(np.array([t for t, _ in task.length_schedule]))
        self.wl = units.m_to_nd(np.array([ls for _, ls in task.length_schedule], dtype=float))
        jumps = np.abs(np.diff(self.wl, axis=0)).max(axis=0) if len(self.wl) > 1 else 0.0
        self.lscale = np.maximum(jumps, 0.1 * self.wl.max(axis=0))
        spin0 = f.spin_n
        spin_hi = max(abs(spin0), task.target_spin_n)
        if cfg.randomization.spin_range_n is not None:
            spin_hi = max(spin_hi, *map(abs, cfg.randomization.spin_range_n))
        l_ref = float(max(self.l0.max(), self.wl.max()))
        prm = np.zeros(N_PARAMS)
        prm[P_DT] = dt
        prm[P_VMAX] = units.m_s_to_nd(act.max_reel_rate_m_s)
        prm[P_AMAX] = units.m_s2_to_nd(act.max_reel_accel_m_s2)
        prm[P_FMAX] = units.force_n_to_nd(act.max_thrust_n, self.total_mass_kg)
        prm[P_LMIN] = units.m_to_nd(act.min_tether_length_m)
        prm[P_LMAX] = units.m_to_nd(act.max_tether_length_m)
        prm[P_PERIOD] = self.reference.period
        prm[P_HAS_PHASE] = 1.0 if self.reference.has_phase else 0.0
        prm[P_T_REF0] = -cfg.orbit.start_phase * self.reference.period
        prm[P_HORIZON] = self.horizon_steps
        prm[P_TARGET_SPIN] = task.target_spin_n
        prm[P_SPIN_SCALE] = max(spin_hi, 1.0)
        # nominal tension per unit m_i of a tether along x: l ((theta'+1)^2 + 8) (U_xx = 9 at L2)
        prm[P_TENSION_REF] = l_ref * ((spin_hi + 1.0) ** 2 + 8.0)
        prm[P_MTOT] = self.total_mass_kg
        prm[P_W_SPIN] = rw.spin_weight
        prm[P_W_FLOOR] = rw.spin_floor_weight
        prm[P_SPIN_FLOOR] = rw.spin_floor_n
        prm[P_W_PLANE] = rw.plane_weight
        prm[P_PLANE_SCALE] = rw.plane_scale_deg
        prm[P_W_CONFIG] = rw.config_weight
        prm[P_SPACING_SCALE] = rw.spacing_scale_deg
        prm[P_W_HALO] = rw.halo_weight
        prm[P_HALO_SCALE_KM] = rw.halo_scale_km
        prm[P_W_LENGTH] = rw.length_weight
        prm[P_W_FINAL_LENGTH] = rw.final_length_weight
        prm[P_LENGTH_SCALE_M] = rw.length_scale_m
        prm[P_W_THRUST] = rw.thrust_weight
        prm[P_W_REEL] = rw.reel_power_weight
        prm[P_ALIVE] = rw.alive_reward
        prm[P_TERM_PENALTY] = rw.termination_penalty
        prm[P_SLACK_N] = term.slack_tension_n
        prm[P_MIN_SEP_M] = term.min_separation_m
        prm[P_LIMIT_KM] = term.max_halo_deviation_km
        prm[P_RTOL] = ph.rtol
        prm[P_ATOL] = ph.atol
        prm[P_MAX_STEPS] = ph.max_steps_per_interval
        prm[P_INTERP] = 1.0 if task.interpolation == "exponential" else 0.0
        prm[P_OBS_POS_DEN] = max(1.0, math.asinh(term.max_halo_deviation_km / OBS_POS_SMALL_KM))
        prm.setflags(write=False)
        self.obs_low, self.obs_high = observation_bounds(cfg, units.nd_to_m(self.lscale))
        self.prm = prm
        B = self.num
        self.obs_size = observation_size(n)
        self.y = np.zeros((B, 6 + 6 * n))
        self.l = np.tile(self.l0, (B, 1))
        self.ld = np.zeros((B, n))
        self.steps = np.zeros(B, dtype=np.int64)
        self.hs = -np.ones(B)
        self.mu = np.tile(self.nominal_mass_ratios, (B, 1))
        self.dv = np.zeros(B)
        self.tens = np.zeros((B, n))
        self.tens_min = np.zeros((B, n))
        self.ep = np.zeros((B, 4))
        self.obs = np.zeros((B, self.obs_size), dtype=np.float32)
        self.terms = np.zeros((B, len(REWARD_TERMS)))
        self.metrics = np.zeros((B, len(METRICS)))
        self.tm = np.zeros((B, len(TETHER_METRICS), n))
        self.reason = np.zeros(B, dtype=np.int64)
        self._active = np.ones(B, dtype=np.bool_)
        self._kernel = step_batch if self.parallel else step_batch_serial

    # -- reset ---------------------------------------------------------------------------
    def randomization_for(self, options: Mapping | None) -> RandomizationConfig:
        """The scenario's randomisation with one episode's ``options`` applied (validated)."""
        base = self.cfg.randomization
        if not options:
            return base
        if not isinstance(options, Mapping):
            raise ValueError(f"options must be a dict of randomization keys, got {options!r}")
        values = {}
        meta = {fl.name: fl.metadata for fl in fields(RandomizationConfig)}
        for key, value in options.items():
            if key not in meta:
                raise ValueError(f"unknown reset option {key!r}; allowed: {', '.join(meta)}")
            if meta[key]["kind"] == "range" and isinstance(value, int | float) \
                    and not isinstance(value, bool):
                value = (value, value)  # a single number fixes the value for this episode
            values[key] = _check_value(f"options[{key!r}]", value, meta[key])
        return replace(base, **values)

    def reset_member(self, b: int, rng: np.random.Generator, options: Mapping | None = None):
        """Draw formation b's initial state from ``rng`` (fixed draw order) and observe it."""
        cfg = self.cfg
        f = cfg.formation
        n = self.n_tethers
        rz = self.randomization_for(options)
        # draws, always all of them and in this order (so the stream does not depend on them)
        u_pos = rng.uniform(-1.0, 1.0, 3)
        u_vel = rng.uniform(-1.0, 1.0, 3)
        u_th = rng.uniform(-1.0, 1.0, n)
        u_ph = rng.uniform(-1.0, 1.0, n)
        u_thd = rng.uniform(-1.0, 1.0, n)
        u_phd = rng.uniform(-1.0, 1.0, n)
        u_spin = rng.uniform(0.0, 1.0)
        u_mu = rng.uniform(0.0, 1.0)
        spin = f.spin_n
        if rz.spin_range_n is not None:
            lo, hi = rz.spin_range_n
            spin = lo + (hi - lo) * u_spin
        mu = self.nominal_mass_ratios.copy()
        if rz.mass_ratio_range is not None:
            lo, hi = rz.mass_ratio_range
            mu[:] = lo + (hi - lo) * u_mu
            if mu.sum() >= 1.0:
                raise ValueError(f"randomization.mass_ratio_range = {rz.mass_ratio_range} gives "
                                 f"sum(mu_i) = {mu.sum():.3f} >= 1 for N = {n}: allowed "
                                 f"mu_i < 1/N = {1.0 / n:.4f} (the parent must keep some mass)")
        theta0 = (np.radians(f.theta_deg) if f.theta_deg is not None
                  else 2.0 * np.pi * np.arange(n) / n)
        theta = theta0 + np.radians(rz.theta_noise_deg) * u_th
        phi = np.clip(np.radians(f.phi_deg) + np.radians(rz.phi_noise_deg) * u_ph,
                      np.radians(1.0), np.radians(179.0))
        theta_dot = spin + rz.theta_rate_noise_n * u_thd
        phi_dot = np.asarray(f.phi_rate_n) + rz.phi_rate_noise_n * u_phd
        l = self.l0.copy()
        ld = np.zeros(n)
        u, ud = eom.unit_vectors(theta, phi, theta_dot, phi_dot)
        # the formation's centre of mass starts on the reference (plus the injection error)
        ref = np.empty(6)
        halo.hermite_reference_state(self.reference.states, self.reference.accelerations,
                                     self.reference.period, -self.prm[P_T_REF0], ref)
        com_pos = (mu[:, None] * l[:, None] * u).sum(axis=0)
        com_vel = (mu[:, None] * (l[:, None] * ud + ld[:, None] * u)).sum(axis=0)
        parent = ref.copy()
        parent[:3] += units.km_to_nd(rz.injection_position_km * u_pos) - com_pos
        parent[3:] += units.m_s_to_nd(rz.injection_velocity_m_s * u_vel) - com_vel
        y = np.concatenate([parent, np.concatenate([u, ud], axis=1).ravel()])
        tens = np.empty(n)
        status = _tensions_now(y, l, ld, mu, self.model, tens)
        if status != 0 or not np.all(np.isfinite(tens)):
            raise FloatingPointError(f"the initial state of the scenario is not finite "
                                     f"(status {status}); check the formation settings")
        self.y[b] = y
        self.l[b] = l
        self.ld[b] = ld
        self.steps[b] = 0
        self.hs[b] = -1.0
        self.mu[b] = mu
        self.dv[b] = 0.0
        self.tens[b] = tens
        self.tens_min[b] = tens
        self.ep[b] = (0.0, math.inf, 0.0, 0.0)
        self.terms[b] = 0.0
        self.reason[b] = REASON_NONE
        observe_member(b, self.y, self.l, self.ld, self.steps, self.mu, self.tens, self.tens_min,
                       self.dv, self.ep, self.prm, self.wt, self.wl, self.lscale,
                       self.reference.states, self.reference.accelerations, self.obs,
                       self.metrics, self.tm)

    # -- step ----------------------------------------------------------------------------
    def step(self, actions: np.ndarray, active: np.ndarray | None = None) -> None:
        """Advance the active formations one control interval (actions (B, N+3) float64)."""
        self._kernel(self._active if active is None else active, actions, self.y, self.l,
                     self.ld, self.steps, self.hs, self.mu, self.dv, self.tens, self.tens_min,
                     self.ep, self.prm, self.model, self.wt, self.wl, self.lscale,
                     self.reference.states, self.reference.accelerations, self.obs, self.terms,
                     self.metrics, self.tm, self.reason)

    @property
    def truncated(self) -> np.ndarray:
        return self.steps >= self.horizon_steps

    def info(self, b: int) -> dict:
        """The info dict of formation b (SI metrics, reward terms, termination reason)."""
        info = dict(zip(REWARD_KEYS, self.terms[b].tolist(), strict=True))
        info.update(zip(METRICS, self.metrics[b].tolist(), strict=True))
        info.update(zip(TETHER_METRICS, self.tm[b].copy(), strict=True))
        info["termination_reason"] = TERMINATION_REASONS[self.reason[b]]
        return info

    def thrust_action(self, force_n) -> np.ndarray:
        """Action components for a parent thrust [N] (3,) in the rotating frame."""
        return np.asarray(force_n, dtype=float) / self.cfg.actuators.max_thrust_n

    def reel_action(self, rate_m_s) -> np.ndarray:
        """Action components for reel rates [m/s] (N,)."""
        return np.asarray(rate_m_s, dtype=float) / self.cfg.actuators.max_reel_rate_m_s
