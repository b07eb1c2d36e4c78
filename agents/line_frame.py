"""Line-frame actions: the parent's thrust is fired *along the tether line* only.

A collinear pair (N = 2) is extremely soft to a parent acceleration across its line: it turns
the two tethers oppositely (theta_i'' = -a.e_theta,i / l_i), about 2.2 n per day each for
1e-7 N at 200 m, and a z thrust tilts both out of plane.  An agent that commands the thrust in
the rotating frame (the env's action) therefore scissors the pair with every exploratory
thrust: the from-scratch PPO agents of HaloStationkeeping lose the spacing on 30-32 of 32
validation episodes, and their thrust alone, with the reels held, loses it on all of them
(``results/scouting/s8/ablation.md``).  The classical controller fires only along the line
(``agents/classical.py``, item 1).

This module gives an agent the same interface: its action is ``(reel_1 .. reel_N, f)``, and
the env receives the reels unchanged and the thrust ``f x F_max`` along the line
u_1 - u_2 (from the observation's tether angles), aimed at the line as it will be
``lead`` of the way through the interval (it turns by theta' dt while the thrust is held),
exactly as the classical controller aims its along-line thrust.
With ``action_frame: project`` the agent's action is the env's own ``(reels, F_x, F_y,
F_z)``, and only the part of its thrust vector along that aimed line, (F . a) a, is fired:
this is how the classical controller fires its LQR force, so a station-keeping thrust that
depends on the halo state alone is enough (with ``line`` the agent must learn the product of
that force and the line's angle), and exploration across the line is never fired.
With ``action_frame: reels`` the agent commands the reels only, ``(reel_1 .. reel_N)``, and
the parent does not thrust: on a task whose orbit needs no station-keeping (HaloDeployment
starts on the halo, and the classical controller fires nothing there), every exploratory
thrust is a disturbance, and an agent with thrust learned to spin the formation with it and
scissored the pair instead of pumping with the reels (``results/scouting/s17/``).
With ``action_frame: reels_obs`` the action is the same (reels only), and the agent also
observes sin 2 theta_i and cos 2 theta_i per tether: the tidal pump modulates each length at
twice its angle, l_i = l_s (1 - e sin 2 theta_i) (``agents/classical.py``), so a pumping reel
rate ~ -cos 2 theta_i is linear in these features, where the env's sin theta_i and
cos theta_i give it only as a product.
Each is an action parameterisation, not a controller: no feedback law, no gain, and the agent
still has to learn when and how hard to fire, and how to reel.  A model trained with it
(``action_frame: line`` in a training config) acts in the standard env through
:class:`agents.sb3_policy.SB3Policy`, which applies the same map (its sidecar says
``"action_frame": "line"``).
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvWrapper

from tether_gym.envs import core
from tether_gym.envs.config import ScenarioConfig

__all__ = ["ACTION_FRAMES", "LineFrameActions", "LineFrameVecEnv"]

#: ``action_frame`` values: the env's own action; thrust along the tether line; the same with
#: the parent's halo deviation in the line's frame as four more observations; the env's
#: action with its thrust vector projected on the tether line; the reels alone (no thrust);
#: the same with sin/cos of twice each tether's angle as 2 N more observations
ACTION_FRAMES = ("env", "line", "line_obs", "project", "reels", "reels_obs")

#: the line frames' names for :class:`LineFrameActions` (all but "env")
LINE_FRAMES = ACTION_FRAMES[1:]

#: scales of the line-frame observations (the injection box: 1 km, 0.1 mm/s)
POSITION_SCALE_KM = 1.0
VELOCITY_SCALE_M_S = 1e-4


class LineFrameActions:
    """The map from a line-frame action (B, N + 1) to the env's action (B, N + 3).

    With ``observe`` (``action_frame: line_obs``) the agent also sees the parent's halo
    deviation in the aimed line's frame, :meth:`features`: asinh of its position and velocity
    along and across the line in the plane, over 1 km and 0.1 mm/s, so that a thrust along
    the line that damps the deviation along it is a linear function of what it observes
    (without them it is a product of the deviation and the line's angle).

    With ``project`` (``action_frame: project``) the agent commands the env's own action, a
    thrust vector in the rotating frame, and only its component along the aimed line is fired,
    (F . a) a, as the classical controller fires its LQR force: a station-keeping thrust that
    is a function of the halo state alone (no product with the line's angle) is then what the
    agent has to learn, and its exploration noise across the line is not fired.  While the
    line turns by more than ``line_turn_max_rad`` in an interval (fast spins) the held thrust
    sweeps across it and averages out, and the vector is fired as commanded (the classical
    controller's rule).

    Args:
        cfg: the scenario (N = 2: the line of a collinear pair).
        lead: aim the thrust at the line as it will be this fraction through the interval
            (0.5, as the classical controller's ``thrust_lead``).
        observe: append :meth:`features` to the observation.
        project: the action is the env's, its thrust projected on the line (above).
        line_turn_max_rad: with ``project``: project only while the line turns by at most
            this much per interval (1 rad, as the classical controller).
        reels_only: the action is the reels alone, and the thrust is zero (``reels``; any N).
            With ``observe`` too (``reels_obs``), :meth:`features` are sin 2 theta_i and
            cos 2 theta_i per tether instead of the halo deviation in the line's frame.
    """

    def __init__(self, cfg: ScenarioConfig, lead: float = 0.5, observe: bool = False,
                 project: bool = False, line_turn_max_rad: float = 1.0,
                 reels_only: bool = False):
        self.reels_only = bool(reels_only)
        if self.reels_only and project:
            raise ValueError("reels_only is a frame of its own: no project with it")
        if cfg.n_tethers != 2 and not self.reels_only:
            raise ValueError(f"action_frame = 'line' needs a pair of tethers (N = 2), the "
                             f"scenario {cfg.name!r} has N = {cfg.n_tethers}")
        if not 0.0 <= float(lead) <= 1.0:
            raise ValueError(f"lead = {lead!r}: allowed [0, 1]")
        self.cfg = cfg
        self.n = cfg.n_tethers
        self.lead = float(lead)
        ep = core.env_params(cfg)
        self.decoder = ep.observation_decoder()
        self.dt_tau = ep.dt
        self.observe = bool(observe)
        self.project = bool(project)
        if self.project and self.observe:
            raise ValueError("project and observe are separate frames: give one of them")
        if not float(line_turn_max_rad) > 0.0:
            raise ValueError(f"line_turn_max_rad = {line_turn_max_rad!r}: allowed > 0")
        self.line_turn_max_rad = float(line_turn_max_rad)

    @classmethod
    def for_frame(cls, cfg: ScenarioConfig, frame: str) -> LineFrameActions:
        """The map of ``action_frame = frame`` (one of :data:`LINE_FRAMES`)."""
        if frame not in LINE_FRAMES:
            raise ValueError(f"action_frame = {frame!r}: allowed {', '.join(LINE_FRAMES)} "
                             "(or 'env', which needs no map)")
        return cls(cfg, observe=frame in ("line_obs", "reels_obs"), project=frame == "project",
                   reels_only=frame in ("reels", "reels_obs"))

    @property
    def action_size(self) -> int:
        if self.reels_only:
            return self.n
        return self.n + (3 if self.project else 1)

    @property
    def n_features(self) -> int:
        """How many observations :meth:`features` appends (0 without ``observe``)."""
        if not self.observe:
            return 0
        return 2 * self.n if self.reels_only else 4

    def aim(self, obs: np.ndarray) -> np.ndarray:
        """The unit vector (B, 3) the thrust is fired along: the line u_1 - u_2 from the
        observed angles, turned about z by ``lead`` x theta' dt (as the classical controller
        aims it; the line's small z part from phi != 90 deg is kept, so the thrust stays on the
        line and neither scissors nor tilts the pair)."""
        return self._aim(self.decoder.decode(np.atleast_2d(np.asarray(obs))))

    def _aim(self, d) -> np.ndarray:
        """:meth:`aim` from the decoded observation."""
        theta, phi = d.theta_rad, d.phi_rad
        sp = np.sin(phi)
        u = np.stack([np.cos(theta) * sp, np.sin(theta) * sp, np.cos(phi)], axis=-1)
        line = u[:, 0] - u[:, 1]  # from tether 2 to tether 1
        line /= np.maximum(np.linalg.norm(line, axis=1, keepdims=True), 1e-12)
        beta = self.lead * d.theta_dot_nmean.mean(axis=1) * self.dt_tau
        cb, sb = np.cos(beta), np.sin(beta)
        return np.stack([cb * line[:, 0] - sb * line[:, 1], sb * line[:, 0] + cb * line[:, 1],
                         line[:, 2]], axis=1)

    def features(self, obs: np.ndarray) -> np.ndarray:
        """(B, 4) float32: asinh of the halo deviation's position along the aimed line and
        across it in the x-y plane (z x aim) [/ 1 km], and of its velocity along and across
        [/ 0.1 mm/s].  With ``reels_only`` (``reels_obs``): (B, 2 N), sin 2 theta_1 ..
        sin 2 theta_N, cos 2 theta_1 .. cos 2 theta_N."""
        d = self.decoder.decode(np.atleast_2d(np.asarray(obs)))
        if self.reels_only:
            two = 2.0 * d.theta_rad
            return np.concatenate([np.sin(two), np.cos(two)], axis=1).astype(np.float32)
        a = self._aim(d)  # one decode for the aim and the deviation
        across = np.stack([-a[:, 1], a[:, 0], np.zeros(len(a))], axis=1)
        across /= np.maximum(np.linalg.norm(across, axis=1, keepdims=True), 1e-12)
        r, v = d.halo_position_km, d.halo_velocity_m_s
        out = np.stack([(r * a).sum(1) / POSITION_SCALE_KM, (r * across).sum(1)
                        / POSITION_SCALE_KM, (v * a).sum(1) / VELOCITY_SCALE_M_S,
                        (v * across).sum(1) / VELOCITY_SCALE_M_S], axis=1)
        return np.arcsinh(out).astype(np.float32)

    def observation(self, obs: np.ndarray) -> np.ndarray:
        """The agent's observation: the env's, plus :meth:`features` with ``observe``."""
        x = np.asarray(obs, dtype=np.float32)
        if not self.observe:
            return x
        return np.concatenate([np.atleast_2d(x), self.features(x)], axis=1).reshape(
            *x.shape[:-1], x.shape[-1] + self.n_features)

    def to_env(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Env actions (B, N + 3) for raw observations (B, D) and line-frame actions
        (B, N + 1), (B, N + 3) with ``project`` or (B, N) with ``reels_only`` (zero thrust),
        float32 in [-1, 1]."""
        a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
        squeeze = a.ndim == 1
        a = np.atleast_2d(a)
        if self.reels_only:
            out = np.concatenate([a[:, :self.n], np.zeros((len(a), 3))], axis=1)
            out = out.astype(np.float32)
            return out[0] if squeeze else out
        d = self.decoder.decode(np.atleast_2d(np.asarray(obs)))
        aim = self._aim(d)
        if self.project:
            force = a[:, self.n:self.n + 3]
            # the env clips the thrust to the unit ball: project what it would fire
            norm = np.linalg.norm(force, axis=1, keepdims=True)
            force = force / np.maximum(norm, 1.0)
            along = (force * aim).sum(axis=1, keepdims=True) * aim
            turn = np.abs(d.theta_dot_nmean.mean(axis=1)) * self.dt_tau
            thrust = np.where((turn <= self.line_turn_max_rad)[:, None], along, force)
        else:
            thrust = a[:, self.n:self.n + 1] * aim
        out = np.concatenate([a[:, :self.n], thrust], axis=1)
        out = out.astype(np.float32)
        return out[0] if squeeze else out


class LineFrameVecEnv(VecEnvWrapper):
    """SB3 VecEnv wrapper whose action space is the line frame's ``Box(-1, 1, (N + 1,))``.

    Put it directly on the :class:`tether_gym.envs.sb3.SB3VecEnv`, under any observation
    normalisation (the map reads raw observations).
    """

    def __init__(self, venv: VecEnv, frame: LineFrameActions):
        from gymnasium import spaces

        space = spaces.Box(-1.0, 1.0, (frame.action_size,), dtype=np.float32)
        obs_space = venv.observation_space
        if frame.observe:
            extra = np.full(frame.n_features, np.float32(np.inf))
            obs_space = spaces.Box(np.concatenate([obs_space.low, -extra]),
                                   np.concatenate([obs_space.high, extra]), dtype=np.float32)
        super().__init__(venv, observation_space=obs_space, action_space=space)
        self.frame = frame
        self._obs: np.ndarray | None = None

    def reset(self):
        self._obs = self.venv.reset()
        return self.frame.observation(self._obs)

    def step_async(self, actions: np.ndarray) -> None:
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        self.venv.step_async(self.frame.to_env(self._obs, actions))

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self._obs = obs  # after autoreset: the next episode's first observation, as SB3 sees
        for info in infos:  # SB3 keeps the final observation of an ended episode here
            if "terminal_observation" in info:
                info["terminal_observation"] = self.frame.observation(
                    info["terminal_observation"][None])[0]
        return self.frame.observation(obs), rewards, dones, infos
