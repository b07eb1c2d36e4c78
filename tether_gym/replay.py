"""Rerun recordings of episodes (``.rrd`` files, rerun-sdk 0.41).

Two entry points share one recorder (:class:`EpisodeRecorder`):

- :class:`RecordEpisodes`, a wrapper shaped like gymnasium's ``RecordVideo``: it writes
  ``<folder>/<name_prefix>-episode-<k>.rrd`` for every episode ``k`` (counted from 0 at each
  ``reset``) that ``episode_trigger(k)`` selects, when the episode ends (or at the next
  ``reset`` / ``close`` if it is cut short);
- :func:`record_episode`, which runs one episode of a policy and writes it to a given path
  (``train.py`` and ``tether-gym replay`` use it).

While an episode is recorded the wrapper only keeps references to each step's ``info`` dict and
a copy of the physics state; everything is sent in columns (``send_columns``) when the
episode ends.  An episode that is not recorded costs one attribute test per step.  Each file is
written to a temporary name beside the target and renamed over it only when complete
(:func:`tether_gym.io.atomic_path`), and carries a blueprint, so ``rerun episode.rrd`` opens
with the orbit, the formation, the events and a grid of the time series laid out.

Timelines: ``step`` (a sequence: 0 for the state after ``reset``, k after the k-th action) and
``mission_time`` (a rerun *duration* timeline, stored in seconds from ``info["time_days"]``; the
viewer shows it as days and hours).  Units are SI except where named.

===========================================  ===============================================
entity path                                  what
===========================================  ===============================================
``/orbit/reference``                         the reference halo [1000 km] (static strip)
``/orbit/parent_trail``                      the parent's path over the episode (static strip)
``/orbit/parent``                            the parent's position at each step [1000 km]
``/orbit/L2``                                L2, the origin of S_L (static point)
``/orbit/earth_direction``                   an arrow along -x, toward the Earth (static)
``/formation/parent``                        the parent, the origin of the frame [m] (static)
``/formation/subsatellites``                 l_i u_i of every subsatellite at each step [m]
``/formation/tethers``                       parent -> subsatellite segments at each step [m]
``/formation/spin_plane``                    circle of the largest length, x-y plane (static)
``/series/tether_length_m/<i>``              length of tether i [m]
``/series/reel_rate_m_s/<i>``                reel rate of tether i [m/s]
``/series/tension_newton/<i>``                    tension of tether i [N]
``/series/tether_spin_nmean/<i>``                in-plane spin theta'_i of tether i [n]
``/series/spin_nmean``                           mean in-plane spin [n]
``/series/phi_deviation_deg/<i>``            out-of-plane angle of tether i, phi_i - 90 [deg]
``/series/spacing_error_deg/<i>``            in-plane spacing error of tether i [deg]
``/series/halo_deviation_km``                parent's distance from the reference halo [km]
``/series/thrust_newton``                         parent thrust magnitude [N]
``/series/delta_v_m_s``                      Delta-v spent so far [m/s]
``/series/reward/<term>``                    each ``info["reward_<term>"]`` (steps 1...T only)
``/events/termination``                      a text log: why and when the episode ended
===========================================  ===============================================

All series are float64, exactly the ``info`` values.  The geometry comes from the env's state
(``env.unwrapped._batch.y[0]``: parent position ``y[:3]`` in units of
:data:`tether_gym.physics.units.LENGTH_UNIT_M`, tether unit vectors ``y[6+6i:9+6i]``) and the
lengths ``info["tether_length_m"]``; the formation is drawn in the parent frame (S_L axes,
origin at the parent).
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from tether_gym.envs import core
from tether_gym.io import atomic_path
from tether_gym.physics import units
from tether_gym.registration import resolve_env_id, short_name

__all__ = ["APP_ID", "EpisodeRecorder", "Predictor", "RecordEpisodes", "blueprint",
           "record_episode", "resolve_env_id", "short_name"]

#: rerun application id of every recording written here
APP_ID = "tether_gym"
#: position unit of the ``/orbit`` entities [km]
ORBIT_UNIT_KM = 1000.0
#: distance from L2 to the Earth [km] (x = -1 in units of eps * ell)
EARTH_DISTANCE_KM = units.LENGTH_UNIT_M / 1000.0
_SECONDS_PER_DAY = 86_400.0

#: per-tether info keys -> series name (``/series/<name>/<i>``)
TETHER_SERIES = {"tether_length_m": "tether_length_m", "tether_rate_m_s": "reel_rate_m_s",
                 "tension_newton": "tension_newton", "tether_spin_nmean": "tether_spin_nmean",
                 "phi_deviation_deg": "phi_deviation_deg",
                 "spacing_error_deg": "spacing_error_deg"}
#: scalar info keys logged as ``/series/<key>``
SCALAR_SERIES = ("spin_nmean", "halo_deviation_km", "thrust_newton", "delta_v_m_s")


class Predictor(Protocol):
    """Anything with Stable-Baselines3's ``predict`` (an SB3 model, an ``agents`` policy)."""

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = False) -> tuple[np.ndarray, Any]: ...


def _termination_text(status: str, reason: str, steps: int, time_days: float) -> tuple[str, str]:
    """(summary reason, log line) for an episode that stopped with ``status``."""
    when = f"step {steps} (day {time_days:.2f})"
    if status == "terminated":
        return reason, f"terminated: {reason} at {when}"
    if status == "truncated":
        return "truncated", f"truncated at the horizon: {when}"
    if status == "max_steps":
        return "max_steps", f"stopped after max_steps = {steps} steps (day {time_days:.2f})"
    return status, f"recording stopped ({status}) before the episode ended: {when}"


def blueprint():
    """The layout sent with every recording: orbit, formation and events on the left, a grid
    of time series (one plot per quantity or group of one unit) on the right."""
    import rerun.blueprint as rrb

    def plot(name: str, *paths: str):
        return rrb.TimeSeriesView(name=name, origin="/series",
                                  contents=[f"+ {p}/**" for p in paths])

    series = rrb.Grid(plot("tether length [m]", "/series/tether_length_m"),
                      plot("reel rate [m/s]", "/series/reel_rate_m_s"),
                      plot("tension [N]", "/series/tension_newton"),
                      plot("spin theta' [n]", "/series/tether_spin_nmean", "/series/spin_nmean"),
                      plot("phi - 90, spacing error [deg]", "/series/phi_deviation_deg",
                           "/series/spacing_error_deg"),
                      plot("halo deviation [km]", "/series/halo_deviation_km"),
                      plot("thrust [N], delta-v [m/s]", "/series/thrust_newton",
                           "/series/delta_v_m_s"),
                      plot("reward terms", "/series/reward"))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Spatial3DView(name="orbit [1000 km]", origin="/orbit"),
                         rrb.Spatial3DView(name="formation [m], parent frame",
                                           origin="/formation"),
                         rrb.TextLogView(name="events", origin="/events"),
                         row_shares=[4, 4, 1]),
            series, column_shares=[2, 3]),
        collapse_panels=True)


class EpisodeRecorder:
    """Buffers one episode of a :class:`~tether_gym.envs.formation_env.FormationEnv` and writes
    it as a rerun recording.

    Call :meth:`begin` after ``reset``, :meth:`add` after each ``step`` and :meth:`write` once.
    Only references to the ``info`` dicts (fresh per step) and copies of the state are kept.
    """

    def __init__(self, env: gym.Env):
        self.base = env.unwrapped
        self.infos: list[dict] = []
        self.states: list[np.ndarray] = []
        self.rewards: list[float] = []
        self.status = "closed"

    def begin(self, info: dict) -> None:
        self.infos = [info]
        self.states = [self.base._batch.y[0].copy()]
        self.rewards = []

    def add(self, reward: float, terminated: bool, truncated: bool, info: dict) -> None:
        self.infos.append(info)
        self.states.append(self.base._batch.y[0].copy())
        self.rewards.append(float(reward))
        if terminated:
            self.status = "terminated"
        elif truncated:
            self.status = "truncated"

    @property
    def steps(self) -> int:
        return len(self.rewards)

    def write(self, path: str | os.PathLike, status: str | None = None) -> dict[str, Any]:
        """Write the buffered episode to ``path`` atomically; returns ``{"steps", "return",
        "termination_reason", "path"}``.  ``status`` (``"terminated"``, ``"truncated"``,
        ``"max_steps"``, ``"reset"``, ``"closed"``) defaults to how the episode ended."""
        import rerun as rr  # the recording dependency stays out of the env import path

        status = status or self.status
        infos, steps = self.infos, self.steps
        n = self.base.n_tethers
        time_days = np.array([i["time_days"] for i in infos], dtype=float)
        reason, text = _termination_text(status, infos[-1]["termination_reason"], steps,
                                         float(time_days[-1]))
        step_index = np.arange(steps + 1)
        seconds = time_days * _SECONDS_PER_DAY
        index_all = [rr.TimeColumn("step", sequence=step_index),
                     rr.TimeColumn("mission_time", duration=seconds)]
        index_steps = [rr.TimeColumn("step", sequence=step_index[1:]),
                       rr.TimeColumn("mission_time", duration=seconds[1:])]

        y = np.stack(self.states)                                     # (T+1, 6 + 6N)
        parent_km = y[:, :3] * (units.LENGTH_UNIT_M / 1000.0)
        u = y[:, 6:6 + 6 * n].reshape(-1, n, 6)[:, :, :3]             # (T+1, N, 3)
        lengths = np.stack([i["tether_length_m"] for i in infos])     # (T+1, N)
        subsats = u * lengths[:, :, None]
        track_km = self.base._batch.reference.track_km()

        target = Path(path)
        with atomic_path(target) as tmp:
            rec = rr.RecordingStream(APP_ID, recording_id=uuid.uuid4())
            rec.save(tmp, default_blueprint=blueprint())
            # --- time series
            for key, name in TETHER_SERIES.items():
                values = np.stack([i[key] for i in infos]).astype(float, copy=False)
                for k in range(n):
                    rec.send_columns(f"/series/{name}/{k}", indexes=index_all,
                                     columns=rr.Scalars.columns(scalars=values[:, k]))
            for key in SCALAR_SERIES:
                rec.send_columns(f"/series/{key}", indexes=index_all,
                                 columns=rr.Scalars.columns(
                                     scalars=np.array([i[key] for i in infos], dtype=float)))
            if steps:
                for key in core.REWARD_KEYS:
                    rec.send_columns(f"/series/reward/{key.removeprefix('reward_')}",
                                     indexes=index_steps,
                                     columns=rr.Scalars.columns(scalars=np.array(
                                         [i[key] for i in infos[1:]], dtype=float)))
            # --- orbit view [1000 km]
            rec.log("/orbit/reference", rr.LineStrips3D([track_km / ORBIT_UNIT_KM],
                                                        colors=[120, 160, 255],
                                                        labels=["reference halo"]),
                    static=True)
            rec.log("/orbit/parent_trail", rr.LineStrips3D([parent_km / ORBIT_UNIT_KM],
                                                           colors=[255, 170, 60]), static=True)
            rec.send_columns("/orbit/parent", indexes=index_all,
                             columns=rr.Points3D.columns(positions=parent_km / ORBIT_UNIT_KM))
            rec.log("/orbit/L2", rr.Points3D([[0.0, 0.0, 0.0]], labels=["L2"],
                                             colors=[255, 255, 255]), static=True)
            extent = float(np.max(np.abs(track_km))) / ORBIT_UNIT_KM
            arrow = max(0.5 * extent, 1.0)
            rec.log("/orbit/earth_direction",
                    rr.Arrows3D(vectors=[[-arrow, 0.0, 0.0]], colors=[80, 200, 120],
                                labels=[f"to the Earth ({EARTH_DISTANCE_KM:,.0f} km)"]),
                    static=True)
            # --- formation view [m], parent frame
            rec.log("/formation/parent", rr.Points3D([[0.0, 0.0, 0.0]], labels=["parent"],
                                                     radii=[-4.0]), static=True)
            partition = np.full(steps + 1, n)
            rec.send_columns("/formation/subsatellites", indexes=index_all,
                             columns=rr.Points3D.columns(
                                 positions=subsats.reshape(-1, 3),
                                 class_ids=np.tile(np.arange(n), steps + 1)).partition(
                                     partition))
            segments = np.stack([np.zeros_like(subsats), subsats], axis=2)  # (T+1, N, 2, 3)
            rec.send_columns("/formation/tethers", indexes=index_all,
                             columns=rr.LineStrips3D.columns(
                                 strips=segments.reshape(-1, 2, 3)).partition(partition))
            radius = float(np.max(lengths)) if lengths.size else 1.0
            angle = np.linspace(0.0, 2 * np.pi, 97)
            circle = np.stack([radius * np.cos(angle), radius * np.sin(angle),
                               np.zeros_like(angle)], axis=1)
            rec.log("/formation/spin_plane", rr.LineStrips3D([circle],
                                                             colors=[[160, 160, 160, 90]]),
                    static=True)
            # --- events
            level = rr.TextLogLevel.WARN if status == "terminated" else rr.TextLogLevel.INFO
            rec.send_columns("/events/termination",
                             indexes=[rr.TimeColumn("step", sequence=[steps]),
                                      rr.TimeColumn("mission_time", duration=[seconds[-1]])],
                             columns=rr.TextLog.columns(text=[text], level=[level]))
            rec.flush()
            rec.disconnect()
        return {"steps": steps, "return": float(np.sum(self.rewards)),
                "termination_reason": reason, "path": str(target)}


class RecordEpisodes(gym.Wrapper):
    """Record episodes of a ``FormationEnv`` as rerun files, like gymnasium's ``RecordVideo``.

    Episode ``k`` (0 for the first ``reset``) is recorded if ``episode_trigger(k)`` is true
    (``None``: every episode) to ``<folder>/<name_prefix>-episode-<k>.rrd``, written when it
    terminates or truncates; an episode cut short by ``reset`` or ``close`` is written then, with
    the reason ``"reset"`` / ``"closed"``.  ``recorded`` lists the summaries of the files
    written (see :meth:`EpisodeRecorder.write`).

    >>> env = RecordEpisodes(gym.make("TetherGym/HaloDeployment-v1"), "videos",
    ...                      episode_trigger=lambda k: k % 100 == 0)   # doctest: +SKIP
    """

    def __init__(self, env: gym.Env, folder: str | os.PathLike,
                 episode_trigger: Callable[[int], bool] | None = None,
                 name_prefix: str = "episode"):
        super().__init__(env)
        if not hasattr(env.unwrapped, "_batch"):
            raise TypeError(f"RecordEpisodes needs a tether_gym FormationEnv, got {env.unwrapped}")
        import rerun  # noqa: F401  (fail early, not at the first episode's end)

        self.folder = Path(folder)
        self.episode_trigger = episode_trigger
        self.name_prefix = name_prefix
        self.episode_id = -1
        self.recorded: list[dict[str, Any]] = []
        self._recorder: EpisodeRecorder | None = None

    def path_for(self, episode_id: int) -> Path:
        return self.folder / f"{self.name_prefix}-episode-{episode_id}.rrd"

    def _write(self, status: str | None = None) -> None:
        recorder, self._recorder = self._recorder, None
        if recorder is not None:
            self.recorded.append(recorder.write(self.path_for(self.episode_id), status))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if self._recorder is not None:
            self._write("reset")
        obs, info = self.env.reset(seed=seed, options=options)
        self.episode_id += 1
        if self.episode_trigger is None or self.episode_trigger(self.episode_id):
            self._recorder = EpisodeRecorder(self.env)
            self._recorder.begin(info)
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self._recorder is not None:
            self._recorder.add(reward, terminated, truncated, info)
            if terminated or truncated:
                self._write()
        return obs, reward, terminated, truncated, info

    def close(self):
        try:
            if self._recorder is not None:
                self._write("closed")
        finally:
            super().close()


def record_episode(policy: Predictor, scenario: str, path: str | os.PathLike, seed: int = 0,
                   max_steps: int | None = None, **overrides: Any) -> dict[str, Any]:
    """Run one episode of ``policy`` and write it as a rerun recording to ``path``.

    Args:
        policy: an object with SB3's ``predict(obs, deterministic=True) -> (action, state)``,
            called on the scalar env's observation.
        scenario: a registered id, a short name (``"HaloDeployment"``) or a scenario name
            (``"halo_deployment"``).
        path: the ``.rrd`` file to write (its directory is created).
        seed: seed of ``env.reset``.
        max_steps: stop after this many steps at most (``None``: until the episode ends).
        **overrides: scenario settings for ``gymnasium.make`` (``horizon_days=5.0``).

    Returns:
        ``{"steps", "return", "termination_reason", "path"}``; the reason is the env's
        ``info["termination_reason"]`` if the episode terminated, ``"truncated"`` at the
        horizon, ``"max_steps"`` if ``max_steps`` stopped it.
    """
    import rerun  # noqa: F401

    env = gym.make(resolve_env_id(scenario), **overrides)
    try:
        recorder = EpisodeRecorder(env)
        obs, info = env.reset(seed=seed)
        recorder.begin(info)
        terminated = truncated = False
        while not (terminated or truncated) and (max_steps is None
                                                 or recorder.steps < max_steps):
            action, _ = policy.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            recorder.add(reward, terminated, truncated, info)
        status = None if (terminated or truncated) else "max_steps"
        return recorder.write(path, status)
    finally:
        env.close()
