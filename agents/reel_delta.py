"""Reel actions as rate *changes*: exploration that cannot ratchet the tethers inward.

The env's reel action is a rate command, and its actuator bounds the acceleration
asymmetrically: a payout (l'' > 0 unloads the tether) is limited by the tension, about
3.6e-9 m/s^2 at L2StaticReconfiguration's 10 km, a reel-in or a braked payout only by the
reel's hardware, 1e-6 m/s^2, 300 x more.  Zero-mean exploration noise on the rate command is
then followed inward within one interval and outward hardly at all, so a policy's noise
alone reels the tethers in: the from-scratch PPO runs on that task went from 10 km to 4 km by
day 50 while the schedule asked for 49 km (``results/scouting/README.md``, s11).  (Since
then that task's governor paces its reel-ins, ``governor_reel_in_pace: 0.5``, and rate
commands no longer ratchet there; on the halo tasks they still do.)

With ``reel_action: delta`` (a training key) the policy's reel component r_i in [-1, 1]
commands the *change* of the reel rate over the interval, relative to the rate it observes:

    command_i = l_i' + r_i x reach_i,
    reach_i = reel_delta_scale x clip(T_i/m_i + dT_i/m_i, 1e-3 a_max, a_max) x dt   (r_i > 0),

and ``reel_delta_inward`` x that for r_i < 0, where T_i/m_i is the observed tension per unit
mass and dT_i the tension the reel accelerations a of the last interval took off it (the
parent recoils along the tethers: dT = A^-1 a, A_ij = delta_ij/m_i + u_i . u_j/m_P), so
that T_i + dT_i is the tension the tether would carry at l'' = 0; a_max the scenario's outward bound
``max_reel_accel_m_s2`` and dt the control interval.  So r_i = 0 holds the rate, +1 pays out
as fast as the tension allows, and with the default symmetric reach (inward 1) zero-mean
exploration noise leaves the rate a zero-mean random walk.  Measured on L2StaticReconfiguration,
32 episodes of 50 days under Gaussian reel noise of std 0.37 (PPO's initial std): the mean
length stays at 9.8 km (from 10 km) with this map, and falls to 2.3 km with rate commands and
to 7.9 km with a fixed reach of a_max x dt (``tests/agents/test_reel_delta.py``).

The reach is the tether's, not the reel's: a braked payout or a reel-in is limited only by
the hardware (1e-6 m/s^2), and the classical controller's plan, which brakes its payout in a
few days at 45 km, does not fit in a symmetric reach: its commands limited to that reach
miss the waypoint on every seed, and limited to an inward reach of 3 x the outward one
(``reel_delta_inward: 3``) they succeed on every seed tried (the test).  A plan that brakes
earlier fits the symmetric reach on the way out: the rest-to-rest leg 10 -> 50 km at
l'' = +-9 n^2 l takes 52.7 d, and the waypoint (within 1 km at 51.79 d) is met 0.9 d before
the peak, at 49.94 km.  The inward reach trades against the ratchet: with 3, the same noise
as above takes the mean length from 10 km to 6.5 km in 50 days.

The env receives ``command / max_reel_rate`` (clipped to [-1, 1]) as its own reel action, so
the env, its limits and its reward are unchanged; this is an action parameterisation of the
agent, like :mod:`agents.line_frame`, with no feedback law in it.  A model trained with it
acts in the standard env through :class:`agents.sb3_policy.SB3Policy`, which applies the same
map (its sidecar says ``"reel_action": "delta"``).

``reel_action: paced`` keeps the env's rate commands and adds to them, on the agent's side,
the reel-in pace that L2StaticReconfiguration's governor applies in the env
(``governor_reel_in_pace``, ``tether_gym/envs/core.py``): a reel-in may speed up over an
interval by at most ``reel_in_pace`` x the tension-safe acceleration x dt,

    command_i = max(r_i x v_max, min(l_i', 0) - pace x clip(T_i/m_i + dT_i/m_i, 1e-3 a_max,
                    a_max) x dt),

the same tension estimate as the rate-change map's reach (:class:`ReelPaceActions`).  Under
zero-mean noise a rate command is then followed outward by one tension-safe step and inward
by ``pace`` of one, so the rate tracks the commands' mean (a little above it) instead of
ratcheting to the floor, and, unlike the rate-change map, it does not integrate the noise
into a random walk (``results/scouting/s16/l2_noise_spacing.md``).  The task is unchanged:
the env, its limits and its reward are the scenario's.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvWrapper

from tether_gym.agents.base import observation_decoder
from tether_gym.envs.config import ScenarioConfig
from tether_gym.envs.observation import OBS_PER_TETHER, T_RATE, TETHER_BASE
from tether_gym.physics.eom import unit_vectors

__all__ = ["REEL_ACTIONS", "ReelDeltaActions", "ReelDeltaVecEnv", "ReelPaceActions",
           "reel_actions"]

#: ``reel_action`` values: the env's rate command; a change of the observed rate; the rate
#: command with the reel-in pace
REEL_ACTIONS = ("rate", "delta", "paced")


class ReelDeltaActions:
    """The map from rate-change reel actions to the env's rate commands (module docstring).

    The map keeps one piece of state per batch row, the reel rates it last observed, to know
    the reel acceleration a_i of the last interval (the actuator holds it constant over an
    interval, so a_i = (l_i' - previous l_i') / dt); a row whose observation is an episode's
    first (horizon fraction left = 1) starts from rest (a_i = 0, as the env's reset).  Call it
    once per control step, on the whole batch, in order (as the VecEnv wrapper, the evaluator
    and the replay do); :meth:`reset` forgets the state.

    Args:
        cfg: the scenario (its actuator bounds, control interval and masses).
        scale: ``reel_delta_scale``, the outward reach per interval in units of the
            tension-safe acceleration x dt (> 0).
        inward: ``reel_delta_inward``, the inward reach in units of the outward one (>= 1):
            braking a payout does not unload the tether, and a turnaround needs it faster.
    """

    def __init__(self, cfg: ScenarioConfig, scale: float = 1.0, inward: float = 1.0):
        scale = float(scale)
        if not (np.isfinite(scale) and scale > 0.0):
            raise ValueError(f"reel_delta_scale = {scale!r}: allowed > 0")
        inward = float(inward)
        if not (np.isfinite(inward) and inward >= 1.0):
            raise ValueError(f"reel_delta_inward = {inward!r}: allowed >= 1")
        act = cfg.actuators
        self.cfg = cfg
        self.n = cfg.n_tethers
        self.scale = scale
        self.inward = inward
        self.dt_s = cfg.task.control_interval_days * 86400.0
        self.vmax = act.max_reel_rate_m_s
        #: the outward hardware bound [m/s^2]: the reach never exceeds it
        self.accel_max = act.max_reel_accel_m_s2
        #: the smallest tension-safe acceleration the reach assumes (a slack or nearly slack
        #: tether still gets 1e-3 of the bound, so that its reel can move) [m/s^2]
        self.accel_min = 1e-3 * act.max_reel_accel_m_s2
        self.rate_index = TETHER_BASE + OBS_PER_TETHER * np.arange(self.n) + T_RATE
        self.decoder = observation_decoder(cfg)  # cached per scenario
        self.parent_mass_kg = float(cfg.formation.parent_mass_kg)
        self.sub_masses_kg = np.asarray(cfg.formation.sub_masses_kg, dtype=np.float64)
        self._prev: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the observed rates (the next call starts every row from rest)."""
        self._prev = None

    def reach(self, obs: np.ndarray, episode_start: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
        """The outward and inward reach (B, N) of a +-1 action [m/s per interval], from the
        tension the tether would carry at l'' = 0: the observed T_i/m_i plus what the last
        interval's reel accelerations took off it (:meth:`_recoil`), clipped to
        [accel_min, accel_max]; updates the state.  Rows flagged in
        ``episode_start`` (SB3's convention) start from rest too."""
        # the env's observation (a line_obs frame appends its features after it)
        x = np.atleast_2d(np.asarray(obs, dtype=np.float64))[:, :self.decoder.obs_size]
        d = self.decoder.decode(x)
        rate = d.length_rate_m_s.reshape(len(x), self.n)
        start = np.asarray(d.horizon_fraction_left).reshape(len(x)) >= 1.0
        if episode_start is not None:
            start |= np.asarray(episode_start, dtype=bool).reshape(len(x))
        if self._prev is None or self._prev.shape != rate.shape:
            accel = np.zeros_like(rate)
        else:
            accel = np.where(start[:, None], 0.0, (rate - self._prev) / self.dt_s)
        self._prev = rate.copy()
        free = d.tension_per_mass_m_s2.reshape(len(x), self.n) + self._recoil(d, accel)
        out = self.scale * np.clip(free, self.accel_min, self.accel_max) * self.dt_s
        return out, out * self.inward

    def _recoil(self, d, accel: np.ndarray) -> np.ndarray:
        """(B, N) the tension per unit mass the reel accelerations ``accel`` took off each
        tether: the radial equations T_i/m_i + sum_j (u_i . u_j) T_j/m_P = G_i - l_i''
        (the parent recoils along the tethers) give dT = A^-1 l'', A_ij = delta_ij/m_i +
        u_i . u_j/m_P, with the scenario's nominal masses."""
        u, _ = unit_vectors(np.asarray(d.theta_rad).reshape(accel.shape),
                            np.asarray(d.phi_rad).reshape(accel.shape), 0.0, 0.0)
        a_mat = np.einsum("bik,bjk->bij", u, u) / self.parent_mass_kg
        a_mat += np.eye(self.n) / self.sub_masses_kg
        return np.linalg.solve(a_mat, accel[..., None])[..., 0] / self.sub_masses_kg

    def to_env(self, obs: np.ndarray, actions: np.ndarray,
               episode_start: np.ndarray | None = None) -> np.ndarray:
        """Env actions for raw env observations (B, D) (or (D,)) and agent actions whose
        first N components are rate changes in units of :meth:`reach`; the other components
        pass unchanged.  float32 in [-1, 1]."""
        a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
        squeeze = a.ndim == 1
        a = np.atleast_2d(a).copy()
        x = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        out_reach, in_reach = self.reach(x, episode_start)
        rate = x[:, self.rate_index]  # l_i' / max_reel_rate (observation.py, +8)
        r = a[:, :self.n]
        change = np.where(r < 0.0, r * in_reach, r * out_reach) / self.vmax
        a[:, :self.n] = np.clip(rate + change, -1.0, 1.0)
        out = a.astype(np.float32)
        return out[0] if squeeze else out


class ReelPaceActions(ReelDeltaActions):
    """Rate commands with the reel-in pace (module docstring): the reel components r_i are
    the env's rate commands, except that a reel-in may not speed up by more than
    ``pace`` x the tension-safe acceleration x dt over one interval.  It keeps the same state
    as :class:`ReelDeltaActions` (call it once per control step, on the whole batch).

    Args:
        cfg: the scenario.
        pace: ``reel_in_pace`` (> 0): the reel-in speed-up per interval, in units of the
            tension-safe acceleration x dt (the env's ``governor_reel_in_pace``).
    """

    def __init__(self, cfg: ScenarioConfig, pace: float = 0.5):
        super().__init__(cfg)
        pace = float(pace)
        if not (np.isfinite(pace) and 0.0 < pace <= 1000.0):
            raise ValueError(f"reel_in_pace = {pace!r}: allowed (0, 1000]")
        self.pace = pace

    def to_env(self, obs: np.ndarray, actions: np.ndarray,
               episode_start: np.ndarray | None = None) -> np.ndarray:
        """Env actions for raw env observations (B, D) (or (D,)) and agent actions whose
        first N components are rate commands; a reel-in command faster than the pace allows
        is raised to it, the other components pass unchanged.  float32 in [-1, 1]."""
        a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
        squeeze = a.ndim == 1
        a = np.atleast_2d(a).copy()
        x = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        safe, _ = self.reach(x, episode_start)  # tension-safe acceleration x dt [m/s]
        rate = x[:, self.rate_index]  # l_i' / max_reel_rate
        floor = np.minimum(rate, 0.0) - self.pace * safe / self.vmax
        a[:, :self.n] = np.clip(np.maximum(a[:, :self.n], floor), -1.0, 1.0)
        out = a.astype(np.float32)
        return out[0] if squeeze else out


def reel_actions(cfg: ScenarioConfig, kind: str, scale: float = 1.0, inward: float = 1.0,
                 pace: float = 0.5) -> ReelDeltaActions | None:
    """The reel map of ``reel_action`` = ``kind``: None for "rate" (the env's commands),
    :class:`ReelDeltaActions` for "delta", :class:`ReelPaceActions` for "paced"."""
    if kind == "rate":
        return None
    if kind == "delta":
        return ReelDeltaActions(cfg, scale, inward)
    if kind == "paced":
        return ReelPaceActions(cfg, pace)
    raise ValueError(f"reel_action = {kind!r}: allowed {', '.join(map(repr, REEL_ACTIONS))}")


class ReelDeltaVecEnv(VecEnvWrapper):
    """SB3 VecEnv wrapper whose reel actions go through a reel map (:func:`reel_actions`: the
    rate changes of :class:`ReelDeltaActions` or the paced rates of :class:`ReelPaceActions`).

    Put it on the SB3VecEnv (or on a :class:`agents.line_frame.LineFrameVecEnv`, whose
    observations begin with the env's), under any observation normalisation.
    """

    def __init__(self, venv: VecEnv, reel: ReelDeltaActions):
        super().__init__(venv)
        self.reel = reel
        self._obs: np.ndarray | None = None

    def reset(self):
        self.reel.reset()
        self._obs = self.venv.reset()
        return self._obs

    def step_async(self, actions: np.ndarray) -> None:
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        self.venv.step_async(self.reel.to_env(self._obs, actions))

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self._obs = obs  # after autoreset: the next episode's first observation
        return obs, rewards, dones, infos
