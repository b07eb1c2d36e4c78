"""Evaluate policies on held-out seeds of a scenario and tabulate the mission metrics.

All episodes of a policy run at once on the native vector env
(:class:`~tether_gym.envs.vector_env.TetherFormationVectorEnv`, one episode per sub-env,
autoreset disabled), sub-env i reset with seed ``seed + i``: the same episodes, bit for bit,
as a scalar env reset with ``seed + i`` (training uses small seeds; the default here is
10,000).  Each episode's metrics are read from the info of its last step; rows that have
ended are frozen by the vector env (``AutoresetMode.DISABLED``) until every row has ended.

**Success is the env's.**  An episode succeeds when its last step's ``info["is_success"]`` is
true; ``info["success_failures"]`` names the failed conditions.  The env computes both from
the scenario's ``success`` section (:class:`~tether_gym.envs.config.SuccessConfig`); this
module only reads them (:func:`describe_success` words the criterion for the captions).

**Policies** (:func:`make_policy`): the paper's laws (``constant``, ``linear``,
``exponential``), ``classical``, ``zero`` (every action 0), ``random`` (uniform in [-1, 1]),
the path of an SB3 ``.zip``; any of them with keyword arguments, ``name:key=value,...``.
Two keywords apply to every policy: ``noise=STD`` adds Gaussian noise of that std to every
action component, clipped to [-1, 1] (:class:`NoisyPolicy`; ``classical:noise=0.01``), and
``noise_seed=K`` (default 0) picks its stream.  The noise of ``random`` and ``noise=`` is
seeded per episode, from (K, the episode's reset seed): an evaluation regenerates bit for
bit, and a batch row draws what the scalar episode of the same seed draws.

**The panel** (:data:`PANEL_TASKS`, :func:`panel_policies`): on each task, ``zero``,
``random``, the paper's law of the task, ``classical``, ``classical:noise=0.01``,
``classical:noise=0.1`` and the shipped agent trained for it (``agents/pretrained/``), over
the held-out seeds 10000-10099, in a compact table (policy, success, return, most common
failure, min tension, Delta-v).

CLI::

    python -m tether_gym.agents.evaluate --scenario HaloDeployment \\
        --policies exponential classical classical:noise=0.01 runs/ppo/model.zip \\
        --episodes 100 --seed 10000 --out results/ [--markdown FILE] [--csv FILE] \\
        [--readme README.md] [--wide] [--set horizon_days=100 ...]

    python -m tether_gym.agents.evaluate --panel [--tasks HaloDeployment ...] [--episodes 100] \\
        [--readme README.md] [--out results/]

``--out`` writes ``<scenario>.md``, ``<scenario>.csv`` (one row per policy) and
``<scenario>_episodes.csv`` (one row per episode), or for the panel ``panel.md``,
``panel.csv`` and ``panel_episodes.csv``; ``--readme`` replaces the text between
``<!-- eval:<scenario> start -->`` and ``<!-- eval:<scenario> end -->`` (``<scenario>`` the
scenario name, e.g. ``halo_deployment``, or its short name ``HaloDeployment``), for the panel
between ``<!-- panel:<Task> start -->`` and ``<!-- panel:<Task> end -->`` of every task.  The
markers are checked before the run.  Markdown tables are compact (``--wide``: every column;
the CSV files always have every column).  Every file is written atomically (a temporary file
in the same directory, then ``os.replace``).
"""

from __future__ import annotations

import argparse
import collections
import csv
import io
import os
import re
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from tether_gym.agents.base import Policy, SupportsPredict, resolve_scenario
from tether_gym.agents.laws import LAWS
from tether_gym.envs import core
from tether_gym.envs.config import ScenarioConfig, SuccessConfig, load_scenario
from tether_gym.envs.formation_env import TetherFormationEnv
from tether_gym.envs.observation import OBS_PHASE_COS, OBS_PHASE_SIN
from tether_gym.envs.vector_env import TetherFormationVectorEnv
from tether_gym.io import atomic_write_text
from tether_gym.overrides import parse_assignments
from tether_gym.registration import task_stem
from tether_gym.resources import pretrained_dir

__all__ = ["PANEL_TASKS", "POLICY_NAMES", "EpisodeResult", "EvaluationResult", "NoisyPolicy",
           "PolicyEvaluation", "RandomPolicy", "SuccessCriteria", "ZeroPolicy",
           "describe_success", "evaluate", "evaluate_panel", "main", "make_policy",
           "marker_keys", "panel_markdown", "panel_policies", "replace_between_markers",
           "run_policy_batch", "run_scalar_episode", "update_readme", "update_readme_panel"]

DEFAULT_SEED = 10_000

#: The env's success criterion (``cfg.success``); the old name, kept for its importers.
SuccessCriteria = SuccessConfig


# ------------------------------------------------------------------------------------------
# policies
# ------------------------------------------------------------------------------------------
class _EpisodeSeeded:
    """Per-row noise generators, one per episode, seeded from (``noise_seed``, episode seed).

    The runners call :meth:`seed_episodes` with the reset seeds of the rows before the first
    step; without that call row i uses episode seed i.
    """

    noise_seed: int = 0
    _rngs: list[np.random.Generator] | None = None

    def seed_episodes(self, seeds: Sequence[int]) -> None:
        """One generator per row, for the episodes reset with ``seeds``."""
        self._rngs = [np.random.default_rng([int(self.noise_seed), int(s)]) for s in seeds]

    def _draw(self, rows: int, size: int, fn: Callable[[np.random.Generator, int], np.ndarray]
              ) -> np.ndarray:
        if self._rngs is None or len(self._rngs) < rows:
            self.seed_episodes(range(rows))
        return np.stack([fn(self._rngs[i], size) for i in range(rows)])


class ZeroPolicy(Policy):
    """Every action 0 (reels at rest, no thrust): what the env does on its own."""

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        return np.zeros((obs.shape[0], self.action_size))


class RandomPolicy(_EpisodeSeeded, Policy):
    """Actions uniform in [-1, 1], per episode from (``seed``, the episode's reset seed)."""

    def __init__(self, cfg: ScenarioConfig, seed: int = 0):
        super().__init__(cfg)
        self.noise_seed = int(seed)

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        return self._draw(obs.shape[0], self.action_size,
                          lambda g, n: g.uniform(-1.0, 1.0, n))


class NoisyPolicy(_EpisodeSeeded):
    """``base``'s actions plus Gaussian noise of std ``std`` on every component, clipped to
    [-1, 1]; per episode from (``seed``, the episode's reset seed).

    Args:
        base: any policy with SB3's ``predict``.
        std: the noise's standard deviation, in action units (1 is full scale).
        seed: the noise stream (``noise_seed=`` in a :func:`make_policy` spec).
    """

    def __init__(self, base: SupportsPredict, std: float, seed: int = 0):
        std = float(std)
        if not (np.isfinite(std) and std >= 0.0):
            raise ValueError(f"noise = {std!r} must be a finite std >= 0 (action units)")
        self.base = base
        self.std = std
        self.noise_seed = int(seed)

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        actions, state = self.base.predict(obs, state=state, episode_start=episode_start,
                                           deterministic=deterministic)
        a = np.asarray(actions, dtype=np.float64)
        flat = a.reshape(-1, a.shape[-1])
        noise = self._draw(flat.shape[0], flat.shape[1], lambda g, n: g.normal(0.0, self.std, n))
        out = np.clip(flat + noise, -1.0, 1.0).astype(np.float32).reshape(a.shape)
        return out, state

    def __repr__(self) -> str:
        return f"NoisyPolicy({self.base!r}, std={self.std:g}, seed={self.noise_seed})"


class ObservationNoisePolicy(_EpisodeSeeded):
    """``base`` acting on the observation plus Gaussian noise of std ``std`` on every measured
    component (the observation's own units, each of order one), kept inside the observation
    bounds; the clock (the halo phase's sin and cos, the horizon fraction) is left exact.  Per
    episode from (``seed``, the episode's reset seed).  A sensor-noise shift for the
    robustness table (``agents.robustness``)."""

    def __init__(self, base: SupportsPredict, std: float, seed: int = 0,
                 low: np.ndarray | None = None, high: np.ndarray | None = None):
        std = float(std)
        if not (np.isfinite(std) and std >= 0.0):
            raise ValueError(f"obs_noise = {std!r} must be a finite std >= 0 (observation "
                             "units)")
        self.base = base
        self.std = std
        self.noise_seed = int(seed)
        self.low, self.high = low, high

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        o = np.asarray(obs, dtype=np.float64)
        flat = o.reshape(-1, o.shape[-1])
        noise = self._draw(flat.shape[0], flat.shape[1], lambda g, n: g.normal(0.0, self.std, n))
        noise[:, [OBS_PHASE_SIN, OBS_PHASE_COS, flat.shape[1] - 1]] = 0.0  # the clock
        noisy = flat + noise
        if self.low is not None:
            noisy = np.clip(noisy, self.low, self.high)
        return self.base.predict(noisy.astype(np.float32).reshape(o.shape), state=state,
                                 episode_start=episode_start, deterministic=deterministic)

    def seed_episodes(self, seeds: Sequence[int]) -> None:
        super().seed_episodes(seeds)
        _seed_episodes(self.base, seeds)

    def __repr__(self) -> str:
        return f"ObservationNoisePolicy({self.base!r}, std={self.std:g})"


#: Policy names :func:`make_policy` knows (besides the path of an SB3 .zip).
POLICY_NAMES = (*LAWS, "classical", "zero", "random")


def _parse_kwargs(text: str, spec: str) -> dict[str, Any]:
    items = [s.strip() for s in text.split(",") if s.strip()]
    try:
        return parse_assignments(items, f"policy {spec!r}: expected name:key=value[,...], got")
    except ValueError as exc:
        raise ValueError(str(exc)) from None


def _looks_like_path(name: str) -> bool:
    return name.endswith(".zip") or os.sep in name or "/" in name


def make_policy(spec: str | os.PathLike, cfg: ScenarioConfig) -> SupportsPredict:
    """The policy named by ``spec`` for scenario ``cfg``.

    Args:
        spec: ``"constant"``, ``"linear"``, ``"exponential"`` (:mod:`agents.laws`),
            ``"classical"`` (:class:`agents.classical.ClassicalController`), ``"zero"``,
            ``"random"``, or the path of an SB3 model ``.zip``
            (:meth:`agents.sb3_policy.SB3Policy.load`, with its sidecars); optionally with
            keyword arguments, ``"exponential:lead_fraction=1.0"``, ``"random:seed=3"``.
            ``noise=STD`` (and ``noise_seed=K``) wrap any of them in :class:`NoisyPolicy`:
            ``"classical:noise=0.01"``, ``"model.zip:noise=0.1"``.
        cfg: the scenario the policy will act in.
    Raises:
        ValueError: unknown name (the message lists the allowed ones).
        FileNotFoundError: a ``.zip`` path that does not exist.
    """
    spec = str(spec)
    if Path(spec).is_file():
        name, args = spec, ""
    else:
        name, _, args = spec.partition(":")
    if name not in POLICY_NAMES and not _looks_like_path(name):
        raise ValueError(f"unknown policy {spec!r}: allowed {', '.join(POLICY_NAMES)} "
                         "(optionally name:key=value,...) or the path of an SB3 model .zip")
    kwargs = _parse_kwargs(args, spec)
    noise = kwargs.pop("noise", None)
    noise_seed = kwargs.pop("noise_seed", 0)
    base = _base_policy(name, kwargs, cfg)
    if noise is None:
        return base
    return NoisyPolicy(base, noise, seed=noise_seed)


def _base_policy(name: str, kwargs: dict[str, Any], cfg: ScenarioConfig) -> SupportsPredict:
    if name in LAWS:
        return LAWS[name](cfg, **kwargs)
    if name == "zero":
        return ZeroPolicy(cfg, **kwargs)
    if name == "random":
        return RandomPolicy(cfg, **kwargs)
    if name == "classical":
        try:
            from tether_gym.agents.classical import ClassicalController
        except ModuleNotFoundError as exc:
            raise ValueError(f"policy 'classical' needs agents.classical, which cannot be "
                             f"imported ({exc})") from exc
        return ClassicalController(cfg, **kwargs)
    from tether_gym.agents.sb3_policy import SB3Policy

    if not Path(name).is_file():
        raise FileNotFoundError(f"policy file {name!r} does not exist: give one of "
                                f"{', '.join(POLICY_NAMES)} or the path of an SB3 model .zip")
    if kwargs:
        raise TypeError(f"an SB3 model takes no arguments but noise= and noise_seed=, got "
                        f"{', '.join(kwargs)}")
    return SB3Policy.load(name, cfg=cfg)


# ------------------------------------------------------------------------------------------
# results
# ------------------------------------------------------------------------------------------
def describe_success(success: SuccessConfig, cfg: ScenarioConfig | None = None) -> str:
    """The env's success criterion in one line, from ``cfg.success`` (for the captions).

    With the scenario ``cfg``, the conditions it does not check are left out (the spin of a
    scenario without target spin, the intermediate waypoints of a schedule without any).
    """
    spin = cfg is None or cfg.task.target_spin_nmean > 0.0
    waypoints = cfg is None or len(cfg.task.length_schedule) > 2
    text = ("success = the env's `is_success`: reached the horizon (no slack, collision or "
            f"halo exit), every final length within max({success.length_tolerance_m:g} m, "
            f"{100 * success.length_tolerance_fraction:g} %) of the last waypoint")
    if waypoints:
        turnaround = cfg is not None and len(cfg.task.length_schedule) == 3
        what = "the turnaround" if turnaround else "every intermediate waypoint"
        text += f" (and of {what}, at the first step at or after it)"
    text += (f", max |φ−90°| ≤ {success.max_phi_deviation_deg:g}°, max spacing error ≤ "
             f"{success.max_spacing_error_deg:g}°")
    if spin:
        text += f", spin at end ≥ {success.min_final_spin_nmean:g} n"
        if cfg is None:
            text += " (if the scenario asks for spin)"
    return text + f", max halo deviation ≤ {success.halo_tolerance_km:g} km"


@dataclass(frozen=True)
class EpisodeResult:
    """One episode's outcome, from the info of its last step (SI units).

    Attributes:
        seed: the episode's reset seed.
        episode_return: sum of the rewards.
        steps: number of env steps.
        end_reason: the termination reason, or ``"truncated"`` at the horizon.
        time_days: time at the end [days].
        final_length_error_m: max over tethers of |l - scheduled length| at the end [m].
        final_target_error_m: max over tethers of |l - last waypoint's length| at the end [m].
        final_tether_length_m: the lengths at the end [m].
        min_tension_newton: the smallest tension of the episode [N] (<= 0: slack).
        max_phi_deviation_deg: the largest |phi - 90 deg| of the episode [deg].
        max_spacing_error_deg: the largest spacing error of the episode [deg].
        max_halo_deviation_km: the parent's largest distance from the reference [km].
        delta_v_m_s: parent Delta-v used [m/s].
        final_spin_nmean: mean spin theta' at the end [n].
        waypoint_lengths_m: the lengths at each intermediate waypoint of the schedule the
            episode reached (the first step at or after its time), in order [m].
        success: the last step's ``info["is_success"]`` (the env's criterion).
        failures: the conditions that failed, ``info["success_failures"]`` split at commas.
        min_separation_m: the smallest subsatellite separation of the episode [m].
        governed_steps: steps on which the tension governor engaged.
    """

    seed: int
    episode_return: float
    steps: int
    end_reason: str
    time_days: float
    final_length_error_m: float
    final_target_error_m: float
    final_tether_length_m: tuple[float, ...]
    min_tension_newton: float
    max_phi_deviation_deg: float
    max_spacing_error_deg: float
    max_halo_deviation_km: float
    delta_v_m_s: float
    final_spin_nmean: float
    waypoint_lengths_m: tuple[tuple[float, ...], ...] = ()
    success: bool = False
    failures: tuple[str, ...] = ()
    min_separation_m: float = float("inf")
    governed_steps: int = 0


def _split_failures(text: str) -> tuple[str, ...]:
    return tuple(s.strip() for s in str(text).split(",") if s.strip())


def _episode_result(get: Callable[[str], Any], cfg: ScenarioConfig, seed: int, ret: float,
                    steps: int, terminated: bool, governed: int,
                    waypoint_lengths: np.ndarray | None = None) -> EpisodeResult:
    """Build the result from ``get(info key)`` (the episode's last info), the governed steps
    and the lengths at the intermediate waypoints (K, N) (:class:`_WaypointProbe`)."""
    lengths = np.asarray(get("tether_length_m"), dtype=float)
    sched = np.asarray(get("scheduled_length_m"), dtype=float)
    final_wp = np.asarray(cfg.task.length_schedule[-1][1], dtype=float)
    return EpisodeResult(
        seed=int(seed), episode_return=float(ret), steps=int(steps),
        end_reason=str(get("termination_reason")) if terminated else "truncated",
        time_days=float(get("time_days")),
        final_length_error_m=float(np.abs(lengths - sched).max()),
        final_target_error_m=float(np.abs(lengths - final_wp).max()),
        final_tether_length_m=tuple(float(x) for x in lengths),
        min_tension_newton=float(get("episode_min_tension_newton")),
        max_phi_deviation_deg=float(get("episode_max_phi_deviation_deg")),
        max_spacing_error_deg=float(get("episode_max_spacing_error_deg")),
        max_halo_deviation_km=float(get("episode_max_halo_deviation_km")),
        delta_v_m_s=float(get("delta_v_m_s")),
        final_spin_nmean=float(get("spin_nmean")),
        waypoint_lengths_m=() if waypoint_lengths is None else tuple(
            tuple(float(x) for x in row) for row in waypoint_lengths
            if not np.isnan(row).any()),  # reached in time order: a prefix
        success=bool(get("is_success")),
        failures=_split_failures(get("success_failures")),
        min_separation_m=float(get("episode_min_separation_m")),
        governed_steps=int(governed),
    )


class _WaypointProbe:
    """The lengths of B episodes at the intermediate waypoints of the schedule: for each, at
    the first control step whose time is at or after the waypoint's."""

    def __init__(self, cfg: ScenarioConfig, num: int):
        sched = cfg.task.length_schedule
        self.times = np.array([float(t) for t, _ in sched[1:-1]])
        self.lengths = np.full((num, len(self.times), cfg.n_tethers), np.nan)

    def update(self, time_days, lengths_m, live) -> None:
        """Record, for the rows ``live``, the waypoints passed by ``time_days`` (B,)."""
        if not self.times.size:
            return
        t = np.asarray(time_days, dtype=float).reshape(-1, 1)
        new = ((t >= self.times[None, :] - 1e-9) & np.isnan(self.lengths[..., 0])
               & np.asarray(live, dtype=bool).reshape(-1, 1))
        rows, ks = np.nonzero(new)
        self.lengths[rows, ks] = np.asarray(lengths_m, dtype=float).reshape(
            len(t), -1)[rows]


def _row(info: Mapping[str, Any], i: int) -> Callable[[str], Any]:
    """``get(key)`` of sub-env i's entry in a vector env's info."""
    return lambda key: info[key][i]


@dataclass
class PolicyEvaluation:
    """Every episode of one policy.

    Attributes:
        name: the policy's label.
        episodes: one result per seed, in seed order.
        wall_time_s: time to run them [s].
    """

    name: str
    episodes: list[EpisodeResult]
    wall_time_s: float = 0.0

    def values(self, attr: str) -> np.ndarray:
        """One attribute over the episodes."""
        return np.array([getattr(e, attr) for e in self.episodes])

    @property
    def success_rate(self) -> float:
        """Fraction of successful episodes (the env's ``is_success``)."""
        return float(self.values("success").mean())

    @property
    def end_reasons(self) -> collections.Counter:
        return collections.Counter(e.end_reason for e in self.episodes)

    @property
    def failure_counts(self) -> collections.Counter:
        """Episodes failing each condition (an episode may fail several)."""
        return collections.Counter(f for e in self.episodes for f in e.failures)

    def summary(self) -> dict[str, Any]:
        """The aggregates of the table: means over episodes, except the minimum tension and
        separation (min over episodes) and the episode maxima (max over episodes: the worst
        episode).  The most common failure is the condition failed by the most episodes
        (ties: the env's order of the conditions); "" when every episode succeeds."""
        ret = self.values("episode_return")
        reason, count = self.end_reasons.most_common(1)[0]
        order = {name: k for k, name in enumerate(core.FAILURE_NAMES)}
        failures = sorted(self.failure_counts.items(),
                          key=lambda kv: (-kv[1], order.get(kv[0].split(":")[0], len(order)),
                                          kv[0]))
        fail, fail_count = failures[0] if failures else ("", 0)
        return {
            "policy": self.name,
            "episodes": len(self.episodes),
            "success_rate": self.success_rate,
            "return_mean": float(ret.mean()),
            "return_std": float(ret.std()),
            "final_length_error_m": float(self.values("final_length_error_m").mean()),
            "final_target_error_m": float(self.values("final_target_error_m").mean()),
            "min_tension_newton": float(self.values("min_tension_newton").min()),
            "min_separation_m": float(self.values("min_separation_m").min()),
            "max_phi_deviation_deg": float(self.values("max_phi_deviation_deg").max()),
            "max_spacing_error_deg": float(self.values("max_spacing_error_deg").max()),
            "max_halo_deviation_km": float(self.values("max_halo_deviation_km").max()),
            "delta_v_m_s": float(self.values("delta_v_m_s").mean()),
            "final_spin_nmean": float(self.values("final_spin_nmean").mean()),
            "governed_steps": float(self.values("governed_steps").mean()),
            "most_common_end": reason,
            "most_common_end_count": count,
            "most_common_failure": fail,
            "most_common_failure_count": fail_count,
        }


def _g(x: float) -> str:
    return f"{x:.3g}"


def _f1(x: float) -> str:
    return f"{x:.1f}"


#: (summary key, markdown header) of the compact table (the default markdown).
COMPACT_COLUMNS: tuple[tuple[str, str], ...] = (
    ("policy", "policy"),
    ("success_rate", "success"),
    ("return", "return (mean ± std)"),
    ("most_common_failure", "most common failure"),
    ("min_tension_newton", "min tension (N)"),
    ("delta_v_m_s", "Δv, mean (m/s)"),
)

#: (summary key, markdown header) of the wide table (``--wide``).
TABLE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("policy", "policy"),
    ("episodes", "episodes"),
    ("success_rate", "success"),
    ("return", "return (mean ± std)"),
    ("final_length_error_m", "length error at end vs schedule, mean (m)"),
    ("final_target_error_m", "length error at end vs last waypoint, mean (m)"),
    ("min_tension_newton", "min tension, min (N)"),
    ("min_separation_m", "min separation, min (m)"),
    ("max_phi_deviation_deg", "max \\|φ−90°\\|, worst (deg)"),
    ("max_spacing_error_deg", "max spacing error, worst (deg)"),
    ("max_halo_deviation_km", "max halo deviation, worst (km)"),
    ("delta_v_m_s", "Δv, mean (m/s)"),
    ("final_spin_nmean", "spin at end, mean (n)"),
    ("governed_steps", "governed steps, mean"),
    ("most_common_end", "most common end"),
    ("most_common_failure", "most common failure"),
)


#: (summary key, markdown header) of the mission table (``mission=True``): success first,
#: then the mission's metrics, the return last (train.py's evaluation report).
MISSION_COLUMNS: tuple[tuple[str, str], ...] = (
    ("policy", "policy"),
    ("success_rate", "success"),
    ("most_common_failure", "most common failure"),
    ("final_target_error_m", "final length error, mean (m)"),
    ("min_tension_newton", "smallest tension, min (N)"),
    ("delta_v_m_s", "Δv, mean (m/s)"),
    ("max_phi_deviation_deg", "max \\|φ−90°\\|, worst (deg)"),
    ("max_halo_deviation_km", "max halo deviation, worst (km)"),
    ("return", "return (mean ± std)"),
)


def _cell(key: str, s: dict[str, Any]) -> str:
    if key == "policy":
        return f"`{s['policy']}`"
    if key == "episodes":
        return str(s["episodes"])
    if key == "success_rate":
        return f"{100 * s['success_rate']:.0f} %"
    if key == "return":
        return f"{s['return_mean']:.3f} ± {s['return_std']:.3f}"
    if key == "most_common_end":
        return f"{s['most_common_end']} ({s['most_common_end_count']}/{s['episodes']})"
    if key == "most_common_failure":
        if not s["most_common_failure"]:
            return "—"
        return f"{s['most_common_failure']} ({s['most_common_failure_count']}/{s['episodes']})"
    if key in ("max_phi_deviation_deg", "max_spacing_error_deg", "final_spin_nmean",
               "governed_steps"):
        return _f1(s[key])
    return _g(s[key])


def _csv_cell(v: Any) -> Any:
    """A CSV cell: tuples joined, per tether by ';' and per waypoint by '|'."""
    if not isinstance(v, tuple):
        return v
    if v and isinstance(v[0], tuple):
        return "|".join(";".join(map(str, w)) for w in v)
    return ";".join(map(str, v))


@dataclass
class EvaluationResult:
    """The evaluation of several policies on one scenario's held-out seeds.

    Attributes:
        scenario: the scenario's name (``cfg.name``, e.g. ``halo_deployment``).
        env_id: its registered id, if any.
        seed: the first seed (episode i is reset with seed + i).
        n_episodes: episodes per policy.
        overrides: config overrides of the evaluation.
        config: the scenario as evaluated (its ``success`` section is the criterion).
        policies: the evaluations, by policy label.
    """

    scenario: str
    env_id: str | None
    seed: int
    n_episodes: int
    overrides: dict[str, Any] = field(default_factory=dict)
    config: ScenarioConfig | None = None
    policies: dict[str, PolicyEvaluation] = field(default_factory=dict)

    def summaries(self) -> list[dict[str, Any]]:
        return [p.summary() for p in self.policies.values()]

    def caption(self, wide: bool = False) -> str:
        label = self.env_id or self.scenario
        extra = "".join(f", {k} = {v}" for k, v in self.overrides.items())
        success = self.config.success if self.config is not None else SuccessConfig()
        text = (f"`{label}`, {self.n_episodes} episodes per policy (seeds {self.seed}–"
                f"{self.seed + self.n_episodes - 1}{extra}). ")
        if wide:
            text += ("Means over episodes; min tension and separation are the smallest of all "
                     "episodes, the max columns the worst episode's maximum. ")
        else:
            text += ("Most common failure: the success condition failed by the most episodes; "
                     "min tension: the smallest of all episodes; Δv: mean over episodes. ")
        return text + describe_success(success, self.config) + "."

    def to_markdown(self, caption: bool = True, wide: bool = False,
                    mission: bool = False) -> str:
        """The table as markdown (with a one-paragraph caption below); compact, every column
        with ``wide``, or success then the mission metrics with ``mission``."""
        columns = MISSION_COLUMNS if mission else TABLE_COLUMNS if wide else COMPACT_COLUMNS
        rows = ["| " + " | ".join(h for _, h in columns) + " |",
                "|" + "|".join("---" for _ in columns) + "|"]
        for s in self.summaries():
            rows.append("| " + " | ".join(_cell(k, s) for k, _ in columns) + " |")
        text = "\n".join(rows) + "\n"
        if caption:
            text += "\n" + self.caption(wide or mission) + "\n"
        return text

    def to_csv(self, header: bool = True) -> str:
        """One row per policy (full precision)."""
        buf = io.StringIO()
        summaries = self.summaries()
        keys = list(summaries[0]) if summaries else []
        w = csv.DictWriter(buf, fieldnames=["scenario", *keys], lineterminator="\n")
        if header:
            w.writeheader()
        for s in summaries:
            w.writerow({"scenario": self.scenario, **s})
        return buf.getvalue()

    def episodes_csv(self, header: bool = True) -> str:
        """One row per (policy, episode)."""
        buf = io.StringIO()
        names = [f.name for f in EpisodeResult.__dataclass_fields__.values()]
        w = csv.writer(buf, lineterminator="\n")
        if header:
            w.writerow(["scenario", "policy", *names])
        for p in self.policies.values():
            for e in p.episodes:
                w.writerow([self.scenario, p.name, *(_csv_cell(getattr(e, n)) for n in names)])
        return buf.getvalue()

    def write(self, out_dir: str | os.PathLike | None = None, *,
              markdown: str | os.PathLike | None = None,
              csv_path: str | os.PathLike | None = None, wide: bool = False) -> list[Path]:
        """Write the tables atomically; returns the paths written.

        ``out_dir`` gets ``<scenario>.md``, ``<scenario>.csv`` and ``<scenario>_episodes.csv``;
        ``markdown`` and ``csv_path`` put the table (per policy) elsewhere.
        """
        written = []
        md_path = Path(markdown) if markdown else None
        csv_file = Path(csv_path) if csv_path else None
        if out_dir is not None:
            d = Path(out_dir)
            md_path = md_path or d / f"{self.scenario}.md"
            csv_file = csv_file or d / f"{self.scenario}.csv"
            written.append(atomic_write_text(d / f"{self.scenario}_episodes.csv",
                                             self.episodes_csv()))
        if md_path is not None:
            written.append(atomic_write_text(md_path, self.to_markdown(wide=wide)))
        if csv_file is not None:
            written.append(atomic_write_text(csv_file, self.to_csv()))
        return written


# ------------------------------------------------------------------------------------------
# running
# ------------------------------------------------------------------------------------------
def _seed_episodes(policy: SupportsPredict, seeds: Sequence[int]) -> None:
    hook = getattr(policy, "seed_episodes", None)
    if callable(hook):
        hook(list(seeds))


def run_policy_batch(policy: SupportsPredict, venv: TetherFormationVectorEnv, seed: int,
                     options: Mapping[str, Any] | None = None, *, name: str = "policy"
                     ) -> PolicyEvaluation:
    """One episode per sub-env of ``venv`` (autoreset disabled), sub-env i seeded seed + i."""
    if venv.autoreset_mode != AutoresetMode.DISABLED:
        raise ValueError("run_policy_batch needs a vector env with AutoresetMode.DISABLED")
    t0 = time.perf_counter()
    cfg = venv.config
    b = venv.num_envs
    opts = dict(options or {})
    obs, _ = venv.reset(seed=seed, options=opts or None)
    _seed_episodes(policy, range(seed, seed + b))
    recorded = np.zeros(b, dtype=bool)
    returns = np.zeros(b)
    steps = np.zeros(b, dtype=np.int64)
    governed = np.zeros(b, dtype=np.int64)
    results: list[EpisodeResult | None] = [None] * b
    state = None
    episode_start = np.ones(b, dtype=bool)
    probe = _WaypointProbe(cfg, b)
    while not recorded.all():
        actions, state = policy.predict(obs, state=state, episode_start=episode_start,
                                        deterministic=True)
        actions = np.array(actions, dtype=np.float64).reshape(b, -1)
        # rows already recorded are frozen by the vector env (AutoresetMode.DISABLED)
        obs, rewards, terminated, truncated, info = venv.step(actions)
        live = ~recorded
        returns[live] += rewards[live]
        steps[live] += 1
        governed[live] += np.asarray(info["governor_engaged"])[live] > 0.5
        ended = terminated | truncated
        probe.update(info["time_days"], info["tether_length_m"], live)
        for i in np.flatnonzero(ended & live):
            results[i] = _episode_result(_row(info, i), cfg, seed + i, returns[i], steps[i],
                                         bool(terminated[i]), governed[i], probe.lengths[i])
        recorded |= ended
        episode_start = ended
    return PolicyEvaluation(name, [r for r in results if r is not None],
                            time.perf_counter() - t0)


def run_scalar_episode(policy: SupportsPredict, env: TetherFormationEnv, seed: int,
                       options: Mapping[str, Any] | None = None) -> EpisodeResult:
    """One episode of the scalar env reset with ``seed`` (the reference of the batch runs)."""
    obs, _ = env.reset(seed=seed, options=dict(options) if options else None)
    _seed_episodes(policy, [seed])
    ret = 0.0
    steps = 0
    governed = 0
    state = None
    start = np.ones(1, dtype=bool)
    probe = _WaypointProbe(env.config, 1)
    while True:
        action, state = policy.predict(obs, state=state, episode_start=start,
                                       deterministic=True)
        start = np.zeros(1, dtype=bool)
        obs, reward, terminated, truncated, info = env.step(action)
        ret += reward
        steps += 1
        governed += info["governor_engaged"] > 0.5
        probe.update([info["time_days"]], [info["tether_length_m"]], [True])
        if terminated or truncated:
            return _episode_result(info.__getitem__, env.config, seed, ret, steps, terminated,
                                   governed, probe.lengths[0])


def evaluate(policies: Mapping[str, SupportsPredict | str] | Sequence[str], scenario: str,
             n_episodes: int = 100, seed: int = DEFAULT_SEED, *,
             options: Mapping[str, Any] | None = None, parallel: bool | None = None,
             progress: Callable[[str], None] | None = None,
             **overrides: Any) -> EvaluationResult:
    """Run ``n_episodes`` held-out episodes of each policy on ``scenario``.

    Args:
        policies: ``{label: policy}`` (a policy may also be a :func:`make_policy` spec), or a
            list of specs (each its own label).
        scenario: a registered id, a short name (``"HaloDeployment"``), a scenario name
            (``"halo_deployment"``) or a YAML path.
        n_episodes: episodes per policy; all of a policy's run at once, one per sub-env.
        seed: episode i is reset with ``seed + i`` (training uses small seeds).
        options: randomisation overrides of every reset (as ``env.reset(options=...)``).
        parallel: numba threads over the sub-envs (None: when n_episodes >= 64).
        progress: called with a line before and after each policy (None: silent).
        **overrides: scenario config overrides (``horizon_days=30``; ``success.*`` keys
            change the env's criterion).
    """
    if not (isinstance(n_episodes, int | np.integer) and n_episodes >= 1):
        raise ValueError(f"n_episodes = {n_episodes!r} must be an integer >= 1")
    if "criteria" in overrides:
        raise TypeError("evaluate() no longer takes criteria=: success is the env's "
                        "info['is_success'], set by the scenario's success section (pass "
                        "e.g. success={'max_phi_deviation_deg': 15} as an override)")
    env_id, scen = resolve_scenario(scenario)
    if isinstance(policies, Mapping):
        items = list(policies.items())
    else:
        if isinstance(policies, str):
            policies = [policies]
        items = [(str(p), p) for p in policies]
    if not items:
        raise ValueError("no policies to evaluate")
    venv = TetherFormationVectorEnv(int(n_episodes), scenario=scen,
                                    autoreset_mode=AutoresetMode.DISABLED, parallel=parallel,
                                    **overrides)
    try:
        cfg = venv.config
        built = [(name, make_policy(p, cfg) if isinstance(p, str | os.PathLike) else p)
                 for name, p in items]
        result = EvaluationResult(cfg.name, env_id, int(seed), int(n_episodes),
                                  dict(overrides), cfg)
        label = env_id.removeprefix("TetherGym/") if env_id else cfg.name
        for name, policy in built:
            if progress is not None:
                progress(f"[{label}] {name}: {n_episodes} episodes ...")
            ev = run_policy_batch(policy, venv, int(seed), options, name=name)
            result.policies[name] = ev
            if progress is not None:
                progress(f"[{label}] {name}: {100 * ev.success_rate:.0f} % success, return "
                         f"{ev.values('episode_return').mean():.3f} ({ev.wall_time_s:.1f} s)")
    finally:
        venv.close()
    return result


# ------------------------------------------------------------------------------------------
# the panel
# ------------------------------------------------------------------------------------------
#: The panel's tasks (short names of the registered ids), in table order.
PANEL_TASKS = ("HaloStationkeeping", "HaloDeployment", "HaloRetrieval",
               "L2StaticReconfiguration", "HaloStationkeepingSRP")

#: The paper's law that applies to each task (:mod:`agents.laws`).
PAPER_LAW = {"HaloStationkeeping": "constant", "HaloDeployment": "exponential",
             "HaloRetrieval": "exponential", "L2StaticReconfiguration": "linear",
             "HaloStationkeepingSRP": "constant"}

PRETRAINED_DIR = pretrained_dir()


def shipped_agents(task: str) -> list[str]:
    """Stems of the agents shipped for ``task`` in ``agents/pretrained/``: from scratch
    ``<task>_<algo>.zip`` first, then the residuals on the classical controller
    ``<task>_<algo>_residual.zip`` (the PPO residuals trained on the v0 tasks)."""
    stems = sorted(p.stem for p in PRETRAINED_DIR.glob(f"{task_stem(task)}_*.zip"))
    return sorted(stems, key=lambda s: (s.endswith("_residual"), s))

#: The noise levels of the noisy classical controller in the panel (std, action units).
PANEL_NOISE = (0.01, 0.1)


def panel_policies(task: str) -> dict[str, str]:
    """``{label: make_policy spec}`` of the panel on ``task`` (a short name of
    :data:`PANEL_TASKS`): ``zero``, ``random``, the paper's law, ``classical``, the noisy
    controller at each :data:`PANEL_NOISE` and the shipped agent, if the task has one (its
    label ``pretrained/<stem>``, independent of the working directory)."""
    if task not in PAPER_LAW:
        raise ValueError(f"unknown panel task {task!r}: allowed {', '.join(PANEL_TASKS)}")
    out = {"zero": "zero", "random": "random", PAPER_LAW[task]: PAPER_LAW[task],
           "classical": "classical"}
    for std in PANEL_NOISE:
        out[f"classical:noise={std:g}"] = f"classical:noise={std:g}"
    for stem in shipped_agents(task):
        out[f"pretrained/{stem}"] = str(PRETRAINED_DIR / f"{stem}.zip")
    return out


def evaluate_panel(tasks: Sequence[str] = PANEL_TASKS, n_episodes: int = 100,
                   seed: int = DEFAULT_SEED, *,
                   policies: Callable[[str], Mapping[str, Any]] = panel_policies,
                   progress: Callable[[str], None] | None = None,
                   **overrides: Any) -> dict[str, EvaluationResult]:
    """The panel (``policies(task)``, default :func:`panel_policies`) on each task."""
    out = {}
    for task in tasks:
        out[task] = evaluate(dict(policies(task)), task, n_episodes, seed, progress=progress,
                             **overrides)
    return out


def panel_markdown(results: Mapping[str, EvaluationResult]) -> str:
    """Every task's compact table, each under a ``### <Task>`` heading."""
    return "\n".join(f"### {task}\n\n{r.to_markdown()}" for task, r in results.items())


def update_readme_panel(path: str | os.PathLike, results: Mapping[str, EvaluationResult]
                        ) -> Path:
    """Replace each task's ``<!-- panel:<Task> start/end -->`` section of ``path`` with its
    compact table, in one atomic write."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"--readme {str(path)!r} does not exist")
    text = p.read_text(encoding="utf-8")
    try:
        for task, result in results.items():
            text = replace_between_markers(text, [task], result.to_markdown(), prefix="panel")
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from None
    return atomic_write_text(p, text)


# ------------------------------------------------------------------------------------------
# files
# ------------------------------------------------------------------------------------------
def replace_between_markers(text: str, keys: Sequence[str], body: str, prefix: str = "eval"
                            ) -> str:
    """``text`` with the lines between ``<!-- PREFIX:KEY start -->`` and ``<!-- PREFIX:KEY end
    -->`` replaced by ``body``, KEY the first of ``keys`` whose markers are in the text."""
    for key in keys:
        start = r"<!--\s*" + re.escape(prefix) + ":" + re.escape(key)
        pattern = re.compile(r"(" + start + r"\s+start\s*-->)(.*?)(" + start + r"\s+end\s*-->)",
                             re.DOTALL)
        if pattern.search(text):
            return pattern.sub(lambda m: m.group(1) + "\n" + body.strip("\n") + "\n"
                               + m.group(3), text, count=1)
    expected = " or ".join(f"'<!-- {prefix}:{k} start -->' ... '<!-- {prefix}:{k} end -->'"
                           for k in keys)
    raise ValueError(f"markers not found: expected {expected}")


def marker_keys(scenario: str, env_id: str | None) -> list[str]:
    """The names a README's eval markers may use: the scenario name, the short name, the id."""
    keys = [scenario]
    if env_id:
        keys += [env_id.removeprefix("TetherGym/").removesuffix("-v1"), env_id]
    return keys


def update_readme(path: str | os.PathLike, result: EvaluationResult, wide: bool = False
                  ) -> Path:
    """Replace the result's marked section of ``path`` with its markdown table (atomically)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"--readme {str(path)!r} does not exist")
    keys = marker_keys(result.scenario, result.env_id)
    try:
        new = replace_between_markers(p.read_text(encoding="utf-8"), keys,
                                      result.to_markdown(wide=wide))
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from None
    return atomic_write_text(p, new)


# ------------------------------------------------------------------------------------------
# CLI
# ------------------------------------------------------------------------------------------
def _parse_set(items: Sequence[str]) -> dict[str, Any]:
    return parse_assignments(items, "--set")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m tether_gym.agents.evaluate",
        description="Evaluate policies on held-out seeds of a tether-gym scenario, or the "
                    "fixed panel of policies on every task (--panel).")
    p.add_argument("--scenario",
                   help="registered id, short name (HaloDeployment), scenario name or YAML path")
    p.add_argument("--policies", nargs="+", metavar="POLICY",
                   help=f"{', '.join(POLICY_NAMES)} (name:key=value,... for arguments; "
                        "noise=STD on any) or the path of an SB3 model .zip")
    p.add_argument("--panel", action="store_true",
                   help="the panel (zero, random, the paper's law, classical, classical with "
                        f"noise {', '.join(f'{s:g}' for s in PANEL_NOISE)}, the shipped agent) "
                        "on every task of --tasks")
    p.add_argument("--tasks", nargs="+", default=list(PANEL_TASKS), choices=PANEL_TASKS,
                   metavar="TASK", help=f"the panel's tasks ({' '.join(PANEL_TASKS)})")
    p.add_argument("--episodes", type=int, default=100, help="episodes per policy (100)")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED,
                   help=f"first seed; episode i uses seed + i ({DEFAULT_SEED})")
    p.add_argument("--out", type=Path, default=None,
                   help="directory for <scenario>.md, <scenario>.csv and <scenario>_episodes.csv "
                        "(panel: panel.md, panel.csv, panel_episodes.csv)")
    p.add_argument("--markdown", type=Path, default=None, help="markdown table file")
    p.add_argument("--csv", type=Path, default=None, help="CSV table file")
    p.add_argument("--readme", type=Path, default=None,
                   help="replace the table between <!-- eval:<scenario> start/end --> markers "
                        "(panel: <!-- panel:<Task> start/end --> of every task)")
    p.add_argument("--wide", action="store_true",
                   help="every column in the markdown table (default: the compact table)")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                   help="scenario config overrides (horizon_days=100)")
    return p


def _check_readme(readme: Path, prefix: str, keys_list: Sequence[Sequence[str]]) -> None:
    """Fail before a long run if the file or any marker is missing."""
    if not readme.is_file():
        raise FileNotFoundError(f"--readme {str(readme)!r} does not exist")
    text = readme.read_text(encoding="utf-8")
    for keys in keys_list:
        try:
            replace_between_markers(text, keys, "", prefix=prefix)
        except ValueError as exc:
            raise ValueError(f"{readme}: {exc}") from None


def _progress(line: str) -> None:
    print(line, flush=True)


def _main_panel(parser: argparse.ArgumentParser, args: argparse.Namespace,
                overrides: dict[str, Any]) -> int:
    if args.scenario or args.policies or args.markdown or args.csv or args.wide:
        parser.error("--panel takes --tasks, --episodes, --seed, --out, --readme and --set, "
                     "not --scenario, --policies, --markdown, --csv or --wide")
    tasks = list(dict.fromkeys(args.tasks))
    try:
        if args.readme is not None:
            _check_readme(args.readme, "panel", [[t] for t in tasks])
        t0 = time.perf_counter()
        results = evaluate_panel(tasks, args.episodes, args.seed, progress=_progress,
                                 **overrides)
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    print(f"panel: {len(tasks)} tasks x {args.episodes} episodes in "
          f"{time.perf_counter() - t0:.1f} s\n")
    md = panel_markdown(results)
    print(md)
    written = []
    if args.out is not None:
        d = args.out
        written.append(atomic_write_text(d / "panel.md", md))
        res = list(results.values())
        written.append(atomic_write_text(d / "panel.csv", "".join(
            r.to_csv(header=i == 0) for i, r in enumerate(res))))
        written.append(atomic_write_text(d / "panel_episodes.csv", "".join(
            r.episodes_csv(header=i == 0) for i, r in enumerate(res))))
    if args.readme is not None:
        written.append(update_readme_panel(args.readme, results))
    for path in written:
        print(f"wrote {path}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        overrides = _parse_set(args.set)
    except ValueError as exc:
        parser.error(str(exc))
    if args.panel:
        return _main_panel(parser, args, overrides)
    if not args.scenario or not args.policies:
        parser.error("--scenario and --policies are required (or --panel)")
    try:
        if args.readme is not None:  # check the markers before a long run
            env_id, scen = resolve_scenario(args.scenario)
            name = load_scenario(scen).name if scen.endswith((".yaml", ".yml")) else scen
            _check_readme(args.readme, "eval", [marker_keys(name, env_id)])
        result = evaluate(args.policies, args.scenario, args.episodes, args.seed,
                          progress=_progress, **overrides)
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    print(result.to_markdown(wide=args.wide))
    for p in result.policies.values():
        print(f"{p.name}: {len(p.episodes)} episodes in {p.wall_time_s:.2f} s; ends "
              f"{dict(p.end_reasons)}")
    written = result.write(args.out, markdown=args.markdown, csv_path=args.csv, wide=args.wide)
    if args.readme is not None:
        try:
            written.append(update_readme(args.readme, result, wide=args.wide))
        except ValueError as exc:
            parser.error(str(exc))
    for path in written:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
