"""Evaluate policies on held-out seeds of a scenario and tabulate the mission metrics.

All episodes of a policy run at once on the native vector env
(:class:`~tether_gym.envs.vector_env.TetherFormationVectorEnv`, one episode per sub-env,
autoreset disabled), sub-env i reset with seed ``seed + i``: the same episodes, bit for bit,
as a scalar env reset with ``seed + i`` (training uses small seeds; the default here is
10,000).  Each episode's metrics are read from the info of its last step; rows that have
ended are frozen by the vector env (``AutoresetMode.DISABLED``) until every row has ended.

CLI::

    python -m agents.evaluate --scenario HaloDeployment \\
        --policies exponential classical runs/ppo/model.zip \\
        --episodes 100 --seed 10000 --out results/ [--markdown FILE] [--csv FILE] \\
        [--readme README.md] [--set horizon_days=100 ...]

``--out`` writes ``<scenario>.md``, ``<scenario>.csv`` (one row per policy) and
``<scenario>_episodes.csv`` (one row per episode); ``--readme`` replaces the text between
``<!-- eval:<scenario> start -->`` and ``<!-- eval:<scenario> end -->`` (``<scenario>`` the
scenario name, e.g. ``halo_deployment``, or its short name ``HaloDeployment``) with the table.
Every file is written atomically (a temporary file in the same directory, then
``os.replace``).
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
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from gymnasium.vector import AutoresetMode

from tether_gym.envs import core
from tether_gym.envs.config import ScenarioConfig, load_scenario
from tether_gym.envs.formation_env import TetherFormationEnv
from tether_gym.envs.vector_env import TetherFormationVectorEnv
from tether_gym.io import atomic_write_text

from .base import SupportsPredict, resolve_scenario
from .laws import LAWS

__all__ = ["POLICY_NAMES", "EpisodeResult", "EvaluationResult", "PolicyEvaluation",
           "SuccessCriteria", "evaluate", "main", "make_policy", "marker_keys",
           "replace_between_markers", "run_policy_batch", "run_scalar_episode", "update_readme"]

#: Policy names :func:`make_policy` knows (besides the path of an SB3 .zip).
POLICY_NAMES = (*LAWS, "classical")

DEFAULT_SEED = 10_000


# ------------------------------------------------------------------------------------------
# policies
# ------------------------------------------------------------------------------------------
def _parse_kwargs(text: str, spec: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"policy {spec!r}: expected name:key=value[,key=value...], got "
                             f"{item!r}")
        out[key.strip()] = yaml.safe_load(value)
    return out


def make_policy(spec: str, cfg: ScenarioConfig) -> SupportsPredict:
    """The policy named by ``spec`` for scenario ``cfg``.

    Args:
        spec: ``"constant"``, ``"linear"``, ``"exponential"`` (:mod:`agents.laws`),
            ``"classical"`` (:class:`agents.classical.ClassicalController`), optionally with
            keyword arguments, ``"exponential:lead_fraction=1.0"``; or the path of an SB3
            model ``.zip`` (:meth:`agents.sb3_policy.SB3Policy.load`, with its sidecars).
        cfg: the scenario the policy will act in.
    Raises:
        ValueError: unknown name (the message lists the allowed ones).
        FileNotFoundError: a ``.zip`` path that does not exist.
    """
    spec = str(spec)
    name, _, args = spec.partition(":")
    if name in LAWS or name == "classical":
        kwargs = _parse_kwargs(args, spec)
        if name in LAWS:
            return LAWS[name](cfg, **kwargs)
        try:
            from agents.classical import ClassicalController
        except ModuleNotFoundError as exc:
            raise ValueError(f"policy 'classical' needs agents.classical, which cannot be "
                             f"imported ({exc})") from exc
        return ClassicalController(cfg, **kwargs)
    if spec.endswith(".zip") or os.sep in spec or "/" in spec:
        from .sb3_policy import SB3Policy

        if not Path(spec).is_file():
            raise FileNotFoundError(f"policy file {spec!r} does not exist: give one of "
                                    f"{', '.join(POLICY_NAMES)} or the path of an SB3 model "
                                    ".zip")
        return SB3Policy.load(spec, cfg=cfg)
    raise ValueError(f"unknown policy {spec!r}: allowed {', '.join(POLICY_NAMES)} (optionally "
                     "name:key=value,...) or the path of an SB3 model .zip")


# ------------------------------------------------------------------------------------------
# results
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SuccessCriteria:
    """Mission-level success of one episode; every condition must hold.

    Attributes:
        reach_horizon: the episode is truncated at its horizon, not terminated: the tethers
            stayed taut (a slack tether terminates), no collision, no halo exit, no
            numerical failure.
        length_tolerance_m, length_tolerance_fraction: at the end every tether is within
            max(``length_tolerance_m``, ``length_tolerance_fraction`` x target) of the final
            waypoint's length [m, -]; so is it at every intermediate waypoint of the schedule
            (the turnaround of a round trip), at the first control step at or after the
            waypoint's time (up to one interval late).  A waypoint after the episode's last
            step is not checked; one the episode ended before fails.
        max_phi_deviation_deg: the largest |phi - 90 deg| of the episode (every tether) is at
            most this [deg].
        max_spacing_error_deg: the largest in-plane spacing error of the episode is at most
            this [deg].
        min_final_spin_n: the mean spin at the end is at least this [n], checked only when the
            scenario asks for a spin (``task.target_spin_n > 0``; not the static scenario).
            1 n is the spin the tension needs: across the tidal axis (theta = 90 deg) a
            tether's tension is m l n^2 ((theta'+1)^2 - 4), zero at theta' = 1 n.
        max_halo_deviation_km: the parent's largest distance from the reference halo (or the
            L2 equilibrium) over the episode is at most this [km].
    """

    reach_horizon: bool = True
    length_tolerance_m: float = 1.0
    length_tolerance_fraction: float = 0.02
    max_phi_deviation_deg: float = 20.0
    max_spacing_error_deg: float = 20.0
    min_final_spin_n: float = 1.0
    max_halo_deviation_km: float = 1000.0

    def failures(self, ep: EpisodeResult, cfg: ScenarioConfig) -> tuple[str, ...]:
        """Names of the conditions episode ``ep`` of scenario ``cfg`` fails (empty: success)."""
        out = []
        if self.reach_horizon and ep.end_reason != "truncated":
            out.append(f"ended: {ep.end_reason}")
        target = np.asarray(cfg.task.length_schedule[-1][1], dtype=float)
        tol = np.maximum(self.length_tolerance_m, self.length_tolerance_fraction * target)
        if np.any(np.abs(np.asarray(ep.final_tether_length_m) - target) > tol):
            out.append("final length")
        t_last = core.horizon_steps(cfg.task) * cfg.task.control_interval_days
        for k, (t_k, wp) in enumerate(cfg.task.length_schedule[1:-1], start=1):
            if t_k > t_last + 1e-9:
                continue  # after the episode's last step: nothing to check
            wp = np.asarray(wp, dtype=float)
            wtol = np.maximum(self.length_tolerance_m, self.length_tolerance_fraction * wp)
            if k > len(ep.waypoint_lengths_m):  # the episode ended before it
                out.append(f"waypoint {k}")
                continue
            got = np.asarray(ep.waypoint_lengths_m[k - 1], dtype=float)
            if not np.all(np.abs(got - wp) <= wtol):
                out.append(f"waypoint {k}")
        if ep.max_phi_deviation_deg > self.max_phi_deviation_deg:
            out.append("plane")
        if ep.max_spacing_error_deg > self.max_spacing_error_deg:
            out.append("spacing")
        if cfg.task.target_spin_n > 0.0 and ep.final_spin_n < self.min_final_spin_n:
            out.append("spin")
        if ep.max_halo_deviation_km > self.max_halo_deviation_km:
            out.append("halo")
        return tuple(out)

    def describe(self) -> str:
        """One line, for the tables."""
        return (f"success = reached the horizon (no slack, collision or halo exit), every final "
                f"length within max({self.length_tolerance_m:g} m, "
                f"{100 * self.length_tolerance_fraction:g} %) of the last waypoint (and of "
                f"any intermediate waypoint, at the first step at or after it), max "
                f"|φ−90°| ≤ {self.max_phi_deviation_deg:g}°, max spacing error ≤ "
                f"{self.max_spacing_error_deg:g}°, spin at end ≥ {self.min_final_spin_n:g} n "
                f"(if the scenario asks for spin), max halo deviation ≤ "
                f"{self.max_halo_deviation_km:g} km")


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
        min_tension_n: the smallest tension of the episode [N] (<= 0: slack).
        max_phi_deviation_deg: the largest |phi - 90 deg| of the episode [deg].
        max_spacing_error_deg: the largest spacing error of the episode [deg].
        max_halo_deviation_km: the parent's largest distance from the reference [km].
        delta_v_m_s: parent Delta-v used [m/s].
        final_spin_n: mean spin theta' at the end [n].
        waypoint_lengths_m: the lengths at each intermediate waypoint of the schedule the
            episode reached (the first step at or after its time), in order [m].
        success: every :class:`SuccessCriteria` condition holds.
        failures: the conditions that failed.
    """

    seed: int
    episode_return: float
    steps: int
    end_reason: str
    time_days: float
    final_length_error_m: float
    final_target_error_m: float
    final_tether_length_m: tuple[float, ...]
    min_tension_n: float
    max_phi_deviation_deg: float
    max_spacing_error_deg: float
    max_halo_deviation_km: float
    delta_v_m_s: float
    final_spin_n: float
    waypoint_lengths_m: tuple[tuple[float, ...], ...] = ()
    success: bool = False
    failures: tuple[str, ...] = ()


def _episode_result(get: Callable[[str], Any], cfg: ScenarioConfig, seed: int, ret: float,
                    steps: int, terminated: bool, criteria: SuccessCriteria,
                    waypoint_lengths: np.ndarray | None = None) -> EpisodeResult:
    """Build the result from ``get(info key)`` (the episode's last info) and the lengths at
    the intermediate waypoints (K, N) (:class:`_WaypointProbe`)."""
    lengths = np.asarray(get("tether_length_m"), dtype=float)
    sched = np.asarray(get("scheduled_length_m"), dtype=float)
    final_wp = np.asarray(cfg.task.length_schedule[-1][1], dtype=float)
    ep = EpisodeResult(
        seed=int(seed), episode_return=float(ret), steps=int(steps),
        end_reason=str(get("termination_reason")) if terminated else "truncated",
        time_days=float(get("time_days")),
        final_length_error_m=float(np.abs(lengths - sched).max()),
        final_target_error_m=float(np.abs(lengths - final_wp).max()),
        final_tether_length_m=tuple(float(x) for x in lengths),
        min_tension_n=float(get("episode_min_tension_n")),
        max_phi_deviation_deg=float(get("episode_max_phi_deviation_deg")),
        max_spacing_error_deg=float(get("episode_max_spacing_error_deg")),
        max_halo_deviation_km=float(get("episode_max_halo_deviation_km")),
        delta_v_m_s=float(get("delta_v_m_s")),
        final_spin_n=float(get("spin_n")),
        waypoint_lengths_m=() if waypoint_lengths is None else tuple(
            tuple(float(x) for x in row) for row in waypoint_lengths
            if not np.isnan(row).any()),  # reached in time order: a prefix
    )
    fails = criteria.failures(ep, cfg)
    return replace(ep, success=not fails, failures=fails)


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
        """Fraction of successful episodes."""
        return float(self.values("success").mean())

    @property
    def end_reasons(self) -> collections.Counter:
        return collections.Counter(e.end_reason for e in self.episodes)

    def summary(self) -> dict[str, Any]:
        """The aggregates of the table: means over episodes, except the minimum tension (min
        over episodes) and the episode maxima (max over episodes: the worst episode)."""
        ret = self.values("episode_return")
        reason, count = self.end_reasons.most_common(1)[0]
        return {
            "policy": self.name,
            "episodes": len(self.episodes),
            "success_rate": self.success_rate,
            "return_mean": float(ret.mean()),
            "return_std": float(ret.std()),
            "final_length_error_m": float(self.values("final_length_error_m").mean()),
            "final_target_error_m": float(self.values("final_target_error_m").mean()),
            "min_tension_n": float(self.values("min_tension_n").min()),
            "max_phi_deviation_deg": float(self.values("max_phi_deviation_deg").max()),
            "max_spacing_error_deg": float(self.values("max_spacing_error_deg").max()),
            "max_halo_deviation_km": float(self.values("max_halo_deviation_km").max()),
            "delta_v_m_s": float(self.values("delta_v_m_s").mean()),
            "final_spin_n": float(self.values("final_spin_n").mean()),
            "most_common_end": reason,
            "most_common_end_count": count,
        }


def _g(x: float) -> str:
    return f"{x:.3g}"


def _f1(x: float) -> str:
    return f"{x:.1f}"


#: (summary key, markdown header) of the table's columns.
TABLE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("policy", "policy"),
    ("episodes", "episodes"),
    ("success_rate", "success"),
    ("return", "return (mean ± std)"),
    ("final_length_error_m", "length error at end vs schedule, mean (m)"),
    ("final_target_error_m", "length error at end vs last waypoint, mean (m)"),
    ("min_tension_n", "min tension, min (N)"),
    ("max_phi_deviation_deg", "max \\|φ−90°\\|, worst (deg)"),
    ("max_spacing_error_deg", "max spacing error, worst (deg)"),
    ("max_halo_deviation_km", "max halo deviation, worst (km)"),
    ("delta_v_m_s", "Δv, mean (m/s)"),
    ("final_spin_n", "spin at end, mean (n)"),
    ("most_common_end", "most common end"),
)


def _cell(key: str, s: dict[str, Any]) -> str:
    if key == "policy":
        return f"`{s['policy']}`"
    if key == "episodes":
        return str(s["episodes"])
    if key == "success_rate":
        return f"{100 * s['success_rate']:.0f} %"
    if key == "return":
        return f"{s['return_mean']:.1f} ± {s['return_std']:.1f}"
    if key == "most_common_end":
        return f"{s['most_common_end']} ({s['most_common_end_count']}/{s['episodes']})"
    if key in ("max_phi_deviation_deg", "max_spacing_error_deg", "final_spin_n"):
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
        criteria: the success criteria.
        policies: the evaluations, by policy label.
    """

    scenario: str
    env_id: str | None
    seed: int
    n_episodes: int
    overrides: dict[str, Any] = field(default_factory=dict)
    criteria: SuccessCriteria = field(default_factory=SuccessCriteria)
    policies: dict[str, PolicyEvaluation] = field(default_factory=dict)

    def summaries(self) -> list[dict[str, Any]]:
        return [p.summary() for p in self.policies.values()]

    def caption(self) -> str:
        label = self.env_id or self.scenario
        extra = "".join(f", {k} = {v}" for k, v in self.overrides.items())
        return (f"`{label}`, {self.n_episodes} episodes per policy (seeds {self.seed}–"
                f"{self.seed + self.n_episodes - 1}{extra}). Means over episodes; min tension "
                "is the smallest of all episodes, the max columns the worst episode's maximum. "
                f"{self.criteria.describe()}.")

    def to_markdown(self, caption: bool = True) -> str:
        """The table as markdown (with a one-paragraph caption below)."""
        rows = ["| " + " | ".join(h for _, h in TABLE_COLUMNS) + " |",
                "|" + "|".join("---" for _ in TABLE_COLUMNS) + "|"]
        for s in self.summaries():
            rows.append("| " + " | ".join(_cell(k, s) for k, _ in TABLE_COLUMNS) + " |")
        text = "\n".join(rows) + "\n"
        if caption:
            text += "\n" + self.caption() + "\n"
        return text

    def to_csv(self) -> str:
        """One row per policy (full precision)."""
        buf = io.StringIO()
        summaries = self.summaries()
        keys = list(summaries[0]) if summaries else []
        w = csv.DictWriter(buf, fieldnames=["scenario", *keys], lineterminator="\n")
        w.writeheader()
        for s in summaries:
            w.writerow({"scenario": self.scenario, **s})
        return buf.getvalue()

    def episodes_csv(self) -> str:
        """One row per (policy, episode)."""
        buf = io.StringIO()
        names = [f.name for f in EpisodeResult.__dataclass_fields__.values()]
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["scenario", "policy", *names])
        for p in self.policies.values():
            for e in p.episodes:
                row = []
                for n in names:
                    v = getattr(e, n)
                    row.append(_csv_cell(v))
                w.writerow([self.scenario, p.name, *row])
        return buf.getvalue()

    def write(self, out_dir: str | os.PathLike | None = None, *,
              markdown: str | os.PathLike | None = None,
              csv_path: str | os.PathLike | None = None) -> list[Path]:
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
            written.append(atomic_write_text(md_path, self.to_markdown()))
        if csv_file is not None:
            written.append(atomic_write_text(csv_file, self.to_csv()))
        return written


# ------------------------------------------------------------------------------------------
# running
# ------------------------------------------------------------------------------------------
def run_policy_batch(policy: SupportsPredict, venv: TetherFormationVectorEnv, seed: int,
                     options: Mapping[str, Any] | None = None,
                     criteria: SuccessCriteria | None = None, name: str = "policy"
                     ) -> PolicyEvaluation:
    """One episode per sub-env of ``venv`` (autoreset disabled), sub-env i seeded seed + i."""
    criteria = criteria or SuccessCriteria()
    if venv.autoreset_mode != AutoresetMode.DISABLED:
        raise ValueError("run_policy_batch needs a vector env with AutoresetMode.DISABLED")
    t0 = time.perf_counter()
    cfg = venv.config
    b = venv.num_envs
    opts = dict(options or {})
    obs, _ = venv.reset(seed=seed, options=opts or None)
    recorded = np.zeros(b, dtype=bool)
    returns = np.zeros(b)
    steps = np.zeros(b, dtype=np.int64)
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
        ended = terminated | truncated
        probe.update(info["time_days"], info["tether_length_m"], live)
        for i in np.flatnonzero(ended & live):
            results[i] = _episode_result(_row(info, i), cfg, seed + i, returns[i], steps[i],
                                         bool(terminated[i]), criteria, probe.lengths[i])
        recorded |= ended
        episode_start = ended
    return PolicyEvaluation(name, [r for r in results if r is not None],
                            time.perf_counter() - t0)


def run_scalar_episode(policy: SupportsPredict, env: TetherFormationEnv, seed: int,
                       options: Mapping[str, Any] | None = None,
                       criteria: SuccessCriteria | None = None) -> EpisodeResult:
    """One episode of the scalar env reset with ``seed`` (the reference of the batch runs)."""
    criteria = criteria or SuccessCriteria()
    obs, _ = env.reset(seed=seed, options=dict(options) if options else None)
    ret = 0.0
    steps = 0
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
        probe.update([info["time_days"]], [info["tether_length_m"]], [True])
        if terminated or truncated:
            return _episode_result(info.__getitem__, env.config, seed, ret, steps, terminated,
                                   criteria, probe.lengths[0])


def evaluate(policies: Mapping[str, SupportsPredict | str] | Sequence[str], scenario: str,
             n_episodes: int = 100, seed: int = DEFAULT_SEED, *,
             criteria: SuccessCriteria | None = None,
             options: Mapping[str, Any] | None = None, parallel: bool | None = None,
             **overrides: Any) -> EvaluationResult:
    """Run ``n_episodes`` held-out episodes of each policy on ``scenario``.

    Args:
        policies: ``{label: policy}`` (a policy may also be a :func:`make_policy` spec), or a
            list of specs (each its own label).
        scenario: a registered id, a short name (``"HaloDeployment"``), a scenario name
            (``"halo_deployment"``) or a YAML path.
        n_episodes: episodes per policy; all of a policy's run at once, one per sub-env.
        seed: episode i is reset with ``seed + i`` (training uses small seeds).
        criteria: what counts as a success (None: the defaults of :class:`SuccessCriteria`).
        options: randomisation overrides of every reset (as ``env.reset(options=...)``).
        parallel: numba threads over the sub-envs (None: when n_episodes >= 64).
        **overrides: scenario config overrides (``horizon_days=30``).
    """
    if not (isinstance(n_episodes, int | np.integer) and n_episodes >= 1):
        raise ValueError(f"n_episodes = {n_episodes!r} must be an integer >= 1")
    criteria = criteria or SuccessCriteria()
    env_id, scen = resolve_scenario(scenario)
    venv = TetherFormationVectorEnv(int(n_episodes), scenario=scen,
                                    autoreset_mode=AutoresetMode.DISABLED, parallel=parallel,
                                    **overrides)
    cfg = venv.config
    if isinstance(policies, Mapping):
        items = list(policies.items())
    else:
        if isinstance(policies, str):
            policies = [policies]
        items = [(str(p), p) for p in policies]
    if not items:
        raise ValueError("no policies to evaluate")
    built = [(name, make_policy(p, cfg) if isinstance(p, str | os.PathLike) else p)
             for name, p in items]
    result = EvaluationResult(cfg.name, env_id, int(seed), int(n_episodes), dict(overrides),
                              criteria)
    for name, policy in built:
        result.policies[name] = run_policy_batch(policy, venv, int(seed), options, criteria,
                                                 name)
    venv.close()
    return result


# ------------------------------------------------------------------------------------------
# files
# ------------------------------------------------------------------------------------------
def replace_between_markers(text: str, keys: Sequence[str], body: str) -> str:
    """``text`` with the lines between ``<!-- eval:KEY start -->`` and ``<!-- eval:KEY end
    -->`` replaced by ``body``, KEY the first of ``keys`` whose markers are in the text."""
    for key in keys:
        pattern = re.compile(r"(<!--\s*eval:" + re.escape(key) + r"\s+start\s*-->)(.*?)"
                             r"(<!--\s*eval:" + re.escape(key) + r"\s+end\s*-->)", re.DOTALL)
        if pattern.search(text):
            return pattern.sub(lambda m: m.group(1) + "\n" + body.strip("\n") + "\n"
                               + m.group(3), text, count=1)
    expected = " or ".join(f"'<!-- eval:{k} start -->' ... '<!-- eval:{k} end -->'"
                           for k in keys)
    raise ValueError(f"markers not found: expected {expected}")


def marker_keys(scenario: str, env_id: str | None) -> list[str]:
    """The names a README's eval markers may use: the scenario name, the short name, the id."""
    keys = [scenario]
    if env_id:
        keys += [env_id.removeprefix("TetherGym/").removesuffix("-v1"), env_id]
    return keys


def update_readme(path: str | os.PathLike, result: EvaluationResult) -> Path:
    """Replace the result's marked section of ``path`` with its markdown table (atomically)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"--readme {str(path)!r} does not exist")
    keys = marker_keys(result.scenario, result.env_id)
    try:
        new = replace_between_markers(p.read_text(encoding="utf-8"), keys, result.to_markdown())
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from None
    return atomic_write_text(p, new)


# ------------------------------------------------------------------------------------------
# CLI
# ------------------------------------------------------------------------------------------
def _parse_set(items: Sequence[str]) -> dict[str, Any]:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--set {item!r}: expected KEY=VALUE (e.g. horizon_days=100)")
        out[key.strip()] = yaml.safe_load(value)
    return out


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m agents.evaluate",
        description="Evaluate policies on held-out seeds of a tether-gym scenario.")
    p.add_argument("--scenario", required=True,
                   help="registered id, short name (HaloDeployment), scenario name or YAML path")
    p.add_argument("--policies", nargs="+", required=True, metavar="POLICY",
                   help=f"{', '.join(POLICY_NAMES)} (name:key=value,... for arguments) or the "
                        "path of an SB3 model .zip")
    p.add_argument("--episodes", type=int, default=100, help="episodes per policy (100)")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED,
                   help=f"first seed; episode i uses seed + i ({DEFAULT_SEED})")
    p.add_argument("--out", type=Path, default=None,
                   help="directory for <scenario>.md, <scenario>.csv and <scenario>_episodes.csv")
    p.add_argument("--markdown", type=Path, default=None, help="markdown table file")
    p.add_argument("--csv", type=Path, default=None, help="CSV table file")
    p.add_argument("--readme", type=Path, default=None,
                   help="replace the table between <!-- eval:<scenario> start/end --> markers")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                   help="scenario config overrides (horizon_days=100)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        overrides = _parse_set(args.set)
        if args.readme is not None:  # check the markers before a long run
            if not args.readme.is_file():
                raise FileNotFoundError(f"--readme {str(args.readme)!r} does not exist")
            env_id, scen = resolve_scenario(args.scenario)
            name = load_scenario(scen).name if scen.endswith((".yaml", ".yml")) else scen
            try:
                replace_between_markers(args.readme.read_text(encoding="utf-8"),
                                        marker_keys(name, env_id), "")
            except ValueError as exc:
                raise ValueError(f"{args.readme}: {exc}") from None
        result = evaluate(args.policies, args.scenario, args.episodes, args.seed, **overrides)
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    md = result.to_markdown()
    print(md)
    for p in result.policies.values():
        print(f"{p.name}: {len(p.episodes)} episodes in {p.wall_time_s:.2f} s; ends "
              f"{dict(p.end_reasons)}")
    written = result.write(args.out, markdown=args.markdown, csv_path=args.csv)
    if args.readme is not None:
        try:
            written.append(update_readme(args.readme, result))
        except ValueError as exc:
            parser.error(str(exc))
    for path in written:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
