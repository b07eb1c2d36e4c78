"""The policy interface of the baselines and the inverse of the env's observation scaling.

Every agent of :mod:`agents` answers SB3's call, ``predict(obs, state, episode_start,
deterministic) -> (actions, state)``, for one observation (D,) or a batch (B, D), and returns
float32 actions in [-1, 1] of leading shape matching the observation's.  :class:`Policy` does
the shape handling; a subclass implements :meth:`Policy.act` on a batch.

:func:`decode_observation` turns observations back into SI quantities (days, km, m/s, rad, n,
m), with the scales of the scenario read from :class:`tether_gym.envs.core.FormationBatch`
(the same numbers the env scales with, not a copy of their formulas).
"""

from __future__ import annotations

import functools
import math
import os
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from tether_gym.envs import SCENARIOS, core
from tether_gym.envs.config import ScenarioConfig, scenario_names
from tether_gym.physics import units

__all__ = ["DecodedObservation", "ObservationDecoder", "Policy", "SupportsPredict",
           "decode_observation", "observation_decoder", "resolve_scenario"]


@runtime_checkable
class SupportsPredict(Protocol):
    """Anything with SB3's ``predict`` (an SB3 model, a :class:`Policy`)."""

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]: ...


class Policy(ABC):
    """Base class of the agents: SB3's ``predict`` on top of a batched :meth:`act`.

    Args:
        cfg: the scenario the policy acts in (sets the observation and action sizes).
    """

    def __init__(self, cfg: ScenarioConfig):
        self.cfg = cfg
        self.n_tethers = cfg.n_tethers
        self.obs_size = core.observation_size(cfg.n_tethers)
        self.action_size = cfg.n_tethers + 3

    @abstractmethod
    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """Actions (B, N+3) for observations (B, D) float64; clipped to [-1, 1] by predict."""

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """SB3's signature: ``(actions, state)`` for obs (D,) -> (N+3,) or (B, D) -> (B, N+3).

        ``state`` and ``episode_start`` are passed through unchanged (the laws are stateless);
        actions are float32 in [-1, 1].
        """
        x = np.asarray(obs, dtype=np.float64)
        single = x.ndim == 1
        if single:
            x = x[None, :]
        if x.ndim != 2 or x.shape[1] != self.obs_size:
            raise ValueError(f"observation has shape {np.shape(obs)}, expected ({self.obs_size},) "
                             f"or (B, {self.obs_size}) for the {self.cfg.name!r} scenario with "
                             f"N = {self.n_tethers} tethers")
        a = np.asarray(self.act(x, deterministic), dtype=np.float64)
        a = np.clip(a, -1.0, 1.0).astype(np.float32)
        return (a[0] if single else a), state

    def __repr__(self) -> str:
        return f"{type(self).__name__}(scenario={self.cfg.name!r})"


def resolve_scenario(name: str | os.PathLike) -> tuple[str | None, str]:
    """``(registered id or None, scenario name or YAML path)`` of a scenario given loosely.

    Accepted: a registered id (``"TetherGym/HaloDeployment-v0"``), its short name
    (``"HaloDeployment"`` or ``"HaloDeployment-v0"``), a shipped scenario name
    (``"halo_deployment"``) or the path of an existing YAML file.
    """
    s = str(name)
    ids = {v: k for k, v in SCENARIOS.items()}
    if s in SCENARIOS:
        return s, SCENARIOS[s]
    for candidate in (f"TetherGym/{s}", f"TetherGym/{s}-v0"):
        if candidate in SCENARIOS:
            return candidate, SCENARIOS[candidate]
    if s in scenario_names():
        return ids.get(s), s
    if s.endswith((".yaml", ".yml")) and os.path.isfile(s):
        return None, s
    short = [k.removeprefix("TetherGym/").removesuffix("-v0") for k in SCENARIOS]
    raise ValueError(f"unknown scenario {s!r}: allowed a registered id ({', '.join(SCENARIOS)}), "
                     f"a short name ({', '.join(short)}), a scenario name "
                     f"({', '.join(scenario_names())}) or an existing .yaml path")


# ------------------------------------------------------------------------------------------
# observation decoding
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
        theta_rad: (..., N) in-plane angles theta_i in (-pi, pi] [rad].
        spacing_error_rad: (..., N) theta_{i+1} - theta_i - 2 pi/N, wrapped [rad].
        phi_rad: (..., N) out-of-plane angles phi_i (pi/2 in the plane) [rad].
        theta_dot_n: (..., N) theta_i' [n] (units of the mean motion n = 1.99e-7 rad/s).
        phi_dot_n: (..., N) phi_i' [n].
        length_error_target_m: (..., N) l_i minus the next waypoint's length [m].
        length_error_schedule_m: (..., N) l_i minus the scheduled length now [m].
        length_rate_m_s: (..., N) reel rates l_i' [m/s].
        tension_per_mass_m_s2: (..., N) tension T_i / m_i [m/s^2].
        tension_n: (..., N) tension [N] with the scenario's nominal masses (exact unless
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
    theta_rad: np.ndarray
    spacing_error_rad: np.ndarray
    phi_rad: np.ndarray
    theta_dot_n: np.ndarray
    phi_dot_n: np.ndarray
    length_error_target_m: np.ndarray
    length_error_schedule_m: np.ndarray
    length_rate_m_s: np.ndarray
    tension_per_mass_m_s2: np.ndarray
    tension_n: np.ndarray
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
    """The scales of one scenario's observation, and their inverse.

    The scales are read from a one-formation :class:`~tether_gym.envs.core.FormationBatch`
    (``prm[P_SPIN_SCALE]`` = S [n], ``lscale`` = L_i, ``prm[P_TENSION_REF]`` = T_ref,
    ``prm[P_OBS_POS_DEN]``, ``horizon_steps``), so they are the env's own.

    Attributes:
        spin_scale_n: S [n].
        length_scale_m: (N,) L_i [m].
        tension_ref_m_s2: T_ref per unit subsatellite mass [m/s^2].
        max_reel_rate_m_s: reel rate at action 1 [m/s].
        horizon_steps: control steps per episode.
        control_interval_days: [days].
    """

    def __init__(self, cfg: ScenarioConfig):
        batch = core.FormationBatch(cfg, 1, parallel=False)
        self.cfg = cfg
        self.n_tethers = cfg.n_tethers
        self.obs_size = batch.obs_size
        prm = batch.prm
        self.spin_scale_n = float(prm[core.P_SPIN_SCALE])
        self.length_scale_m = np.asarray(units.nd_to_m(batch.lscale), dtype=np.float64)
        self._tension_ref = float(prm[core.P_TENSION_REF])
        self.tension_ref_m_s2 = self._tension_ref * units.ACCELERATION_UNIT_M_S2
        self._pos_den = float(prm[core.P_OBS_POS_DEN])
        self._vel_den = math.asinh(core.OBS_VEL_MAX_M_S / core.OBS_VEL_SMALL_M_S)
        self.max_reel_rate_m_s = cfg.actuators.max_reel_rate_m_s
        self.horizon_steps = int(batch.horizon_steps)
        self.control_interval_days = cfg.task.control_interval_days
        self._dt_tau = float(batch.dt)
        self._wt = batch.wt
        self._wl = batch.wl
        self._interp = int(prm[core.P_INTERP])
        self._sub_masses_kg = np.asarray(cfg.formation.sub_masses_kg, dtype=np.float64)

    def steps(self, obs: np.ndarray) -> np.ndarray:
        """Control steps since the reset, from the horizon fraction left (exact: rounded)."""
        frac = np.asarray(obs, dtype=np.float64)[..., -1]
        return np.rint((1.0 - frac) * self.horizon_steps).astype(np.int64)

    def time_days(self, obs: np.ndarray) -> np.ndarray:
        """Time since the reset [days]: (1 - obs[..., -1]) x horizon, rounded to a step."""
        return self.steps(obs) * self.control_interval_days

    def schedule_m(self, steps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(scheduled lengths, next waypoint's lengths) [m], each (..., N), at these steps.

        Evaluated by the env's own compiled schedule at the env's time steps x dt [tau].
        """
        steps = np.asarray(steps)
        flat = steps.reshape(-1)
        n = self.n_tethers
        sched = np.empty((flat.size, n))
        target = np.empty((flat.size, n))
        for j, k in enumerate(flat.tolist()):
            core._schedule(self._wt, self._wl, self._interp, k * self._dt_tau, sched[j],
                           target[j])
        shape = (*steps.shape, n)
        return (units.nd_to_m(sched).reshape(shape), units.nd_to_m(target).reshape(shape))

    def decode(self, obs: np.ndarray) -> DecodedObservation:
        """Invert the scaling of observations (..., D) (see the env's docstring)."""
        o = np.asarray(obs, dtype=np.float64)
        if o.shape[-1:] != (self.obs_size,):
            raise ValueError(f"observation has shape {o.shape}, expected (..., {self.obs_size}) "
                             f"for N = {self.n_tethers} tethers")
        n = self.n_tethers
        lead = o.shape[:-1]
        blocks = o[..., 8:8 + core.OBS_PER_TETHER * n].reshape(*lead, n, core.OBS_PER_TETHER)
        steps = self.steps(o)
        sched, target = self.schedule_m(steps)
        err_sched = blocks[..., 7] * self.length_scale_m
        tension_nd = np.sinh(blocks[..., 9]) * self._tension_ref
        tension_m_s2 = tension_nd * units.ACCELERATION_UNIT_M_S2
        return DecodedObservation(
            steps=steps,
            time_days=steps * self.control_interval_days,
            horizon_fraction_left=o[..., -1],
            halo_position_km=np.sinh(o[..., 0:3] * self._pos_den) * core.OBS_POS_SMALL_KM,
            halo_velocity_m_s=np.sinh(o[..., 3:6] * self._vel_den) * core.OBS_VEL_SMALL_M_S,
            phase_rad=np.arctan2(o[..., 6], o[..., 7]),
            theta_rad=np.arctan2(blocks[..., 0], blocks[..., 1]),
            spacing_error_rad=blocks[..., 2] * math.pi,
            phi_rad=0.5 * math.pi + blocks[..., 3] * (0.5 * math.pi),
            theta_dot_n=np.sinh(blocks[..., 4]) * self.spin_scale_n,
            phi_dot_n=np.sinh(blocks[..., 5]) * self.spin_scale_n,
            length_error_target_m=blocks[..., 6] * self.length_scale_m,
            length_error_schedule_m=err_sched,
            length_rate_m_s=blocks[..., 8] * self.max_reel_rate_m_s,
            tension_per_mass_m_s2=tension_m_s2,
            tension_n=tension_m_s2 * self._sub_masses_kg,
            scheduled_length_m=sched,
            target_length_m=target,
            tether_length_m=sched + err_sched,
        )


@functools.lru_cache(maxsize=32)
def observation_decoder(cfg: ScenarioConfig) -> ObservationDecoder:
    """The (cached) :class:`ObservationDecoder` of a scenario."""
    return ObservationDecoder(cfg)


def decode_observation(obs: np.ndarray, cfg: ScenarioConfig) -> DecodedObservation:
    """Observations (D,) or (..., D) of scenario ``cfg`` in SI units.

    Time is t_days = (1 - obs[..., -1]) x ``horizon_days`` (rounded to the control step);
    the halo deviation is sinh(obs x den) km with den = max(1, asinh(max_halo_deviation_km/1
    km)), the velocity sinh(obs asinh(1e4)) x 1e-4 m/s; rates S sinh(obs) [n]; lengths obs x
    L_i [m]; reel rates obs x ``max_reel_rate_m_s``; tensions T_ref sinh(obs).  float32
    observations carry about 7 significant digits.
    """
    return observation_decoder(cfg).decode(obs)
