"""The batched transition of the formation environment: one compiled kernel for every env.

:class:`FormationBatch` holds B independent formations (B = 1 for the scalar env, B =
``num_envs`` for the vector env) as named arrays (:class:`BatchState`, :class:`BatchOutput`)
and advances them all with one call of the compiled :func:`step_batch`, which for each
formation

1. scales the action to reel-rate commands and a parent thrust (clipping it),
2. turns the commands into the reel actuator's length history: each rate ramps linearly
   over the interval toward its command, with l'' bounded by ``max_reel_accel_m_s2``
   outward (l'' > 0, which unloads a tether) and ``max_reel_inward_accel_m_s2`` inward
   (l'' constant within an interval, so the control instants are integration breakpoints),
3. integrates the full nonlinear formation equations (:mod:`tether_gym.physics`) over the
   control interval with the compiled DOP853 stepper, recording the minimum tension and the
   extremes of the geometry (out-of-plane angle, spacing, separation) over every integrator
   step; with the tension governor on, an interval whose tension falls below the margin is
   flown again with less outward acceleration (:func:`_step_member`),
4. computes the observation (:mod:`.observation`), every reward term, the SI mission
   metrics, the success criterion and the termination reason.

The physics is the physics core's, called from here; nothing of the dynamics is repeated.
State layout of each formation: the internal state ``y`` of :mod:`tether_gym.physics.eom`
(parent position/velocity in S_L units, each tether's unit vector and its rate), plus the
reel state (l_i, l_i') in eps*ell and eps*ell*n.  Time is tau = n t.

Every number the batch derives from the scenario (the kernel's :class:`Params` and
:class:`TaskArrays`, the reference, the observation's scales and bounds, the masses, ...) is an
:class:`EnvParams`, the value of the pure (cached) function :func:`env_params` of the config,
as gymnax's ``EnvParams``: the policies read it too, without building a batch.

Random draws happen in Python at reset (:meth:`FormationBatch.reset_member`), each formation
from its own generator in a fixed order, so B formations seeded s, s+1, ... are exactly B
scalar environments seeded s, s+1, ...
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, is_dataclass
from typing import NamedTuple

import numba
import numpy as np
from numba import njit, prange

from tether_gym.physics import eom, halo, srp, statics, stationkeeping, units
from tether_gym.physics.integrate import dop853_interval, init_geometry
from tether_gym.physics.laws import SEG_POLY, eval_segments, waypoint_lengths

from . import goal as goal_mod
from . import observation as ob
from .config import RandomizationConfig, ScenarioConfig, with_options


# ------------------------------------------------------------------------------------------
# named data of the kernel
# ------------------------------------------------------------------------------------------
class Params(NamedTuple):
    """Scalars shared by the batch, nondimensional (Hill units) unless the name says."""

    dt: float  # control interval [tau]
    horizon: int  # steps per episode
    interp: int  # schedule between waypoints: 0 linear (Eq. 26), 1 exponential (Eq. 27)
    vmax: float  # reel rate at |action| = 1
    accel_out: float  # bound on l'' > 0
    accel_in: float  # bound on -l'' > 0
    fmax: float  # parent thrust at |action| = 1, per unit total mass
    lmin: float
    lmax: float
    governor: bool
    governor_min_tension_newton: float
    governor_max_ratio: float  # longest/shortest tether the governor allows (0: no limit)
    governor_reel_in_pace: float  # reel-in speed-up / tension-safe acceleration (0: off)
    governor_payout_pace: float  # payout slow-down toward a target ahead / the same (0: off)
    reel_target: bool  # reel actions are target lengths (actuators.reel_command: target, schedule)
    target_schedule: bool  # the target is relative to the schedule (reel_command: schedule)
    target_log_span: float  # with target_schedule: log(reel_target_span)
    target_lo: float  # the length action -1 asks for
    target_hi: float  # the length action +1 asks for
    target_time: float  # the reel's time constant toward its target [tau]
    target_log: bool  # the action maps onto log(length) (actuators.reel_target_scale: log)
    thrust_line: bool  # thrust fired along the tether line (actuators.thrust_frame)
    thrust_hold: bool  # the env's station-keeping loop flies the thrust (thrust_command hold)
    residual_share: float  # with thrust_hold: the action's thrust at |action| = 1, / fmax
    pump: bool  # the env pumps the spin and damps the spacing (actuators.spin_pump)
    pump_command: bool  # the modulation's depth is the action's last component (spin_pump_command)
    pump_depth: float  # relative modulation at a full spin shortfall
    pump_spacing_gain: float  # [1/tau] damping rate of the pair's spacing
    pump_tension_share: float  # share of the worst-orientation tension l'' > 0 may take
    pump_fade_end: float  # [tau] the modulation is zero from this time on
    pump_fade_window: float  # [tau] ... and fades out linearly over this long before it
    spacing_gain: float  # [1/tau] the shield's damping rate of a pair's spacing (0: off)
    srp_on: bool  # solar radiation pressure (BatchState.srp) applied
    period: float  # reference period [tau]
    has_phase: bool  # a halo (True) or the L2 point
    t_ref0: float  # time at which the reference is at phase 0 [tau]
    target_spin_nmean: float
    total_mass_kg: float
    # reward
    success_bonus: float
    quality_budget: float
    potential_budget: float
    final_length_budget: float
    waypoint_budget: float
    termination_penalty: float
    w_spin: float
    w_floor: float
    spin_floor_nmean: float
    w_plane: float
    plane_scale_deg: float
    w_config: float
    spacing_scale_deg: float
    w_halo: float
    halo_scale_km: float
    mode_scale_km: float
    w_length: float
    length_scale_m: float
    w_thrust: float
    w_reel: float
    w_limit: float  # the part of the reel commands the limits removed (0: off)
    w_momentum: float  # the potential's weight of the missing angular momentum (0: off)
    # success criterion
    length_tol_m: float
    length_tol_frac: float
    max_phi_deg: float
    max_spacing_deg: float
    min_final_spin_nmean: float
    max_halo_km: float
    # termination
    slack_tension_newton: float
    min_separation_m: float
    halo_limit_km: float
    # integrator
    rtol: float
    atol: float
    max_steps: int


class TaskArrays(NamedTuple):
    """Arrays of the scenario shared by the batch."""

    wt: np.ndarray  # (K,) waypoint times [tau]
    wl: np.ndarray  # (K, N) waypoint lengths
    ref_states: np.ndarray  # (M+1, 6) reference halo samples (or the L2 point)
    ref_acc: np.ndarray  # (M+1, 3)
    ref_mode: np.ndarray  # (M+1, 6) left eigenvector of the unstable mode (halo.UnstableMode)
    hold_gains: np.ndarray  # (M, 3, 6) phase-indexed LQR gains of thrust_command 'hold'


class BatchState(NamedTuple):
    """The state of B formations (B leading)."""

    y: np.ndarray  # (B, 6+6N) internal physics state (eom's layout)
    l: np.ndarray  # (B, N) tether lengths
    ld: np.ndarray  # (B, N) reel rates
    ldd: np.ndarray  # (B, N) reel accelerations over the last interval
    steps: np.ndarray  # (B,) int64 control steps since the reset
    hs: np.ndarray  # (B,) integrator step estimate (<= 0: none)
    mu: np.ndarray  # (B, N) mass ratios m_i/m
    dv: np.ndarray  # (B,) parent Delta-v so far
    tens: np.ndarray  # (B, N) tensions per unit m_i at the last control instant
    tens_min: np.ndarray  # (B, N) their minimum over the last interval
    ep: np.ndarray  # (B, EP_SIZE) episode extremes (EP_* columns)
    potential: np.ndarray  # (B,) shaping potential Phi of the current state
    wp_next: np.ndarray  # (B,) int64 next intermediate waypoint to check
    wp_fail: np.ndarray  # (B,) int64 intermediate waypoints missed
    governed: np.ndarray  # (B,) bool: the governor changed the last interval
    srp: np.ndarray  # (B, N+1) SRP forces along +x as the RHS takes them (physics.srp): on
    #                  the parent's coordinate per unit total mass, then on each tether's
    lfac: np.ndarray  # (B, N) each formation's scale of the schedule's lengths (1: the task's;
    #                   goal-conditioned episodes: start length / the schedule's constant)


class BatchOutput(NamedTuple):
    """What a step returns for B formations."""

    obs: np.ndarray  # (B, O) float32
    terms: np.ndarray  # (B, R) reward terms (REWARD_TERMS)
    metrics: np.ndarray  # (B, M) SI metrics (METRICS)
    tm: np.ndarray  # (B, T, N) per-tether SI metrics (TETHER_METRICS)
    reason: np.ndarray  # (B,) int64 termination reason
    success: np.ndarray  # (B,) bool: the episode has ended and succeeded
    failures: np.ndarray  # (B,) int64 bit mask of failed success conditions (FAIL_*)


# reward terms, in info["reward_<name>"] order (the reward is their sum, in this order)
REWARD_TERMS = ("spin", "plane", "config", "halo", "length", "effort", "alive", "potential",
                "final", "termination", "success")
REWARD_KEYS = tuple(f"reward_{t}" for t in REWARD_TERMS)
(R_SPIN, R_PLANE, R_CONFIG, R_HALO, R_LENGTH, R_EFFORT, R_ALIVE, R_POTENTIAL, R_FINAL, R_TERM,
 R_SUCCESS) = range(len(REWARD_TERMS))

# scalar metrics (SI), info keys
METRICS = (
    "time_days", "halo_deviation_km", "halo_velocity_deviation_m_s", "min_tension_newton",
    "max_phi_deviation_deg", "max_spacing_error_deg", "spin_nmean", "delta_v_m_s", "thrust_newton",
    "min_separation_m", "episode_max_halo_deviation_km", "episode_min_tension_newton",
    "episode_max_phi_deviation_deg", "episode_max_spacing_error_deg",
    "episode_min_separation_m", "governor_engaged", "halo_unstable_mode_km",
)
(M_TIME, M_HALO_KM, M_HALO_VEL, M_MIN_TENSION, M_PHI, M_SPACING, M_SPIN, M_DV, M_THRUST,
 M_SEP, M_EP_HALO, M_EP_TENSION, M_EP_PHI, M_EP_SPACING, M_EP_SEP, M_GOVERNED,
 M_HALO_MODE) = range(len(METRICS))

#: the cost signal's terms, Safety-Gymnasium's convention (info["cost"] is their sum): each is
#: 1 on a step whose interval violated its constraint, else 0, with the reel governor on or
#: off alike: a tension below actuators.governor_min_tension_newton (the margin), a
#: separation below termination.min_separation_m (the floor), a halo deviation beyond
#: success.halo_tolerance_km (the mission's limit)
COST_KEYS = ("cost_tension", "cost_separation", "cost_halo")

# episode extremes
EP_HALO, EP_TENSION, EP_PHI, EP_SPACING, EP_SEP = range(5)
EP_SIZE = 5

# per-tether metrics (SI), info keys, each an array of N
TETHER_METRICS = ("tether_length_m", "tether_rate_m_s", "tension_newton", "tether_spin_nmean",
                  "phi_deviation_deg", "spacing_error_deg", "scheduled_length_m",
                  "reel_accel_m_s2")
(T_LENGTH, T_RATE, T_TENSION, T_SPIN, T_PHI, T_SPACING, T_SCHED, T_ACCEL) = \
    range(len(TETHER_METRICS))

# termination reasons
TERMINATION_REASONS = ("", "slack_tether", "subsatellite_collision", "halo_deviation",
                       "numerical_failure")
REASON_NONE, REASON_SLACK, REASON_COLLISION, REASON_HALO, REASON_NUMERICAL = range(5)

# success conditions (bits of BatchOutput.failures)
FAILURE_NAMES = ("ended", "final length", "waypoint", "plane", "spacing", "spin", "halo")
FAIL_ENDED, FAIL_FINAL, FAIL_WAYPOINT, FAIL_PLANE, FAIL_SPACING, FAIL_SPIN, FAIL_HALO = \
    (1 << k for k in range(len(FAILURE_NAMES)))

#: Governor: re-flights of an interval before the last resort (full inward acceleration).
GOVERNOR_ITERATIONS = 6
#: The governor aims at this multiple of the tension margin when it corrects an interval.
GOVERNOR_AIM = 1.5
#: thrust_frame 'tether_line': the thrust is aimed at the line as it will be this fraction
#: through the interval, and fired as commanded while the line turns by more than
#: LINE_TURN_MAX_RAD per interval (as the classical controller fires its force)
LINE_LEAD = 0.5
LINE_TURN_MAX_RAD = 1.0

#: thrust_command 'hold': the station-keeping loop's LQR weights (Bryson's rule, the classical
#: controller's defaults): 1 km, 0.1 mm/s and half the maximum acceleration; and the share of
#: a tension its thrust (with the action's correction) may take away
HOLD_POSITION_SCALE_KM = 1.0
HOLD_VELOCITY_SCALE_M_S = 1.0e-4
HOLD_THRUST_SHARE = 0.5
HOLD_TENSION_SHARE = 0.6

PARALLEL_MIN_BATCH = 64

# kept for the callers that size observations
OBS_PER_TETHER = ob.OBS_PER_TETHER
observation_size = ob.observation_size


def horizon_steps(task) -> int:
    """Control steps of an episode: ``horizon_days / control_interval_days``, rounded (>= 1)."""
    return max(1, int(round(task.horizon_days / task.control_interval_days)))


def failure_text(mask: int, reason: str = "") -> str:
    """The failed success conditions of a bit mask, comma-separated ("" for a success)."""
    out = []
    for k, name in enumerate(FAILURE_NAMES):
        if mask & (1 << k):
            out.append(f"ended: {reason}" if name == "ended" and reason else name)
    return ", ".join(out)


# ------------------------------------------------------------------------------------------
# compiled kernel
# ------------------------------------------------------------------------------------------
@njit(cache=True)
def _wrap(a):
    """Angle wrapped to (-pi, pi]."""
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


@njit(cache=True)
def _com_deviation(yb, l, ld, mu, ref):
    """The formation's centre of mass minus the reference state (6,): parent + sum_i
    mu_i l_i u_i and its rate [nondimensional]."""
    dev = np.empty(6)
    for q in range(6):
        dev[q] = yb[q] - ref[q]
    for i in range(l.shape[0]):
        o = 6 + 6 * i
        for q in range(3):
            dev[q] += mu[i] * l[i] * yb[o + q]
            dev[3 + q] += mu[i] * (ld[i] * yb[o + q] + l[i] * yb[o + 3 + q])
    return dev


@njit(cache=True)
def _mode_coordinate(w, period, tau, yb, l, ld, mu, ref):
    """c = w(phase) . (centre of mass - reference) [nondimensional], w linear between the
    samples (halo.UnstableMode.at_phase).  The formation's centre of mass, parent + sum_i
    mu_i l_i u_i, is what follows Hill's linearised flow (the tensions are internal forces);
    on the halo tasks it is within metres of the parent, on the static 10-50 km formation the
    parent's own libration about it would hide the mode."""
    k = w.shape[0] - 1
    x = (tau / period - math.floor(tau / period)) * k
    j = min(int(x), k - 1)
    f = x - j
    dev = _com_deviation(yb, l, ld, mu, ref)
    c = 0.0
    for q in range(6):
        c += ((1.0 - f) * w[j, q] + f * w[j + 1, q]) * dev[q]
    return c


@njit(cache=True)
def _observe(b, s, out, p, sc, task, thrust_frac, geo):
    """Observation row, scalar and per-tether metrics, episode extremes and the potential of
    formation b; ``geo`` holds the geometry extremes of the interval (or of the state)."""
    n = s.l.shape[1]
    yb = s.y[b]
    t = s.steps[b] * p.dt
    len_m = units.LENGTH_UNIT_M
    vel_m_s = units.VELOCITY_UNIT_M_S
    acc_u = units.ACCELERATION_UNIT_M_S2
    mtot = p.total_mass_kg
    # reference halo at the same time phase
    ref = np.empty(6)
    halo.hermite_reference_state(task.ref_states, task.ref_acc, p.period, t - p.t_ref0, ref)
    dpos = np.empty(3)
    dvel = np.empty(3)
    dpos2 = 0.0
    dvel2 = 0.0
    for c in range(3):
        dpos[c] = (yb[c] - ref[c]) * len_m / 1000.0
        dvel[c] = (yb[3 + c] - ref[3 + c]) * vel_m_s
        dpos2 += dpos[c] * dpos[c]
        dvel2 += dvel[c] * dvel[c]
    mode_km = _mode_coordinate(task.ref_mode, p.period, t - p.t_ref0, yb, s.l[b], s.ld[b],
                               s.mu[b], ref) * len_m / 1000.0
    sched = np.empty(n)
    target = np.empty(n)
    waypoint_lengths(task.wt, task.wl, p.interp, t, sched, target)
    for i in range(n):
        sched[i] *= s.lfac[b, i]
        target[i] *= s.lfac[b, i]
    u = np.empty((n, 3))
    ud = np.empty((n, 3))
    theta = np.empty(n)
    spacing = np.zeros(n)
    err_target = np.empty(n)
    err_sched = np.empty(n)
    spin_sum = 0.0
    min_t = math.inf
    for i in range(n):
        o = 6 + 6 * i
        for c in range(3):
            u[i, c] = yb[o + c]
            ud[i, c] = yb[o + 3 + c]
        sp2 = max(u[i, 0] ** 2 + u[i, 1] ** 2, 1e-24)
        sp = math.sqrt(sp2)
        theta[i] = math.atan2(u[i, 1], u[i, 0])
        thd = (u[i, 0] * ud[i, 1] - u[i, 1] * ud[i, 0]) / sp2
        dphi = math.atan2(sp, u[i, 2]) - 0.5 * math.pi
        err_target[i] = s.l[b, i] - target[i]
        err_sched[i] = s.l[b, i] - sched[i]
        m_i = s.mu[b, i] * mtot
        out.tm[b, T_LENGTH, i] = s.l[b, i] * len_m
        out.tm[b, T_RATE, i] = s.ld[b, i] * vel_m_s
        out.tm[b, T_TENSION, i] = s.tens[b, i] * m_i * acc_u
        out.tm[b, T_SPIN, i] = thd
        out.tm[b, T_PHI, i] = math.degrees(dphi)
        out.tm[b, T_SCHED, i] = sched[i] * len_m
        out.tm[b, T_ACCEL, i] = s.ldd[b, i] * acc_u
        spin_sum += thd
        min_t = min(min_t, s.tens_min[b, i] * m_i * acc_u)
    if n > 1:
        for i in range(n):
            spacing[i] = _wrap(theta[(i + 1) % n] - theta[i] - 2.0 * math.pi / n)
    for i in range(n):
        out.tm[b, T_SPACING, i] = math.degrees(spacing[i])
    ob.encode(out.obs[b], sc, dpos, dvel, mode_km, 2.0 * math.pi * (t - p.t_ref0) / p.period,
              p.has_phase, u, ud, spacing, err_target, err_sched, s.ld[b], s.tens[b],
              s.steps[b])
    # extremes over the interval's integrator steps (geo), SI
    max_phi = 0.0
    for i in range(n):
        max_phi = max(max_phi, math.degrees(math.asin(min(1.0, geo[i]))))
    max_sp = math.degrees(geo[n])
    sep = geo[n + 1] * len_m
    halo_km = math.sqrt(dpos2)
    mt = out.metrics
    mt[b, M_TIME] = t / units.TAU_PER_DAY
    mt[b, M_HALO_KM] = halo_km
    mt[b, M_HALO_VEL] = math.sqrt(dvel2)
    mt[b, M_MIN_TENSION] = min_t
    mt[b, M_PHI] = max_phi
    mt[b, M_SPACING] = max_sp
    mt[b, M_SPIN] = spin_sum / n
    mt[b, M_DV] = s.dv[b] * vel_m_s
    mt[b, M_THRUST] = thrust_frac * p.fmax * mtot * acc_u
    mt[b, M_SEP] = sep
    mt[b, M_GOVERNED] = 1.0 if s.governed[b] else 0.0
    mt[b, M_HALO_MODE] = mode_km
    ep = s.ep
    ep[b, EP_HALO] = max(ep[b, EP_HALO], halo_km)
    ep[b, EP_TENSION] = min(ep[b, EP_TENSION], min_t)
    ep[b, EP_PHI] = max(ep[b, EP_PHI], max_phi)
    ep[b, EP_SPACING] = max(ep[b, EP_SPACING], max_sp)
    ep[b, EP_SEP] = min(ep[b, EP_SEP], sep)
    mt[b, M_EP_HALO] = ep[b, EP_HALO]
    mt[b, M_EP_TENSION] = ep[b, EP_TENSION]
    mt[b, M_EP_PHI] = ep[b, EP_PHI]
    mt[b, M_EP_SPACING] = ep[b, EP_SPACING]
    mt[b, M_EP_SEP] = ep[b, EP_SEP]


@njit(cache=True)
def _potential(b, s, out, p, sc, task, n):
    """Shaping potential Phi in [-potential_budget, 0]: the mean schedule badness
    (:func:`_length_badness`) and the halo badness (:func:`_halo_badness`) at weight 1/2
    each, and with ``reward.momentum_weight`` w > 0 the angular momentum still missing
    (:func:`_momentum_missing`) at weight w, over 1 + w."""
    length = 0.0
    for i in range(n):
        err_m = abs(out.tm[b, T_LENGTH, i] - out.tm[b, T_SCHED, i])
        length += _length_badness(err_m, sc.lscale[i] * units.LENGTH_UNIT_M, p)
    bad = 0.5 * length / n + 0.5 * _halo_badness(b, out, p)
    if p.w_momentum > 0.0:
        bad = (bad + p.w_momentum * _momentum_missing(b, s, out, p, task, n)) \
            / (1.0 + p.w_momentum)
    return -p.potential_budget * bad


@njit(cache=True)
def _momentum_missing(b, s, out, p, task, n):
    """In [0, 1]: the share of the angular momentum the final spin criterion needs that the
    formation lacks, 1 - mean_i (l_i/l_f,i)^2 (theta_i' + 1)/(s_min + 1), clipped (l_f,i the
    last waypoint's length, s_min the success section's min_final_spin_nmean).  Reeling
    keeps h = l^2 (theta' + 1), so this is the spin the formation would have at the final
    lengths: only the tidal torque changes it, on average by pumping, and by a swing at
    2 theta besides (3 l^2 cos(2 theta)/theta' per unit mass, not removed: a ripple of the
    potential, which still telescopes)."""
    h = 0.0
    for i in range(n):
        lf = task.wl[task.wl.shape[0] - 1, i] * s.lfac[b, i] * units.LENGTH_UNIT_M
        h += (out.tm[b, T_LENGTH, i] / lf) ** 2 * (out.tm[b, T_SPIN, i] + 1.0)
    return min(1.0, max(0.0, 1.0 - h / n / (p.min_final_spin_nmean + 1.0)))


@njit(cache=True)
def _length_badness(err_m, leg_m, p):
    """In [0, 1): half min(1, e/L_i), linear over the tether's whole leg L_i, half
    e/(e + length_scale_m), steep within the success tolerance.  Neither half alone works: a
    saturating min(1, e/scale) gave no gradient back once a tether was off by more than the
    scale (from-scratch agents left tethers there), and e/(e + scale) with a scale of the
    tolerance is flat beyond a few scales (they parked a tether at its maximum length)."""
    return 0.5 * min(1.0, err_m / leg_m) + 0.5 * err_m / (err_m + p.length_scale_m)


@njit(cache=True)
def _halo_badness(b, out, p):
    """In [0, 1): half the saturated distance d/(d + halo_scale_km), half the saturated
    unstable-mode coordinate |c|/(|c| + halo_mode_scale_km)."""
    d = out.metrics[b, M_HALO_KM]
    c = abs(out.metrics[b, M_HALO_MODE])
    return 0.5 * d / (d + p.halo_scale_km) + 0.5 * c / (c + p.mode_scale_km)


@njit(cache=True)
def _length_ok(l_nd, target_nd, p):
    err_m = abs(l_nd - target_nd) * units.LENGTH_UNIT_M
    tol = max(p.length_tol_m, p.length_tol_frac * target_nd * units.LENGTH_UNIT_M)
    return err_m <= tol


@njit(cache=True)
def _check_waypoints(b, s, p, task, t_check, sc):
    """Check every intermediate waypoint whose time is at or before t_check (once).

    Returns the closeness to the waypoints checked now, sum_k (1 - mean_i g(|l_i - l_k,i|))
    / K over the K intermediate waypoints (``waypoint_budget`` pays budget x this)."""
    n = s.l.shape[1]
    k_last = task.wt.shape[0] - 1
    close = 0.0
    while s.wp_next[b] < k_last and task.wt[s.wp_next[b]] <= t_check * (1.0 + 1e-12):
        k = s.wp_next[b]
        ok = True
        bad = 0.0
        for i in range(n):
            wl_i = task.wl[k, i] * s.lfac[b, i]
            if not _length_ok(s.l[b, i], wl_i, p):
                ok = False
            err_m = abs(s.l[b, i] - wl_i) * units.LENGTH_UNIT_M
            bad += _length_badness(err_m, sc.lscale[i] * units.LENGTH_UNIT_M, p)
        if not ok:
            s.wp_fail[b] += 1
        if k > 0:  # the first waypoint is the start, checked at the reset
            close += (1.0 - bad / n) / (k_last - 1)
        s.wp_next[b] += 1
    return close


@njit(cache=True)
def _failures(b, s, out, p, task, reason):
    """Bit mask of the success conditions the ended episode b fails (0: success)."""
    n = s.l.shape[1]
    mask = 0
    if reason != REASON_NONE:
        mask |= FAIL_ENDED
    k_last = task.wt.shape[0] - 1
    for i in range(n):
        if not _length_ok(s.l[b, i], task.wl[k_last, i] * s.lfac[b, i], p):
            mask |= FAIL_FINAL
    # waypoints the episode ended before (within the horizon) are missed
    t_last = p.horizon * p.dt
    missed = s.wp_fail[b]
    k = s.wp_next[b]
    while k < k_last and task.wt[k] <= t_last * (1.0 + 1e-12):
        missed += 1
        k += 1
    if missed > 0:
        mask |= FAIL_WAYPOINT
    if s.ep[b, EP_PHI] > p.max_phi_deg:
        mask |= FAIL_PLANE
    if s.ep[b, EP_SPACING] > p.max_spacing_deg:
        mask |= FAIL_SPACING
    if p.target_spin_nmean > 0.0 and out.metrics[b, M_SPIN] < p.min_final_spin_nmean:
        mask |= FAIL_SPIN
    if s.ep[b, EP_HALO] > p.max_halo_km:
        mask |= FAIL_HALO
    return mask


@njit(cache=True)
def _reward(b, s, out, p, task, thrust_frac, limited, waypoint_close, reason, at_end, sc):
    """Reward terms of formation b from its fresh metrics (see the env's docstring)."""
    n = s.l.shape[1]
    terms = out.terms
    for k in range(terms.shape[1]):
        terms[b, k] = 0.0
    phi_new = _potential(b, s, out, p, sc, task, n)
    terms[b, R_POTENTIAL] = phi_new - s.potential[b]
    s.potential[b] = phi_new
    if reason != REASON_NONE:
        terms[b, R_TERM] = -p.termination_penalty
    else:
        # bounded per-step quality: unit x (1 - weighted mean badness), each badness in [0, 1]
        wsum = (p.w_spin + p.w_floor + p.w_plane + p.w_config + p.w_halo + p.w_length
                + p.w_thrust + p.w_reel + p.w_limit)
        unit = p.quality_budget / p.horizon
        c = unit / wsum if wsum > 0.0 else 0.0
        spin_min = math.inf
        plane = 0.0
        config = 0.0
        length = 0.0
        reel = 0.0
        for i in range(n):
            spin_min = min(spin_min, out.tm[b, T_SPIN, i])
            plane += min(1.0, (out.tm[b, T_PHI, i] / p.plane_scale_deg) ** 2)
            if n > 1:
                config += min(1.0, (out.tm[b, T_SPACING, i] / p.spacing_scale_deg) ** 2)
            err_m = abs(out.tm[b, T_LENGTH, i] - out.tm[b, T_SCHED, i])
            length += _length_badness(err_m, sc.lscale[i] * units.LENGTH_UNIT_M, p)
            reel += min(1.0, abs(s.tens[b, i] * s.ld[b, i]) / (sc.tension_ref * p.vmax))
        shortfall = 0.0
        if p.target_spin_nmean > 0.0:
            shortfall = min(1.0, max(0.0, (p.target_spin_nmean - out.metrics[b, M_SPIN])
                                     / p.target_spin_nmean))
        floor = min(1.0, max(0.0, (2.0 * p.spin_floor_nmean - spin_min) / p.spin_floor_nmean))
        terms[b, R_SPIN] = -c * (p.w_spin * shortfall + p.w_floor * floor)
        terms[b, R_PLANE] = -c * p.w_plane * plane / n
        terms[b, R_CONFIG] = -c * p.w_config * config / n
        terms[b, R_HALO] = -c * p.w_halo * _halo_badness(b, out, p)
        terms[b, R_LENGTH] = -c * p.w_length * length / n
        terms[b, R_EFFORT] = -c * (p.w_thrust * thrust_frac + p.w_reel * reel / n
                                   + p.w_limit * limited)
        terms[b, R_ALIVE] = unit
        # the intermediate waypoints the success criterion checked on this step (the first
        # control step at or after each, _check_waypoints), paid into the final term
        terms[b, R_FINAL] = p.waypoint_budget * waypoint_close
        if at_end:
            k_last = task.wt.shape[0] - 1
            final = 0.0
            for i in range(n):
                err_m = abs(s.l[b, i] - task.wl[k_last, i] * s.lfac[b, i]) * units.LENGTH_UNIT_M
                final += _length_badness(err_m, sc.lscale[i] * units.LENGTH_UNIT_M, p)
            terms[b, R_FINAL] += p.final_length_budget * (1.0 - final / n)
    ended = at_end or reason != REASON_NONE
    if ended:
        mask = _failures(b, s, out, p, task, reason)
        out.failures[b] = mask
        out.success[b] = mask == 0
        if mask == 0:
            terms[b, R_SUCCESS] = p.success_bonus
    else:
        out.failures[b] = 0
        out.success[b] = False


@njit(cache=True)
def _reel_segments(seg, t0, l, ld, acc):
    for i in range(l.shape[0]):
        seg[i, 0] = SEG_POLY
        seg[i, 1] = t0
        seg[i, 2] = l[i]
        seg[i, 3] = ld[i]
        seg[i, 4] = acc[i]


@njit(cache=True)
def _hold_thrust(b, s, p, task, t, fp):
    """thrust_command 'hold': fp (the action's force) becomes residual_share x fp plus the
    station-keeping thrust -K_k dx of the centre of mass's deviation dx from the reference
    (K_k: task.hold_gains at the reference's phase), capped at fmax."""
    ref = np.empty(6)
    halo.hermite_reference_state(task.ref_states, task.ref_acc, p.period, t - p.t_ref0, ref)
    dev = _com_deviation(s.y[b], s.l[b], s.ld[b], s.mu[b], ref)
    m = task.hold_gains.shape[0]
    k = 0
    if p.has_phase:
        x = (t - p.t_ref0) / p.period
        k = int((x - math.floor(x)) * m) % m
    nrm = 0.0
    for c in range(3):
        u = 0.0
        for q in range(6):
            u -= task.hold_gains[k, c, q] * dev[q]
        fp[c] = p.residual_share * fp[c] + u
        nrm += fp[c] * fp[c]
    nrm = math.sqrt(nrm)
    if nrm > p.fmax:
        for c in range(3):
            fp[c] *= p.fmax / nrm


@njit(cache=True)
def _hold_tension_cap(b, s, fp):
    """Scale fp so that no tension (per unit m_i, at the last control instant) drops by more
    than HOLD_TENSION_SHARE: a parent force F unloads tether i by F.u_i per unit total mass.
    Returns the scale."""
    scale = 1.0
    for i in range(s.l.shape[1]):
        o = 6 + 6 * i
        toward = fp[0] * s.y[b, o] + fp[1] * s.y[b, o + 1] + fp[2] * s.y[b, o + 2]
        if s.tens[b, i] <= 0.0:
            scale = 0.0
        elif toward > 0.0:
            scale = min(scale, HOLD_TENSION_SHARE * s.tens[b, i] / toward)
    for c in range(3):
        fp[c] *= scale
    return scale


@njit(cache=True)
def _pump_terms(b, s, p, t0, m0, dm, diff, command):
    """actuators.spin_pump: the modulation of the aim l = L (1 - m), m = e sin 2 theta, and
    the pair's spacing damper, for formation b at time t0 (classical.ClassicalController's
    laws 2 and 5).  Fills m0 (N,) with m now, dm with m(1.5 dt) - m(0.5 dt) (the change of
    m over the interval the rate command ends, theta advanced at its present rate), diff
    with the damper's differential rates; returns the bound on the outward acceleration
    l'' [nd], spin_pump_tension_share x the smallest worst-orientation tension per unit mass
    l ((theta'+1)^2 - 4)."""
    n = s.l.shape[1]
    theta = np.empty(n)
    rate = np.empty(n)
    spin = 0.0
    for i in range(n):
        o = 6 + 6 * i
        ux = s.y[b, o]
        uy = s.y[b, o + 1]
        sp2 = max(ux * ux + uy * uy, 1e-24)
        theta[i] = math.atan2(uy, ux)
        rate[i] = (ux * s.y[b, o + 4] - uy * s.y[b, o + 3]) / sp2
        spin += rate[i]
    spin /= n
    need = 0.0
    if p.pump_command:
        # spin_pump_command 'action': the action's depth, either sign, never faded
        need = min(1.0, max(-1.0, command))
        fade = 1.0
    else:
        if p.target_spin_nmean > 0.0:
            need = min(1.0, max(0.0, 2.0 * (p.target_spin_nmean - spin) / p.target_spin_nmean))
        fade = min(1.0, max(0.0, (p.pump_fade_end - t0) / p.pump_fade_window))
    depth = p.pump_depth * need * fade
    for i in range(n):
        m0[i] = math.sin(2.0 * theta[i])
        dm[i] = (math.sin(2.0 * (theta[i] + rate[i] * 1.5 * p.dt))
                 - math.sin(2.0 * (theta[i] + rate[i] * 0.5 * p.dt)))
    if n == 2:  # a collinear pair (theta, theta + pi) shares sin 2 theta
        a = 0.5 * (m0[0] + m0[1])
        c = 0.5 * (dm[0] + dm[1])
        m0[0] = m0[1] = a
        dm[0] = dm[1] = c
    for i in range(n):
        m0[i] *= depth
        dm[i] *= depth
        diff[i] = 0.0
    if n == 2 and p.pump_spacing_gain > 0.0:
        _spacing_damper(b, s, p.pump_spacing_gain * fade, diff)
    up = math.inf
    for i in range(n):
        up = min(up, p.pump_tension_share * s.l[b, i]
                 * max((rate[i] + 1.0) ** 2 - 4.0, 0.0))
    return up


@njit(cache=True)
def _spacing_damper(b, s, gain, diff):
    """A pair's spacing damper (N = 2), the spin pump's and the shield's: the differential reel
    rates (diff, (2,)) that ask delta'' = -gain delta' of the spacing delta = theta_2 -
    theta_1 - pi, from the Coriolis terms delta'' = -2 (theta' + 1)(l_2' - l_1')/l (the
    inertial spin theta' + 1 with its sign kept, at least 1 in size)."""
    rate = np.empty(2)
    spin = 0.0
    for i in range(2):
        o = 6 + 6 * i
        ux = s.y[b, o]
        uy = s.y[b, o + 1]
        sp2 = max(ux * ux + uy * uy, 1e-24)
        rate[i] = (ux * s.y[b, o + 4] - uy * s.y[b, o + 3]) / sp2
        spin += rate[i]
    spin /= 2.0
    w = spin + 1.0
    if abs(w) < 1.0:
        w = -1.0 if w < 0.0 else 1.0
    d = gain * (rate[1] - rate[0]) * 0.5 * (s.l[b, 0] + s.l[b, 1]) / (2.0 * w)
    diff[0] = -0.5 * d
    diff[1] = 0.5 * d


@njit(cache=True)
def _step_member(b, actions, s, out, p, sc, task, model):
    n = s.l.shape[1]
    dim = s.y.shape[1]
    dt = p.dt
    a_out = p.accel_out
    a_in = p.accel_in
    t0 = s.steps[b] * dt
    t1 = t0 + dt
    a = actions[b]
    # 1. reel commands, clipped to the rate limit and to what keeps the length in range: the
    #    end-of-interval length, and a discrete braking curve (from the end of this interval
    #    the reel can still stop, one interval late: s^2/(2a) + 1.5 s dt <= distance left, s
    #    the speed toward the limit; braking an inward motion is an outward acceleration)
    acc = np.empty(n)
    sched1 = np.empty(n)
    if p.target_schedule:
        nxt = np.empty(n)
        waypoint_lengths(task.wt, task.wl, p.interp, t1, sched1, nxt)
        for i in range(n):
            sched1[i] *= s.lfac[b, i]
    limited = 0.0
    l_short = s.l[b, 0]
    l_long = s.l[b, 0]
    for i in range(1, n):
        l_short = min(l_short, s.l[b, i])
        l_long = max(l_long, s.l[b, i])
    pump_m0 = np.zeros(n)
    pump_dm = np.zeros(n)
    pump_diff = np.zeros(n)
    pump_up = math.inf
    if p.pump:
        pump_up = _pump_terms(b, s, p, t0, pump_m0, pump_dm, pump_diff,
                              a[n + 3] if p.pump_command else 0.0)
    damp = np.zeros(n)
    if p.spacing_gain > 0.0:
        _spacing_damper(b, s, p.spacing_gain, damp)
    for i in range(n):
        ai = min(1.0, max(-1.0, a[i]))
        li = s.l[b, i]
        ldi = s.ld[b, i]
        lo_stop = p.lmin
        hi_stop = p.lmax
        if p.reel_target:
            # a target length: approached at (target - l)/T within the rate limit, and a stop
            # on the way (the braking curve below treats it as it treats the length limits)
            if p.target_schedule:
                if p.target_log:
                    tgt = sched1[i] * math.exp(ai * p.target_log_span)
                else:
                    tgt = sched1[i] * (1.0 + ai * (math.exp(p.target_log_span) - 1.0))
                tgt = min(p.lmax, max(p.lmin, tgt))
                if p.pump:
                    # the env's pumping: the mean length L = l/(1 - m) approaches the target
                    # through the servo, the modulation is fed forward, the damper added;
                    # then the outward acceleration stays within the tension's share and the
                    # inward one at the outward hardware bound (a symmetric ramp); the
                    # command becomes the target l + c T, within the length limits
                    big_l = li / (1.0 - pump_m0[i])
                    cp = ((tgt - big_l) / p.target_time * (1.0 - pump_m0[i])
                          - big_l * pump_dm[i] / dt + pump_diff[i])
                    cp = min(cp, ldi + pump_up * dt)
                    cp = max(cp, ldi - a_out * dt)
                    tgt = min(p.lmax, max(p.lmin, li + cp * p.target_time))
            elif p.target_log:
                tgt = p.target_lo * (p.target_hi / p.target_lo) ** (0.5 * (ai + 1.0))
            else:
                tgt = p.target_lo + 0.5 * (ai + 1.0) * (p.target_hi - p.target_lo)
            if p.spacing_gain > 0.0:
                # the shield's spacing damper moves the pair's targets apart by its
                # differential rate x the servo's time constant (their mean stays, away
                # from the length limits; the rate limit below may clip it)
                tgt = min(p.lmax, max(p.lmin, tgt + damp[i] * p.target_time))
            c = min(p.vmax, max(-p.vmax, (tgt - li) / p.target_time))
            ahead = tgt > li
            if tgt < li:
                lo_stop = max(p.lmin, tgt)
            else:
                hi_stop = min(p.lmax, tgt)
        else:
            c = ai * p.vmax
            ahead = ai > 0.0
        c_asked = c
        # the governor's length-spread limit: no payout on a tether already ratio x the
        # shortest, no reel-in on one already 1/ratio x the longest (a formation of unequal
        # lengths swings its parent about the centre of mass and can slacken the short one)
        if p.governor_max_ratio > 0.0:
            if s.l[b, i] >= p.governor_max_ratio * l_short:
                c = min(c, 0.0)
                ahead = False  # the spread limit stops the payout: no pace keeps it going
            if s.l[b, i] * p.governor_max_ratio <= l_long:
                c = max(c, 0.0)
        room_in = max(li - lo_stop + 0.5 * ldi * dt, 0.0)
        room_out = max(hi_stop - li - 0.5 * ldi * dt, 0.0)
        # braking a reel-in unloads the tether: with the governor on, assume no more than
        # half the tension the tether would carry at l'' = 0 (T/m_i + l''), scaled down to the
        # floor's length (a static tether's tension is ~ 9 n^2 l), so the reel can stop
        # before the floor without slackening its tether
        b_in = a_out
        if p.governor:
            t0_i = max(s.tens[b, i] + s.ldd[b, i], 0.0)
            scale = min(1.0, p.lmin / li)
            a_safe = min(a_out, max(t0_i, 1e-3 * a_out))
            if p.governor_payout_pace > 0.0 and ahead and ldi > 0.0 and not p.pump:
                # the payout pace: while the command still asks for a payout, the payout
                # slows by at most pace x the tension-safe outward acceleration over the
                # interval, the pace at which it can speed up again (a stop at the target
                # or a length limit still brakes at the hardware limit, below; the spread
                # limit stops it as before; with the spin pump, whose modulation reverses
                # the rate twice a turn, the pace is not applied)
                c = max(c, ldi - p.governor_payout_pace * a_safe * dt)
            if p.governor_reel_in_pace > 0.0:
                # the reel-in pace: a reel-in speeds up by at most pace x the tension-safe
                # outward acceleration over the interval, the pace at which the tension can
                # brake it again (braking a payout stays at the hardware limit)
                c = max(c, min(ldi, 0.0) - p.governor_reel_in_pace * a_safe * dt)
                # and its braking curve takes the static tension's mean over the path to the
                # floor, (1 + l_min/l)/2 of today's, for T ~ l (the exact braking distance of
                # a static tether braked at half its tension; the value at the floor is 1/48
                # of it at 48 km and held the static round trip's return to ~4 mm/s)
                scale = 0.5 * (1.0 + scale)
            b_in = min(a_out, max(0.5 * t0_i * scale, 1e-6 * a_out))
        s_in = b_in * (math.sqrt(2.25 * dt * dt + 2.0 * room_in / b_in) - 1.5 * dt)
        s_out = a_in * (math.sqrt(2.25 * dt * dt + 2.0 * room_out / a_in) - 1.5 * dt)
        lo = max(-s_in, 2.0 * (lo_stop - li) / dt - ldi)
        hi = min(s_out, 2.0 * (hi_stop - li) / dt - ldi)
        c = max(min(c, hi), lo)
        # the part of the command the limits removed (reward.reel_limit_weight): at a length
        # floor every further reel-in command flies the same, so without it nothing in the
        # return tells a policy parked there that its command is wasted
        limited += min(1.0, abs(c_asked - c) / p.vmax) / n
        # 2. reel actuator: the rate ramps linearly over the interval toward the command,
        #    -a_in <= l'' <= a_out (one smooth polynomial piece per interval)
        acc[i] = min(a_out, max(-a_in, (c - ldi) / dt))
    # parent thrust: the action's last three components, clipped to the unit ball
    fp = np.empty(3)
    nrm = 0.0
    for k in range(3):
        fp[k] = min(1.0, max(-1.0, a[n + k]))
        nrm += fp[k] * fp[k]
    nrm = math.sqrt(nrm)
    scale = p.fmax * (1.0 / nrm if nrm > 1.0 else 1.0)
    thrust_frac = min(nrm, 1.0)
    for k in range(3):
        fp[k] *= scale
    # the reward's effort: the thrust the action commands (with 'hold', its correction on the
    # env's loop; else the thrust fired, set below)
    effort = thrust_frac * p.residual_share
    if p.thrust_hold:
        _hold_thrust(b, s, p, task, t0, fp)
        thrust_frac = math.sqrt(fp[0] * fp[0] + fp[1] * fp[1] + fp[2] * fp[2]) / p.fmax \
            if p.fmax > 0.0 else 0.0
    if p.thrust_line and n == 2:
        # only the part along the tether line u_1 - u_2 is fired, aimed at the line as it
        # will be LINE_LEAD through the interval (it turns about z at the mean theta')
        ux = s.y[b, 6] - s.y[b, 12]
        uy = s.y[b, 7] - s.y[b, 13]
        uz = s.y[b, 8] - s.y[b, 14]
        spin = 0.0
        n_in_plane = 0
        for i in range(2):
            o = 6 + 6 * i
            rho2 = s.y[b, o] ** 2 + s.y[b, o + 1] ** 2
            if rho2 > 1e-24:
                spin += (s.y[b, o] * s.y[b, o + 4] - s.y[b, o + 1] * s.y[b, o + 3]) / rho2
                n_in_plane += 1
        if n_in_plane > 0:
            spin /= n_in_plane
        if abs(spin) * dt <= LINE_TURN_MAX_RAD:
            beta = LINE_LEAD * spin * dt
            cb = math.cos(beta)
            sb = math.sin(beta)
            ax = cb * ux - sb * uy
            ay = sb * ux + cb * uy
            an = math.sqrt(ax * ax + ay * ay + uz * uz)
            along = 0.0  # a degenerate line (both subsatellites on one side): no thrust
            if an > 1e-12:
                ax /= an
                ay /= an
                az = uz / an
                along = fp[0] * ax + fp[1] * ay + fp[2] * az
            else:
                ax = ay = az = 0.0
            fp[0] = along * ax
            fp[1] = along * ay
            fp[2] = along * az
            thrust_frac = abs(along) / p.fmax if p.fmax > 0.0 else 0.0
    if p.thrust_hold:
        thrust_frac *= _hold_tension_cap(b, s, fp)
    else:
        effort = thrust_frac
    fsub = np.zeros((n, 3))
    if p.srp_on:
        # solar radiation pressure: the forces physics.srp built at the reset
        fp[0] += s.srp[b, 0]
        for i in range(n):
            fsub[i, 0] = s.srp[b, 1 + i]
    # 3. integrate the interval; the governor flies it again with less outward acceleration
    #    on every tether whose tension fell below the margin at some integrator step
    #    (T_i/m_i = ... - l_i'', so one unit less l'' gives about one unit more tension:
    #    a secant step per tether; the last resort is the full inward acceleration)
    y_save = s.y[b].copy()
    h0 = s.hs[b]
    seg = np.zeros((n, 5))
    tend = np.empty(n)
    tmin_step = np.empty(n)
    geo = np.empty(n + 2)
    margin = np.empty(n)
    acc_prev = np.zeros(n)
    tmin_prev = np.zeros(n)
    have_prev = np.zeros(n, dtype=np.bool_)
    # the governor never reels in past the floor or faster than the reel's rate limit (nor
    # below the command, if that already does); it may brake a reel-in less than the braking
    # curve asks (the tension comes first: holding to the curve there slackened the tether
    # of the classical controller's static round trip)
    acc_floor = np.empty(n)
    for i in range(n):
        margin[i] = p.governor_min_tension_newton / (s.mu[b, i] * p.total_mass_kg
                                                * units.ACCELERATION_UNIT_M_S2)
        lim = max(-a_in, 2.0 * (p.lmin - s.l[b, i] - s.ld[b, i] * dt) / (dt * dt),
                  (-p.vmax - s.ld[b, i]) / dt)
        acc_floor[i] = min(acc[i], lim)
    governed = False
    h = h0
    status = 0
    for it in range(GOVERNOR_ITERATIONS + 2):
        if it > 0:
            for k in range(dim):
                s.y[b, k] = y_save[k]
        _reel_segments(seg, t0, s.l[b], s.ld[b], acc)
        h, _, _, status = dop853_interval(s.y[b], t0, t1, seg, s.mu[b], fp, fsub, model,
                                          p.rtol, p.atol, h0, p.max_steps, True, tmin_step,
                                          tend, geo)
        if status != 0 or not p.governor:
            break
        violated = False
        for i in range(n):
            if tmin_step[i] < margin[i] and acc[i] > acc_floor[i]:
                violated = True
        if not violated or it == GOVERNOR_ITERATIONS + 1:
            break
        governed = True
        for i in range(n):
            if not (tmin_step[i] < margin[i] and acc[i] > acc_floor[i]):
                continue
            want = GOVERNOR_AIM * margin[i] - tmin_step[i]  # > 0: tension to gain
            new = acc[i] - want
            if it == GOVERNOR_ITERATIONS:
                new = acc_floor[i]
            elif have_prev[i] and acc_prev[i] != acc[i]:
                slope = (tmin_step[i] - tmin_prev[i]) / (acc[i] - acc_prev[i])
                if slope < 0.0:
                    new = acc[i] - want / (-slope)
                else:
                    new = acc[i] - 2.0 * want
            new = min(new, acc[i] - 1e-6 * abs(acc[i]) - 1e-300)
            acc_prev[i] = acc[i]
            tmin_prev[i] = tmin_step[i]
            have_prev[i] = True
            acc[i] = max(acc_floor[i], new)
    s.governed[b] = governed
    l1 = np.empty(n)
    ld1 = np.empty(n)
    ldd1 = np.empty(n)
    if status == 0:
        eval_segments(seg, t1, l1, ld1, ldd1)
        for i in range(n):
            # a reel braked onto its floor creeps toward rest in ever smaller rates; flush
            # them before they become subnormal floats, which cost ~3x per operation
            if abs(ld1[i]) < 1e-200:
                ld1[i] = 0.0
            if abs(acc[i]) < 1e-200:
                acc[i] = 0.0
        for i in range(n):
            if not (l1[i] > 0.0 and math.isfinite(tend[i])):
                status = eom.STATUS_NONFINITE
        for k in range(dim):
            if not math.isfinite(s.y[b, k]):
                status = eom.STATUS_NONFINITE
    if status != 0:
        # the state is undefined: restore the last good one and report the failure
        for k in range(dim):
            s.y[b, k] = y_save[k]
        for i in range(n):
            s.tens_min[b, i] = s.tens[b, i]
        s.hs[b] = -1.0
        init_geometry(s.y[b], s.l[b], geo)
        _observe(b, s, out, p, sc, task, 0.0, geo)
        out.reason[b] = REASON_NUMERICAL
        _reward(b, s, out, p, task, 0.0, 0.0, 0.0, REASON_NUMERICAL, False, sc)
        return
    s.hs[b] = h
    for i in range(n):
        s.tens_min[b, i] = tmin_step[i]
        s.l[b, i] = l1[i]
        s.ld[b, i] = ld1[i]
        s.ldd[b, i] = acc[i]
        s.tens[b, i] = tend[i]
    s.steps[b] += 1
    mu_p = 1.0
    for i in range(n):
        mu_p -= s.mu[b, i]
    s.dv[b] += thrust_frac * p.fmax / mu_p * dt  # parent Delta-v: |F|/m_P dt
    _observe(b, s, out, p, sc, task, thrust_frac, geo)
    close = _check_waypoints(b, s, p, task, s.steps[b] * dt, sc)
    r = REASON_NONE
    mt = out.metrics
    if mt[b, M_MIN_TENSION] <= p.slack_tension_newton:
        r = REASON_SLACK
    elif mt[b, M_SEP] < p.min_separation_m:
        r = REASON_COLLISION
    elif mt[b, M_HALO_KM] > p.halo_limit_km:
        r = REASON_HALO
    else:
        for k in range(out.obs.shape[1]):
            if not math.isfinite(out.obs[b, k]):
                r = REASON_NUMERICAL
    out.reason[b] = r
    _reward(b, s, out, p, task, effort, limited, close, r, s.steps[b] >= p.horizon, sc)


@njit(cache=True)
def step_batch_serial(active, actions, s, out, p, sc, task, model):
    """:func:`step_batch` on the calling thread."""
    for b in range(s.y.shape[0]):
        if active[b]:
            _step_member(b, actions, s, out, p, sc, task, model)


@njit(cache=True, parallel=True)
def step_batch(active, actions, s, out, p, sc, task, model):
    """One control interval for every active formation b (threads over formations).

    actions (B, N+3) in [-1, 1] (clipped here); s: :class:`BatchState` (updated); out:
    :class:`BatchOutput` (written); p: :class:`Params`; sc: :class:`~.observation.ObsScales`;
    task: :class:`TaskArrays`; model: the equations (eom's MODEL_*).
    """
    for b in prange(s.y.shape[0]):
        if active[b]:
            _step_member(b, actions, s, out, p, sc, task, model)


@njit(cache=True)
def _tensions_now(y, l, ld, mu, model, tens, fp, fsub):
    """Tensions of one formation with the reels at rest (l'' = 0), no thrust and the
    external forces fp, fsub (solar radiation pressure); status."""
    n = l.shape[0]
    dy = np.empty(y.shape[0])
    return eom.formation_rhs(y, l, ld, np.zeros(n), mu, fp, fsub, model, dy, tens)


@njit(cache=True)
def observe_member(b, s, out, p, sc, task):
    """Observation, metrics and potential of formation b right after a reset."""
    n = s.l.shape[1]
    geo = np.empty(n + 2)
    init_geometry(s.y[b], s.l[b], geo)
    _observe(b, s, out, p, sc, task, 0.0, geo)
    s.potential[b] = _potential(b, s, out, p, sc, task, n)
    _check_waypoints(b, s, p, task, 0.0, sc)
    for k in range(out.terms.shape[1]):
        out.terms[b, k] = 0.0
    out.success[b] = False
    out.failures[b] = 0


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
    mode: halo.UnstableMode  # the unstable mode's coordinate along the reference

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
        acc = np.zeros((2, 3))
        mode = halo.l2_unstable_mode(x_e)
        for arr in (s, acc, mode.vectors):
            arr.setflags(write=False)  # read-only, as the halo's (cached) samples
        return Reference(s, acc, 1.0, False, f"L2 equilibrium x_e = {x_e:.3e}", mode)
    if o.reference == "family":
        orbit = halo.halo_orbit(o.az_km, o.family)
        label = f"{o.family} halo A_z = {o.az_km:g} km"
    else:
        orbit = halo.paper_orbit(o.reference)
        label = o.reference
    ref = halo.reference_halo(orbit)
    return Reference(np.ascontiguousarray(ref.states), np.ascontiguousarray(ref.accelerations),
                     float(ref.period), True, label, ref.unstable_mode)


def reference_key(cfg: ScenarioConfig, reference: Reference) -> tuple:
    """The key :mod:`~tether_gym.physics.stationkeeping` names ``cfg.orbit``'s reference by."""
    o = cfg.orbit
    if o.reference == "l2_point":
        return ("point", float(reference.states[0, 0]))
    name = f"family:{o.family}@{o.az_km}" if o.reference == "family" else o.reference
    return ("halo", name, float(reference.period))


def _hold_gains(cfg: ScenarioConfig, reference: Reference, dt: float, fmax: float
                ) -> np.ndarray:
    """The station-keeping loop's gains (M, 3, 6) with thrust_command 'hold' (else zeros)."""
    if cfg.actuators.thrust_command != "hold" or fmax <= 0.0:
        return _read_only(np.zeros((1, 3, 6)))
    gains, _ = stationkeeping.periodic_lqr_gains(
        reference_key(cfg, reference), dt, 1.0 / units.km_to_nd(HOLD_POSITION_SCALE_KM) ** 2,
        1.0 / units.m_s_to_nd(HOLD_VELOCITY_SCALE_M_S) ** 2, 1.0 / (HOLD_THRUST_SHARE * fmax) ** 2)
    return _read_only(np.ascontiguousarray(gains))


@dataclass(frozen=True, eq=False)
class EnvParams:
    """Everything a scenario's batch derives from its config, as gymnax's ``EnvParams``.

    Built by :func:`env_params`, a pure (cached) function of the :class:`ScenarioConfig`:
    :class:`FormationBatch` takes its numbers from here, and so do the policies that need the
    control interval, the masses, the schedule or the observation's scales, without building a
    batch.  Immutable: the dataclass is frozen and every array in it is read-only.  Two
    instances are equal when all their fields are (arrays element by element); not hashable
    (the config is the key).

    Attributes:
        n_tethers: N.
        model: the equation model of ``physics.equations`` (``eom._equation_model``).
        sub_masses_kg: (N,) nominal subsatellite masses [kg].
        total_mass_kg: parent plus subsatellites [kg].
        nominal_mass_ratios: (N,) m_i/m.
        l0: (N,) initial tether lengths [eps*ell].
        reference: the parent's :class:`Reference`.
        control_interval_days: [days]; dt: the same [tau].
        horizon_steps: control steps per episode (:func:`horizon_steps`).
        params: the kernel's :class:`Params`.
        task: the kernel's :class:`TaskArrays` (the schedule and the reference's samples).
        obs_scales: the observation's :class:`~.observation.ObsScales`.
        obs_size: D; obs_low, obs_high: (D,) float32 bounds of every observation.
        action_size: A = N + 3 (reels, thrust), plus 1 with spin_pump_command 'action' (the
            pump's depth, last).
    """

    n_tethers: int
    model: int
    sub_masses_kg: np.ndarray
    total_mass_kg: float
    nominal_mass_ratios: np.ndarray
    l0: np.ndarray
    reference: Reference
    control_interval_days: float
    dt: float
    horizon_steps: int
    params: Params
    task: TaskArrays
    obs_scales: ob.ObsScales
    obs_size: int
    obs_low: np.ndarray
    obs_high: np.ndarray
    action_size: int

    def __eq__(self, other) -> bool:
        if not isinstance(other, EnvParams):
            return NotImplemented
        return self is other or _equal(self, other)

    __hash__ = None  # equal instances must hash equal: not hashable, as arrays are not

    def schedule_m(self, steps) -> tuple[np.ndarray, np.ndarray]:
        """(scheduled lengths, next waypoint's lengths) [m], each (..., N), at these steps,
        evaluated by the kernel's own schedule at steps x dt [tau]."""
        steps = np.asarray(steps)
        flat = steps.reshape(-1)
        n = self.n_tethers
        sched = np.empty((flat.size, n))
        target = np.empty((flat.size, n))
        for j, k in enumerate(flat.tolist()):
            waypoint_lengths(self.task.wt, self.task.wl, self.params.interp, k * self.dt, sched[j],
                             target[j])
        shape = (*steps.shape, n)
        return (units.nd_to_m(sched).reshape(shape), units.nd_to_m(target).reshape(shape))

    def observation_decoder(self) -> ob.ObservationDecoder:
        """The inverse of the scenario's observation encoding (SI units)."""
        return ob.ObservationDecoder.from_params(self)


def _equal(a, b) -> bool:
    """a == b, arrays element by element, tuples and dataclasses field by field."""
    if a is b:
        return True
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.dtype == b.dtype
                and np.array_equal(a, b))
    if type(a) is not type(b):
        return False
    if isinstance(a, tuple):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if is_dataclass(a):
        return all(_equal(getattr(a, f.name), getattr(b, f.name)) for f in fields(a))
    return bool(a == b)


def _read_only(a) -> np.ndarray:
    a.setflags(write=False)
    return a


@functools.lru_cache(maxsize=64)
def env_params(cfg: ScenarioConfig) -> EnvParams:
    """The :class:`EnvParams` of a scenario: a pure function of ``cfg`` (cached, so equal
    configs share one instance; :class:`ScenarioConfig` is frozen and hashable).

    The reference is built here (:func:`build_reference`; a halo's correction and samples are
    cached by :mod:`tether_gym.physics.halo`); no batch is built and no formation is flown.
    """
    n = cfg.n_tethers
    f, task, act, rw, sc, term, ph = (cfg.formation, cfg.task, cfg.actuators, cfg.reward,
                                      cfg.success, cfg.termination, cfg.physics)
    model = eom._equation_model(ph.equations)
    masses = _read_only(np.asarray(f.sub_masses_kg, dtype=np.float64))
    total_mass_kg = f.parent_mass_kg + float(masses.sum())
    nominal_mass_ratios = _read_only(masses / total_mass_kg)
    l0 = _read_only(units.m_to_nd(np.asarray(f.tether_length_m, dtype=np.float64)))
    reference = build_reference(cfg, l0, nominal_mass_ratios)
    dt = units.days_to_tau(task.control_interval_days)
    n_steps = horizon_steps(task)
    # schedule
    wt = units.days_to_tau(np.array([t for t, _ in task.length_schedule]))
    wl = units.m_to_nd(np.array([ls for _, ls in task.length_schedule], dtype=float))
    jumps = np.abs(np.diff(wl, axis=0)).max(axis=0) if len(wl) > 1 else 0.0
    lscale = np.maximum(jumps, 0.1 * wl.max(axis=0))
    spin_hi = max(abs(f.spin_nmean), task.target_spin_nmean)
    if cfg.randomization.spin_range_nmean is not None:
        spin_hi = max(spin_hi, *map(abs, cfg.randomization.spin_range_nmean))
    l_ref = float(max(l0.max(), wl.max()))
    accel_in = (act.max_reel_accel_m_s2 if act.max_reel_inward_accel_m_s2 is None
                else act.max_reel_inward_accel_m_s2)
    target_range = act.target_range
    params = Params(
        dt=dt, horizon=n_steps,
        interp=1 if task.interpolation == "exponential" else 0,
        vmax=units.m_s_to_nd(act.max_reel_rate_m_s),
        accel_out=units.m_s2_to_nd(act.max_reel_accel_m_s2),
        accel_in=units.m_s2_to_nd(accel_in),
        fmax=units.force_newton_to_nd(act.max_thrust_newton, total_mass_kg),
        lmin=units.m_to_nd(act.min_tether_length_m),
        lmax=units.m_to_nd(act.max_tether_length_m),
        governor=bool(act.reel_governor),
        governor_min_tension_newton=act.governor_min_tension_newton,
        governor_max_ratio=(float(act.governor_max_length_ratio)
                            if act.reel_governor and act.governor_max_length_ratio
                            else 0.0),
        governor_reel_in_pace=(float(act.governor_reel_in_pace)
                               if act.reel_governor and act.governor_reel_in_pace
                               else 0.0),
        governor_payout_pace=(float(act.governor_payout_pace)
                              if act.reel_governor and act.governor_payout_pace else 0.0),
        reel_target=act.reel_command in ("target", "schedule"),
        target_schedule=act.reel_command == "schedule",
        target_log_span=math.log(act.reel_target_span),
        target_lo=units.m_to_nd(target_range[0]), target_hi=units.m_to_nd(target_range[1]),
        target_time=units.days_to_tau(act.reel_target_time_days),
        target_log=act.reel_target_scale == "log",
        thrust_line=act.thrust_frame == "tether_line",
        thrust_hold=act.thrust_command == "hold",
        residual_share=float(act.thrust_residual_share),
        pump=bool(act.spin_pump), pump_command=bool(act.spin_pump and
                                                     act.spin_pump_command == "action"),
        pump_depth=float(act.spin_pump_depth),
        pump_spacing_gain=float(act.spin_pump_spacing_gain),
        pump_tension_share=float(act.spin_pump_tension_share),
        pump_fade_end=n_steps * dt - units.days_to_tau(act.spin_pump_settle_days),
        pump_fade_window=max(units.days_to_tau(act.spin_pump_closeout_days
                                               - act.spin_pump_settle_days), 1e-12),
        spacing_gain=(float(act.governor_spacing_gain)
                      if act.reel_governor and not act.spin_pump and cfg.n_tethers == 2
                      else 0.0),
        srp_on=bool(cfg.srp.srp_enabled),
        period=float(reference.period), has_phase=bool(reference.has_phase),
        t_ref0=-cfg.orbit.start_phase * float(reference.period),
        target_spin_nmean=task.target_spin_nmean, total_mass_kg=total_mass_kg,
        success_bonus=rw.success_bonus, quality_budget=rw.quality_budget,
        potential_budget=rw.potential_budget, final_length_budget=rw.final_length_budget,
        waypoint_budget=rw.waypoint_budget,
        termination_penalty=rw.termination_penalty,
        w_spin=rw.spin_weight, w_floor=rw.spin_floor_weight,
        spin_floor_nmean=rw.spin_floor_nmean,
        w_plane=rw.plane_weight, plane_scale_deg=rw.plane_scale_deg,
        w_config=rw.config_weight, spacing_scale_deg=rw.spacing_scale_deg,
        w_halo=rw.halo_weight, halo_scale_km=rw.halo_scale_km,
        mode_scale_km=rw.halo_mode_scale_km,
        w_length=rw.length_weight, length_scale_m=rw.length_scale_m,
        w_thrust=rw.thrust_weight, w_reel=rw.reel_power_weight,
        w_limit=rw.reel_limit_weight, w_momentum=rw.momentum_weight,
        length_tol_m=sc.length_tolerance_m, length_tol_frac=sc.length_tolerance_fraction,
        max_phi_deg=sc.max_phi_deviation_deg, max_spacing_deg=sc.max_spacing_error_deg,
        min_final_spin_nmean=sc.min_final_spin_nmean, max_halo_km=sc.halo_tolerance_km,
        slack_tension_newton=term.slack_tension_newton, min_separation_m=term.min_separation_m,
        halo_limit_km=term.max_halo_deviation_km,
        rtol=ph.rtol, atol=ph.atol, max_steps=int(ph.max_steps_per_interval),
    )
    task_arrays = TaskArrays(wt=_read_only(wt), wl=_read_only(wl),
                             ref_states=np.ascontiguousarray(reference.states),
                             ref_acc=np.ascontiguousarray(reference.accelerations),
                             ref_mode=np.ascontiguousarray(reference.mode.vectors),
                             hold_gains=_hold_gains(cfg, reference, dt, params.fmax))
    # nominal tension per unit m_i of a tether along x: l ((theta'+1)^2 + 8) (U_xx = 9)
    obs_scales = ob.ObsScales(
        pos_den=max(1.0, math.asinh(term.max_halo_deviation_km / ob.OBS_POS_SMALL_KM)),
        vel_den=math.asinh(ob.OBS_VEL_MAX_M_S / ob.OBS_VEL_SMALL_M_S),
        spin_scale=max(spin_hi, 1.0), tension_ref=l_ref * ((spin_hi + 1.0) ** 2 + 8.0),
        vmax=units.m_s_to_nd(act.max_reel_rate_m_s), lscale=_read_only(lscale),
        horizon=n_steps)
    obs_low, obs_high = ob.observation_bounds(obs_scales, n, act.min_tether_length_m,
                                              act.max_tether_length_m)
    return EnvParams(
        n_tethers=n, model=model, sub_masses_kg=masses, total_mass_kg=total_mass_kg,
        nominal_mass_ratios=nominal_mass_ratios, l0=l0, reference=reference,
        control_interval_days=float(task.control_interval_days), dt=dt, horizon_steps=n_steps,
        params=params, task=task_arrays, obs_scales=obs_scales,
        obs_size=ob.observation_size(n), obs_low=_read_only(obs_low),
        obs_high=_read_only(obs_high), action_size=n + 3 + (1 if params.pump_command else 0))


class FormationBatch:
    """B formations of one scenario, advanced together by the compiled kernel.

    Args:
        cfg: the validated scenario.
        num: B >= 1.
        parallel: threads over formations (None: when B >= 64).  Results do not depend on it.

    Attributes:
        env_params: the scenario's :class:`EnvParams` (:func:`env_params`); its fields are
            also attributes of the batch (``params``: the kernel's :class:`Params`, ``task``:
            its :class:`TaskArrays`, ``obs_scales``, ``reference``, ``dt``, ``l0``, ...).
        state: the :class:`BatchState`; output: the :class:`BatchOutput` of the last step or
            reset.
    """

    def __init__(self, cfg: ScenarioConfig, num: int, parallel: bool | None = None):
        if int(num) != num or num < 1:
            raise ValueError(f"num must be an integer >= 1, got {num!r}")
        self.cfg = cfg
        self.num = int(num)
        self.parallel = self.num >= PARALLEL_MIN_BATCH if parallel is None else bool(parallel)
        ep = env_params(cfg)
        self.env_params = ep
        n = ep.n_tethers
        self.n_tethers = n
        self.model = ep.model
        self.total_mass_kg = ep.total_mass_kg
        self.nominal_mass_ratios = ep.nominal_mass_ratios
        self.l0 = ep.l0
        self.reference = ep.reference
        self.dt = ep.dt
        self.horizon_steps = ep.horizon_steps
        self.params = ep.params
        self.task = ep.task
        self.obs_scales = ep.obs_scales
        self.obs_size = ep.obs_size
        self.obs_low, self.obs_high = ep.obs_low, ep.obs_high
        self.action_size = ep.action_size
        B = self.num
        self.state = BatchState(
            y=np.zeros((B, 6 + 6 * n)), l=np.tile(self.l0, (B, 1)), ld=np.zeros((B, n)),
            ldd=np.zeros((B, n)), steps=np.zeros(B, dtype=np.int64), hs=-np.ones(B),
            mu=np.tile(self.nominal_mass_ratios, (B, 1)), dv=np.zeros(B),
            tens=np.zeros((B, n)), tens_min=np.zeros((B, n)), ep=np.zeros((B, EP_SIZE)),
            potential=np.zeros(B), wp_next=np.ones(B, dtype=np.int64),
            wp_fail=np.zeros(B, dtype=np.int64), governed=np.zeros(B, dtype=np.bool_),
            srp=np.zeros((B, n + 1)), lfac=np.ones((B, n)))
        self.output = BatchOutput(
            obs=np.zeros((B, self.obs_size), dtype=np.float32),
            terms=np.zeros((B, len(REWARD_TERMS))), metrics=np.zeros((B, len(METRICS))),
            tm=np.zeros((B, len(TETHER_METRICS), n)), reason=np.zeros(B, dtype=np.int64),
            success=np.zeros(B, dtype=np.bool_), failures=np.zeros(B, dtype=np.int64))
        self._active = np.ones(B, dtype=np.bool_)
        self._kernel = step_batch if self.parallel else step_batch_serial
        # goal-conditioned episodes (cfg.goal): the members' goals, budgets and the goal
        # reward's memory, kept here in SI (tether_gym.envs.goal)
        self.goal_on = bool(cfg.goal.goal_enabled)
        self.goal_dim = n + 1
        self.goal_desired = np.zeros((B, n + 1))
        self.goal_achieved = np.zeros((B, n + 1))
        self.goal_previous = np.zeros((B, n + 1))
        self.goal_steps = np.full(B, self.horizon_steps, dtype=np.int64)
        self.goal_held = np.ones(B, dtype=np.bool_)
        self.goal_at_end = np.zeros(B, dtype=np.bool_)
        self.goals: list = [None] * B
        self._g_factor = _mean_g_factor(self.reference) if self.goal_on else 1.0
        self._entry = None  # the kernel's compiled entry point, once known

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_entry"] = None  # a compiled entry point does not pickle; found again on use
        return state

    # -- views used by the envs, replay and the agents --------------------------------------
    @property
    def y(self) -> np.ndarray:
        return self.state.y

    @property
    def l(self) -> np.ndarray:  # noqa: E743 (the paper's symbol)
        return self.state.l

    @property
    def ld(self) -> np.ndarray:
        return self.state.ld

    @property
    def tens(self) -> np.ndarray:
        return self.state.tens

    @property
    def steps(self) -> np.ndarray:
        return self.state.steps

    @property
    def obs(self) -> np.ndarray:
        return self.output.obs

    @property
    def terms(self) -> np.ndarray:
        return self.output.terms

    @property
    def reason(self) -> np.ndarray:
        return self.output.reason

    @property
    def wt(self) -> np.ndarray:
        return self.task.wt

    @property
    def wl(self) -> np.ndarray:
        return self.task.wl

    @property
    def lscale(self) -> np.ndarray:
        return self.obs_scales.lscale

    def schedule_m(self, steps) -> tuple[np.ndarray, np.ndarray]:
        """(scheduled lengths, next waypoint's lengths) [m], each (..., N), at these steps
        (:meth:`EnvParams.schedule_m`)."""
        return self.env_params.schedule_m(steps)

    def observation_decoder(self) -> ob.ObservationDecoder:
        """The inverse of this batch's observation encoding (SI units)
        (:meth:`EnvParams.observation_decoder`)."""
        _refuse_goal_decoding(self.cfg)
        return self.env_params.observation_decoder()

    # -- reset ---------------------------------------------------------------------------
    def randomization_for(self, options: Mapping | None) -> RandomizationConfig:
        """The scenario's randomisation with one episode's ``options`` applied (validated)."""
        base = self.cfg.randomization
        if options and isinstance(options, Mapping):  # the goal's (goal.check_options)
            options = {k: v for k, v in options.items() if k not in goal_mod.GOAL_OPTIONS}
        if not options:
            return base
        if not isinstance(options, Mapping):
            raise ValueError(f"options must be a dict of randomization keys, got {options!r}")
        settings = RandomizationConfig.settings()
        values = {}
        for key, value in options.items():
            if key in settings and settings[key]["kind"] == "range" \
                    and isinstance(value, int | float) and not isinstance(value, bool):
                value = (value, value)  # a single number fixes the value for this episode
            values[key] = value
        return with_options(base, values, prefix="options", what="reset option")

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
        sr = cfg.srp
        # drawn last and only when used, so scenarios without it keep their streams
        u_area = (rng.uniform(-1.0, 1.0, n + 1) if sr.srp_enabled and rz.srp_area_spread > 0.0
                  else np.zeros(n + 1))
        spin = f.spin_nmean
        if rz.spin_range_nmean is not None:
            lo, hi = rz.spin_range_nmean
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
        theta_dot = spin + rz.theta_rate_noise_nmean * u_thd
        phi_dot = np.asarray(f.phi_rate_nmean) + rz.phi_rate_noise_nmean * u_phd
        l = self.l0.copy()
        lfac = np.ones(n)
        goal = None
        if self.goal_on:
            # drawn last, so the stream of the draws above is the scenario's
            if options and "goal_lengths_m" in options:
                goal = goal_mod.from_options(options, cfg, float(spin), self._g_factor)
            else:
                goal = goal_mod.draw(rng, cfg, float(spin), self._g_factor)
            l = units.m_to_nd(goal.start_m)
            lfac = l / self.task.wl[0]
        ld = np.zeros(n)
        u, ud = eom.unit_vectors(theta, phi, theta_dot, phi_dot)
        # the formation's centre of mass starts on the reference (plus the injection error)
        ref = np.empty(6)
        halo.hermite_reference_state(self.reference.states, self.reference.accelerations,
                                     self.reference.period, -self.params.t_ref0, ref)
        com_pos = (mu[:, None] * l[:, None] * u).sum(axis=0)
        com_vel = (mu[:, None] * (l[:, None] * ud + ld[:, None] * u)).sum(axis=0)
        parent = ref.copy()
        parent[:3] += units.km_to_nd(rz.injection_position_km * u_pos) - com_pos
        parent[3:] += units.m_s_to_nd(rz.injection_velocity_m_s * u_vel) - com_vel
        y = np.concatenate([parent, np.concatenate([u, ud], axis=1).ravel()])
        srp_acc = np.zeros(n + 1)
        if sr.srp_enabled:
            areas = np.array([sr.parent_area_m2, *sr.sub_areas_m2]) \
                * (1.0 + rz.srp_area_spread * u_area)
            masses = self.total_mass_kg * np.array([1.0 - mu.sum(), *mu])
            srp_acc = srp.to_nd(srp.accelerations_m_s2(
                areas, masses, [sr.parent_reflectivity, *sr.sub_reflectivity],
                sr.solar_pressure_n_m2))
        fp0, fsub0 = (srp.rhs_forces if sr.srp_include_mean else srp.differential_forces)(
            srp_acc[0], srp_acc[1:], mu)
        tens = np.empty(n)
        status = _tensions_now(y, l, ld, mu, self.model, tens, fp0, fsub0)
        if status != 0 or not np.all(np.isfinite(tens)):
            raise FloatingPointError(f"the initial state of the scenario is not finite "
                                     f"(status {status}); check the formation settings")
        st = self.state
        st.y[b] = y
        st.l[b] = l
        st.ld[b] = ld
        st.ldd[b] = 0.0
        st.steps[b] = 0
        st.hs[b] = -1.0
        st.mu[b] = mu
        st.dv[b] = 0.0
        st.tens[b] = tens
        st.tens_min[b] = tens
        st.ep[b] = (0.0, math.inf, 0.0, 0.0, math.inf)
        st.wp_next[b] = 1
        st.wp_fail[b] = 0
        st.governed[b] = False
        st.srp[b, 0] = fp0[0]
        st.srp[b, 1:] = fsub0[:, 0]
        st.lfac[b] = lfac
        self.output.reason[b] = REASON_NONE
        observe_member(b, st, self.output, self.params, self.obs_scales, self.task)
        if goal is not None:
            self.goals[b] = goal
            self.goal_desired[b, :n] = goal.lengths_m
            self.goal_desired[b, n] = goal.spin_nmean
            self.goal_steps[b] = max(1, int(round(goal.budget_days
                                                  / cfg.task.control_interval_days)))
            ag = _f32(self._achieved(np.array([b])))
            self.goal_achieved[b] = ag[0]
            self.goal_previous[b] = ag[0]
            self.goal_held[b] = True
            self.goal_at_end[b] = False
            self.output.obs[b, -1] = 1.0

    # -- step ----------------------------------------------------------------------------
    def step(self, actions: np.ndarray, active: np.ndarray | None = None) -> None:
        """Advance the active formations one control interval (actions (B, A) float64,
        A = :attr:`EnvParams.action_size`)."""
        act = self._active if active is None else active
        self._step_kernel(actions, act)
        if self.goal_on:
            self._after_step(act)

    def _step_kernel(self, actions: np.ndarray, active: np.ndarray) -> None:
        args = (active, actions, self.state, self.output,
                self.params, self.obs_scales, self.task, self.model)
        if self._entry is not None and actions.dtype == np.float64 \
                and actions.flags.c_contiguous and args[0].dtype == np.bool_ \
                and args[0].flags.c_contiguous:
            # the compiled specialisation itself: numba's dispatcher spends ~8 us a call
            # resolving the types of the named tuples, which never change for a batch
            self._entry(*args)
            return
        self._kernel(*args)
        if self._entry is None:
            sig = tuple(numba.typeof(a) for a in args)
            cres = self._kernel.overloads.get(sig)
            self._entry = cres.entry_point if cres is not None else None

    def _after_step(self, active: np.ndarray) -> None:
        """Goal-conditioned episodes: the goal's reward terms, success and time left of the
        formations just stepped (:mod:`tether_gym.envs.goal`)."""
        idx = np.flatnonzero(active)
        if idx.size == 0:
            return
        out = self.output
        c = self.cfg
        n = self.n_tethers
        # the goals as the observation gives them (float32): compute_reward, fed the
        # observation's goals and this info, then repeats these operations exactly
        ag = _f32(self._achieved(idx))
        prev = self.goal_achieved[idx].copy()
        ok = out.reason[idx] == REASON_NONE
        m = out.metrics[idx]
        held = (ok & (m[:, M_EP_PHI] <= c.success.max_phi_deviation_deg)
                & (m[:, M_EP_SPACING] <= c.success.max_spacing_error_deg)
                & (m[:, M_EP_HALO] <= c.success.halo_tolerance_km))
        steps = self.state.steps[idx]
        at_end = ok & (steps >= self.goal_steps[idx])
        dg = _f32(self.goal_desired[idx])
        shaping, final, bonus = goal_mod.goal_terms(ag, dg, prev, held, at_end,
                                                    self.goal_steps[idx], c)
        out.terms[idx, R_POTENTIAL] = shaping
        out.terms[idx, R_FINAL] = final
        out.terms[idx, R_SUCCESS] = bonus
        ended = at_end | ~ok
        lengths_ok = np.all(np.abs(ag[:, :n] - dg[:, :n]) <= goal_mod.length_tolerance_m(
            dg[:, :n], c.success.length_tolerance_m, c.success.length_tolerance_fraction),
            axis=1)
        mask = np.zeros(idx.size, dtype=np.int64)
        mask |= np.where(ok, 0, FAIL_ENDED)
        mask |= np.where(lengths_ok, 0, FAIL_FINAL)
        spin_ok = goal_mod.spin_within_tolerance(ag, dg, c)
        mask |= np.where(spin_ok, 0, FAIL_SPIN)
        mask |= np.where(m[:, M_EP_PHI] <= c.success.max_phi_deviation_deg, 0, FAIL_PLANE)
        mask |= np.where(m[:, M_EP_SPACING] <= c.success.max_spacing_error_deg, 0,
                         FAIL_SPACING)
        mask |= np.where(m[:, M_EP_HALO] <= c.success.halo_tolerance_km, 0, FAIL_HALO)
        out.failures[idx] = np.where(ended, mask, 0)
        out.success[idx] = ended & (mask == 0)
        self.goal_previous[idx] = prev
        self.goal_achieved[idx] = ag
        self.goal_held[idx] = held
        self.goal_at_end[idx] = at_end
        out.obs[idx, -1] = np.maximum(0.0, 1.0 - steps / self.goal_steps[idx]).astype(
            np.float32)

    def _achieved(self, idx: np.ndarray) -> np.ndarray:
        """The achieved goals (len(idx), N+1) [m, n]: the tether lengths and the mean spin."""
        out = self.output
        return np.concatenate([out.tm[idx, T_LENGTH, :], out.metrics[idx, M_SPIN][:, None]],
                              axis=1)

    @property
    def truncated(self) -> np.ndarray:
        if self.goal_on:
            return self.state.steps >= self.goal_steps
        return self.state.steps >= self.horizon_steps

    def costs(self, metrics: np.ndarray) -> np.ndarray:
        """The cost terms (B, 3) (:data:`COST_KEYS`, 0 or 1) of metrics rows (B, len(METRICS))."""
        c = self.cfg
        return np.stack([
            metrics[:, M_MIN_TENSION] < c.actuators.governor_min_tension_newton,
            metrics[:, M_SEP] < c.termination.min_separation_m,
            metrics[:, M_HALO_KM] > c.success.halo_tolerance_km], axis=1).astype(np.float64)

    def info(self, b: int) -> dict:
        """The info dict of formation b (SI metrics, reward terms, costs, success,
        termination)."""
        out = self.output
        info = dict(zip(REWARD_KEYS, out.terms[b].tolist(), strict=True))
        info.update(zip(METRICS, out.metrics[b].tolist(), strict=True))
        cost = self.costs(out.metrics[b:b + 1])[0]
        info.update(zip(COST_KEYS, cost.tolist(), strict=True))
        info["cost"] = float(cost.sum())
        info.update(zip(TETHER_METRICS, out.tm[b].copy(), strict=True))
        reason = TERMINATION_REASONS[out.reason[b]]
        info["termination_reason"] = reason
        info["is_success"] = bool(out.success[b])
        info["success_failures"] = failure_text(int(out.failures[b]), reason)
        if self.goal_on:
            info.update(self.goal_info(np.array([b]), scalar=True))
        return info

    def goal_info(self, idx: np.ndarray, scalar: bool = False) -> dict:
        """The goal's info keys of members idx: what compute_reward needs
        (:data:`goal.GOAL_INFO_KEYS`) and the goal in SI for replays and evaluations."""
        n = self.n_tethers
        dt_days = self.cfg.task.control_interval_days
        d = {
            "previous_achieved_goal": self.goal_previous[idx].copy(),
            "goal_constraints_held": self.goal_held[idx].copy(),
            "goal_at_end": self.goal_at_end[idx].copy(),
            "goal_budget_steps": self.goal_steps[idx].copy(),
            "goal_reached": goal_mod.in_tolerance(self.goal_achieved[idx],
                                                  _f32(self.goal_desired[idx]), self.cfg)
            & self.goal_held[idx],
            "goal_lengths_m": self.goal_desired[idx, :n].copy(),
            "goal_spin_nmean": self.goal_desired[idx, n].copy(),
            "goal_budget_days": self.goal_steps[idx] * dt_days,
            "goal_kind": np.array([self.goals[i].kind if self.goals[i] is not None else ""
                                   for i in idx.tolist()], dtype=object),
        }
        if scalar:
            d = {k: v[0] for k, v in d.items()}
            for k in ("goal_constraints_held", "goal_at_end", "goal_reached"):
                d[k] = bool(d[k])
            for k in ("goal_budget_steps",):
                d[k] = int(d[k])
            for k in ("goal_spin_nmean", "goal_budget_days"):
                d[k] = float(d[k])
            d["goal_kind"] = str(d["goal_kind"])
        return d

    def goal_observation(self, idx: np.ndarray, flat: bool):
        """The goal-conditioned observation of members idx: Gymnasium's goal dict (each
        (len(idx), ...)) or the flat array (the observation, then goal.encode_flat)."""
        obs = self.output.obs[idx]
        ag = self.goal_achieved[idx]
        dg = self.goal_desired[idx]
        if flat:
            start = np.array([self.goals[i].start_m for i in idx.tolist()])
            return np.concatenate([obs, goal_mod.encode_flat(ag, dg, start, self.cfg)], axis=1)
        return {"observation": obs.copy(), "achieved_goal": ag.astype(np.float32),
                "desired_goal": dg.astype(np.float32)}

    def thrust_action(self, force_newton) -> np.ndarray:
        """Action components for a parent thrust [N] (3,) in the rotating frame."""
        return np.asarray(force_newton, dtype=float) / self.cfg.actuators.max_thrust_newton

    def reel_action(self, rate_m_s) -> np.ndarray:
        """Action components (N,) that command reel rates [m/s] (N,) from formation 0's
        present state (:func:`reel_actions`: with target reels the action asks for the
        length the servo's rate reaches)."""
        t_days = float(units.tau_to_days(self.state.steps[0] * self.dt))
        return reel_actions(self.cfg, np.asarray(rate_m_s, dtype=float)[None],
                            units.nd_to_m(self.state.l[:1]), np.array([t_days]),
                            self.state.lfac[:1])[0]


def _refuse_goal_decoding(cfg: ScenarioConfig) -> None:
    """The decoder rebuilds the task's schedule and time from the scenario: a goal episode's
    schedule is its start and its time is the share of its budget, which only the episode
    knows."""
    if cfg.goal.goal_enabled:
        raise ValueError(f"the observation decoder does not apply to the goal-conditioned "
                         f"scenario {cfg.name!r}: read the lengths and the spin from "
                         "achieved_goal, the goal from desired_goal and the budget from "
                         "info['goal_budget_days']")


def _f32(x: np.ndarray) -> np.ndarray:
    """x rounded to float32, as float64."""
    return np.asarray(x, dtype=np.float32).astype(np.float64)


def _mean_g_factor(reference: Reference) -> float:
    """The time mean of (U_xx - U_yy)/12 along the reference (1 at the L2 point's): the
    factor on the tidal pumping's gain (physics.pumping.orbit_g_factor)."""
    states = reference.states[:-1] if reference.has_phase else reference.states[:1]
    g = np.empty(len(states))
    for k, r in enumerate(states):
        grad = halo.hill_jacobian(np.r_[r[:3], 0.0, 0.0, 0.0])[3:6, 0:3]
        g[k] = grad[0, 0] - grad[1, 1]
    return float(g.mean() / 12.0)


def reel_actions(cfg: ScenarioConfig, rate_m_s, length_m, t_days, lfac=None) -> np.ndarray:
    """The reel actions (B, N) that command reel rates ``rate_m_s`` [m/s] (B, N) of tethers of
    ``length_m`` [m] (B, N) at times ``t_days`` (B,), in the scenario's reel command
    (``actuators.reel_command``): ``rate``, the rate over max_reel_rate_m_s (not clipped);
    ``target`` and ``schedule``, the target l + rate x reel_target_time_days (the servo's
    rate toward it, the rate clipped to the limit) as an action, clipped to [-1, 1]."""
    act = cfg.actuators
    rate = np.asarray(rate_m_s, dtype=float)
    if act.reel_command == "rate":
        return rate / act.max_reel_rate_m_s
    rate = np.clip(rate, -act.max_reel_rate_m_s, act.max_reel_rate_m_s)
    target = np.asarray(length_m, dtype=float) + rate * act.reel_target_time_days \
        * units.SECONDS_PER_DAY
    if act.reel_command == "target":
        return act.action_of_target(target)
    sched = scheduled_length_m(cfg, np.asarray(t_days, dtype=float)
                               + cfg.task.control_interval_days)
    if lfac is not None:  # each formation's scale of the schedule (goal episodes: its start)
        sched = sched * np.asarray(lfac, dtype=float)
    return act.action_of_target(target, sched)


def scheduled_length_m(cfg: ScenarioConfig, t_days) -> np.ndarray:
    """The task's scheduled lengths [m] (B, N) at times ``t_days`` (B,): the kernel's
    schedule (Eq. 26 or 27 over each leg, held after the last waypoint)."""
    task = cfg.task
    wt = np.array([t for t, _ in task.length_schedule], dtype=float)
    wl = np.array([ls for _, ls in task.length_schedule], dtype=float)
    interp = 1 if task.interpolation == "exponential" else 0
    t = np.atleast_1d(np.asarray(t_days, dtype=float))
    out = np.empty((t.size, wl.shape[1]))
    nxt = np.empty(wl.shape[1])
    for j, tj in enumerate(t.tolist()):
        waypoint_lengths(wt, wl, interp, tj, out[j], nxt)
    return out
