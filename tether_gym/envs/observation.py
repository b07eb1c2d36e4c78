"""The observation of the formation env, defined once: layout, scales, encoder and decoder.

Layout (``10 + 10 N`` float32 numbers, each of order one; tether block i starts at
``TETHER_BASE + OBS_PER_TETHER * i``):

==========  ===============================================  ==============================
index       quantity                                         encoding
==========  ===============================================  ==============================
0..2        parent position - reference at this phase [km]   asinh(d / 1 km) / pos_den
3..5        parent velocity - reference [m/s]                asinh(v / 1e-4) / asinh(1e4)
6, 7        sin, cos of the halo phase 2 pi (t - t_0)/T      (0, 1) at the L2 point
8           unstable-mode coordinate c [km] (below)          asinh(c / 1 km) / pos_den
+0, +1      sin theta_i, cos theta_i                         -
+2          spacing theta_{i+1} - theta_i - 2 pi/N, wrapped  / pi
+3          phi_i - 90 deg                                   / 90 deg
+4, +5      theta_i', phi_i' [n]                             asinh(rate / S)
+6          l_i - next waypoint's length [m]                 asinh(e / 1 m) / asinh(L_i / 1 m)
+7          l_i - scheduled length now [m]                   asinh(e / 1 m) / asinh(L_i / 1 m)
+8          l_i' [m/s]                                       / max reel rate
+9          tension T_i per unit m_i                         asinh(T / T_ref)
last        fraction of the horizon left                     1 -> 0
==========  ===============================================  ==============================

:class:`ObsScales` holds the scenario's scales (pos_den, S, L_i, T_ref, ...); the compiled
:func:`encode` writes one row from physical quantities and :class:`ObservationDecoder` inverts
it, both from the same scales.

The unstable-mode coordinate c = w(t) . (centre of mass - reference) is the formation's
x-equivalent deviation along the reference's unstable Floquet mode
(:class:`tether_gym.physics.halo.UnstableMode`): the one combination of the six deviations
that grows on its own (x e every 24.5 d on the Genesis halo) and that the thruster must hold
near zero.  On the halo tasks it is, to metres, a linear function of the (un-scaled)
deviations 0..5 with phase-dependent weights; it is given explicitly so that a policy need not
learn that product.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from tether_gym.physics import units

OBS_HALO_POSITION = 0  # 3 components
OBS_HALO_VELOCITY = 3  # 3 components
OBS_PHASE_SIN = 6
OBS_PHASE_COS = 7
OBS_HALO_MODE = 8
TETHER_BASE = 9
OBS_PER_TETHER = 10
# offsets inside a tether block
T_SIN, T_COS, T_SPACING, T_PHI, T_THETA_RATE, T_PHI_RATE, T_ERR_TARGET, T_ERR_SCHED, T_RATE, \
    T_TENSION = range(OBS_PER_TETHER)

#: Scales of the halo deviation: asinh(d / small) / asinh(max / small).
OBS_POS_SMALL_KM = 1.0
OBS_VEL_SMALL_M_S = 1e-4
OBS_VEL_MAX_M_S = 1.0
#: Scale of the length errors: asinh(e / small) / asinh(L_i / small), so that the metre that
#: decides success (tolerances of 1 m to 2 %) is resolved on legs of 450 m to 40 km (a linear
#: e / L_i put 1 m at 0.002 of the retrieval's range, and from-scratch agents stopped 3-5 m
#: short of it).
OBS_LENGTH_SMALL_M = 1.0
#: Bound of the asinh-scaled components (asinh(x) = 50 at x ~ 2.6e21).
ASINH_BOUND = 50.0


def observation_size(n_tethers: int) -> int:
    """6 halo deviation + 2 phase + 1 unstable mode + 10 per tether + 1 horizon fraction."""
    return TETHER_BASE + OBS_PER_TETHER * n_tethers + 1


class ObsScales(NamedTuple):
    """The scales of one scenario's observation (nondimensional unless noted).

    pos_den: max(1, asinh(max_halo_deviation_km / 1 km)); vel_den: asinh(1 m/s / 1e-4 m/s);
    spin_scale: S [n], the largest spin of the scenario (>= 1); tension_ref: T_ref per unit
    m_i, l_max ((S+1)^2 + 8) (a tether along x in Hill's field, U_xx = 9 at L2); vmax: reel
    rate at action 1; lscale: (N,) L_i, the largest leg of the schedule (>= 10 % of the
    longest length); horizon: steps per episode.
    """

    pos_den: float
    vel_den: float
    spin_scale: float
    tension_ref: float
    vmax: float
    lscale: np.ndarray
    horizon: int


@njit(cache=True)
def encode(row, sc, dpos_km, dvel_m_s, mode_km, phase, has_phase, u, ud, spacing, err_target,
           err_sched, ld, tens, steps):
    """Write one observation row (float32) from physical quantities.

    dpos_km, dvel_m_s: (3,) parent minus reference [km, m/s]; mode_km: the unstable-mode
    coordinate [km]; phase [rad]; u, ud: (N, 3)
    tether unit vectors and their rates; spacing: (N,) wrapped spacing errors [rad];
    err_target, err_sched: (N,) l - target, l - schedule; ld: (N,) reel rates; tens: (N,)
    tensions per unit m_i (all nondimensional); steps: steps since the reset.
    """
    for c in range(3):
        row[OBS_HALO_POSITION + c] = math.asinh(dpos_km[c] / OBS_POS_SMALL_KM) / sc.pos_den
        row[OBS_HALO_VELOCITY + c] = math.asinh(dvel_m_s[c] / OBS_VEL_SMALL_M_S) / sc.vel_den
    row[OBS_HALO_MODE] = math.asinh(mode_km / OBS_POS_SMALL_KM) / sc.pos_den
    if has_phase:
        row[OBS_PHASE_SIN] = math.sin(phase)
        row[OBS_PHASE_COS] = math.cos(phase)
    else:
        row[OBS_PHASE_SIN] = 0.0
        row[OBS_PHASE_COS] = 1.0
    n = u.shape[0]
    for i in range(n):
        ux, uy, uz = u[i, 0], u[i, 1], u[i, 2]
        sp2 = max(ux * ux + uy * uy, 1e-24)
        sp = math.sqrt(sp2)
        thd = (ux * ud[i, 1] - uy * ud[i, 0]) / sp2
        phd = -ud[i, 2] / sp
        dphi = math.atan2(sp, uz) - 0.5 * math.pi
        base = TETHER_BASE + OBS_PER_TETHER * i
        row[base + T_SIN] = uy / sp
        row[base + T_COS] = ux / sp
        row[base + T_SPACING] = spacing[i] / math.pi
        row[base + T_PHI] = dphi / (0.5 * math.pi)
        row[base + T_THETA_RATE] = math.asinh(thd / sc.spin_scale)
        row[base + T_PHI_RATE] = math.asinh(phd / sc.spin_scale)
        small = OBS_LENGTH_SMALL_M / units.LENGTH_UNIT_M
        den = math.asinh(sc.lscale[i] / small)
        row[base + T_ERR_TARGET] = math.asinh(err_target[i] / small) / den
        row[base + T_ERR_SCHED] = math.asinh(err_sched[i] / small) / den
        row[base + T_RATE] = ld[i] / sc.vmax
        row[base + T_TENSION] = math.asinh(tens[i] / sc.tension_ref)
    row[row.shape[0] - 1] = 1.0 - steps / sc.horizon


def observation_bounds(sc: ObsScales, n_tethers: int, min_length_m: float,
                       max_length_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) float32 bounds that no observation of the scenario can leave.

    The asinh-scaled components are bounded by ASINH_BOUND (unreachable), the trigonometric and
    angle ones by 1, the length ones by asinh((l_max + l_min + L_i)/1 m)/asinh(L_i/1 m) (|e| <=
    l_max + l_min + L_i: the reel keeps l within a fraction of l_min of [l_min, l_max]) and
    the rate ones by 1 (reels never exceed the commanded rate; 1.01 for round-off).
    """
    n = n_tethers
    high = np.empty(observation_size(n))
    high[0:6] = ASINH_BOUND
    high[6:8] = 1.0
    high[OBS_HALO_MODE] = ASINH_BOUND
    lscale_m = units.nd_to_m(np.asarray(sc.lscale))
    for i in range(n):
        base = TETHER_BASE + OBS_PER_TETHER * i
        length_bound = (math.asinh((max_length_m + min_length_m + lscale_m[i])
                                   / OBS_LENGTH_SMALL_M)
                        / math.asinh(lscale_m[i] / OBS_LENGTH_SMALL_M))
        high[base:base + OBS_PER_TETHER] = (1.0, 1.0, 1.0, 1.0, ASINH_BOUND, ASINH_BOUND,
                                            length_bound, length_bound, 1.01, ASINH_BOUND)
    high[-1] = 1.0
    low = -high
    low[-1] = 0.0
    return low.astype(np.float32), high.astype(np.float32)


# ------------------------------------------------------------------------------------------
# decoding
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DecodedObservation:
    """An observation in SI units; leading shape (...) that of the observation, N tethers last.

    Attributes:
        steps: control steps since the reset (int64).
        time_days: time since the reset [days] (steps x control interval).
        horizon_fraction_left: the observation's last component (1 -> 0).
        halo_position_km: (..., 3) parent position minus the reference at the same phase [km].
        halo_velocity_m_s: (..., 3) parent velocity minus the reference [m/s].
        phase_rad: halo phase 2 pi (t - t_0)/T in (-pi, pi] (0 at the L2 point) [rad].
        halo_mode_km: unstable-mode coordinate c of the parent's deviation [km].
        theta_rad: (..., N) in-plane angles theta_i in (-pi, pi] [rad].
        spacing_error_rad: (..., N) theta_{i+1} - theta_i - 2 pi/N, wrapped [rad].
        phi_rad: (..., N) out-of-plane angles phi_i (pi/2 in the plane) [rad].
        theta_dot_nmean: (..., N) theta_i' [n] (units of the mean motion n = 1.99e-7 rad/s).
        phi_dot_nmean: (..., N) phi_i' [n].
        length_error_target_m: (..., N) l_i minus the next waypoint's length [m].
        length_error_schedule_m: (..., N) l_i minus the scheduled length now [m].
        length_rate_m_s: (..., N) reel rates l_i' [m/s].
        tension_per_mass_m_s2: (..., N) tension T_i / m_i [m/s^2].
        tension_newton: (..., N) tension [N] with the scenario's nominal masses (exact unless
            ``randomization.mass_ratio_range`` draws the masses).
        scheduled_length_m: (..., N) the schedule at this time [m].
        target_length_m: (..., N) the next waypoint's lengths [m].
        tether_length_m: (..., N) l_i = scheduled length + length_error_schedule_m [m].
    """

    steps: np.ndarray
    time_days: np.ndarray
    horizon_fraction_left: np.ndarray
    halo_position_km: np.ndarray
    halo_velocity_m_s: np.ndarray
    phase_rad: np.ndarray
    halo_mode_km: np.ndarray
    theta_rad: np.ndarray
    spacing_error_rad: np.ndarray
    phi_rad: np.ndarray
    theta_dot_nmean: np.ndarray
    phi_dot_nmean: np.ndarray
    length_error_target_m: np.ndarray
    length_error_schedule_m: np.ndarray
    length_rate_m_s: np.ndarray
    tension_per_mass_m_s2: np.ndarray
    tension_newton: np.ndarray
    scheduled_length_m: np.ndarray
    target_length_m: np.ndarray
    tether_length_m: np.ndarray

    @property
    def halo_deviation_km(self) -> np.ndarray:
        """|parent position - reference| [km]."""
        return np.linalg.norm(self.halo_position_km, axis=-1)

    @property
    def phi_deviation_deg(self) -> np.ndarray:
        """(..., N) phi_i - 90 deg [deg]."""
        return np.degrees(self.phi_rad) - 90.0

    @property
    def spacing_error_deg(self) -> np.ndarray:
        """(..., N) spacing error [deg]."""
        return np.degrees(self.spacing_error_rad)


class ObservationDecoder:
    """The inverse of :func:`encode` for one scenario, from the env's own scales.

    Built from a scenario's parameters by :meth:`from_params` (``core.env_params(cfg)``).

    Args:
        scales: the scenario's :class:`ObsScales` (``EnvParams.obs_scales``).
        schedule: a callable ``steps -> (scheduled lengths, next waypoint's lengths)`` [m],
            each (..., N) (``EnvParams.schedule_m``).
        control_interval_days: [days].
        sub_masses_kg: (N,) nominal subsatellite masses [kg].

    Attributes:
        spin_scale_nmean: S [n].
        length_scale_m: (N,) L_i [m].
        tension_ref_m_s2: T_ref per unit subsatellite mass [m/s^2].
        max_reel_rate_m_s: reel rate at action 1 [m/s].
        horizon_steps: control steps per episode.
        control_interval_days: [days].
    """

    def __init__(self, scales: ObsScales, schedule, control_interval_days: float,
                 sub_masses_kg):
        self.scales = scales
        self._schedule = schedule
        self._sub_masses_kg = np.asarray(sub_masses_kg, dtype=np.float64)
        self.n_tethers = self._sub_masses_kg.size
        self.obs_size = observation_size(self.n_tethers)
        self.spin_scale_nmean = float(scales.spin_scale)
        self.length_scale_m = np.asarray(units.nd_to_m(np.asarray(scales.lscale)),
                                         dtype=np.float64)
        self.tension_ref_m_s2 = float(scales.tension_ref) * units.ACCELERATION_UNIT_M_S2
        self.max_reel_rate_m_s = float(units.nd_to_m_s(scales.vmax))
        self.horizon_steps = int(scales.horizon)
        self.control_interval_days = float(control_interval_days)

    @classmethod
    def from_params(cls, params) -> ObservationDecoder:
        """The decoder of a scenario's :class:`~tether_gym.envs.core.EnvParams`."""
        return cls(params.obs_scales, params.schedule_m, params.control_interval_days,
                   params.sub_masses_kg)

    def steps(self, obs: np.ndarray) -> np.ndarray:
        """Control steps since the reset, from the horizon fraction left (exact: rounded)."""
        frac = np.asarray(obs, dtype=np.float64)[..., -1]
        return np.rint((1.0 - frac) * self.horizon_steps).astype(np.int64)

    def time_days(self, obs: np.ndarray) -> np.ndarray:
        """Time since the reset [days]: (1 - obs[..., -1]) x horizon, rounded to a step."""
        return self.steps(obs) * self.control_interval_days

    def schedule_m(self, steps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(scheduled lengths, next waypoint's lengths) [m], each (..., N), at these steps."""
        return self._schedule(steps)

    def _length_error(self, x: np.ndarray) -> np.ndarray:
        den = np.arcsinh(self.length_scale_m / OBS_LENGTH_SMALL_M)
        return np.sinh(x * den) * OBS_LENGTH_SMALL_M

    def decode(self, obs: np.ndarray) -> DecodedObservation:
        """Invert :func:`encode` for observations (..., D)."""
        o = np.asarray(obs, dtype=np.float64)
        if o.shape[-1:] != (self.obs_size,):
            raise ValueError(f"observation has shape {o.shape}, expected (..., {self.obs_size}) "
                             f"for N = {self.n_tethers} tethers")
        n = self.n_tethers
        sc = self.scales
        lead = o.shape[:-1]
        blocks = o[..., TETHER_BASE:TETHER_BASE + OBS_PER_TETHER * n].reshape(
            *lead, n, OBS_PER_TETHER)
        steps = self.steps(o)
        sched, target = self.schedule_m(steps)
        err_sched = self._length_error(blocks[..., T_ERR_SCHED])
        tension_m_s2 = np.sinh(blocks[..., T_TENSION]) * self.tension_ref_m_s2
        return DecodedObservation(
            steps=steps,
            time_days=steps * self.control_interval_days,
            horizon_fraction_left=o[..., -1],
            halo_position_km=np.sinh(o[..., 0:3] * sc.pos_den) * OBS_POS_SMALL_KM,
            halo_velocity_m_s=np.sinh(o[..., 3:6] * sc.vel_den) * OBS_VEL_SMALL_M_S,
            phase_rad=np.arctan2(o[..., OBS_PHASE_SIN], o[..., OBS_PHASE_COS]),
            halo_mode_km=np.sinh(o[..., OBS_HALO_MODE] * sc.pos_den) * OBS_POS_SMALL_KM,
            theta_rad=np.arctan2(blocks[..., T_SIN], blocks[..., T_COS]),
            spacing_error_rad=blocks[..., T_SPACING] * math.pi,
            phi_rad=0.5 * math.pi + blocks[..., T_PHI] * (0.5 * math.pi),
            theta_dot_nmean=np.sinh(blocks[..., T_THETA_RATE]) * self.spin_scale_nmean,
            phi_dot_nmean=np.sinh(blocks[..., T_PHI_RATE]) * self.spin_scale_nmean,
            length_error_target_m=self._length_error(blocks[..., T_ERR_TARGET]),
            length_error_schedule_m=err_sched,
            length_rate_m_s=blocks[..., T_RATE] * self.max_reel_rate_m_s,
            tension_per_mass_m_s2=tension_m_s2,
            tension_newton=tension_m_s2 * self._sub_masses_kg,
            scheduled_length_m=sched,
            target_length_m=target,
            tether_length_m=sched + err_sched,
        )
