"""The results of an evaluation: episode rows, per-policy aggregates and their tables.

- :class:`EpisodeResult`: one episode's outcome (SI units), from the info of its last step.
- :class:`PolicyEvaluation`: every episode of one policy and their aggregates
  (:meth:`~PolicyEvaluation.summary`: success rate, return, most common failure, ...).
- :class:`EvaluationResult`: several policies on one scenario's held-out seeds, rendered as
  markdown (:meth:`~EvaluationResult.to_markdown`: compact by default, every column with
  ``wide``, the mission metrics with ``mission``) and CSV (one row per policy, or per episode),
  written atomically by :meth:`~EvaluationResult.write` (a temporary file in the same
  directory, then ``os.replace``).

**Success is the env's**: the tables report the last step's ``info["is_success"]``;
:func:`describe_success` words the scenario's ``success`` section
(:class:`~tether_gym.envs.config.SuccessConfig`) for the captions.
"""

from __future__ import annotations

import collections
import csv
import io
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tether_gym.envs import core
from tether_gym.envs.config import ScenarioConfig, SuccessConfig
from tether_gym.io import atomic_write_text

__all__ = ["COMPACT_COLUMNS", "MISSION_COLUMNS", "TABLE_COLUMNS", "EpisodeResult",
           "EvaluationResult", "PolicyEvaluation", "SuccessCriteria", "describe_success"]

#: The env's success criterion (``cfg.success``); the old name, kept for its importers.
SuccessCriteria = SuccessConfig


def describe_success(success: SuccessConfig, cfg: ScenarioConfig | None = None) -> str:
    """The env's success criterion in one line, from ``cfg.success`` (for the captions).

    With the scenario ``cfg``, the conditions it does not check are left out (the spin of a
    scenario without target spin, the intermediate waypoints of a schedule without any).
    """
    if cfg is not None and cfg.goal.goal_enabled:
        return ("success = the env's `is_success`: at the end of the goal's budget (no slack, "
                f"collision or halo exit before it) every length within "
                f"max({success.length_tolerance_m:g} m, "
                f"{100 * success.length_tolerance_fraction:g} %) of the goal's and the "
                f"inertial spin θ'+1 within {100 * cfg.goal.goal_spin_tolerance:g} % of the "
                f"goal's, max |φ−90°| ≤ {success.max_phi_deviation_deg:g}°, max spacing error "
                f"≤ {success.max_spacing_error_deg:g}°, max halo deviation ≤ "
                f"{success.halo_tolerance_km:g} km")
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
        goal_kind: goal-conditioned scenarios: the kind of the episode's goal
            (``info["goal_kind"]``: deploy, retrieve, asymmetric, spin change); else "".
            There the final errors are against the goal's lengths.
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
    goal_kind: str = ""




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

    def success_by_kind(self) -> dict[str, tuple[int, int]]:
        """Goal-conditioned scenarios: (successes, episodes) per kind of goal."""
        out: dict[str, tuple[int, int]] = {}
        for e in self.episodes:
            k, n = out.get(e.goal_kind, (0, 0))
            out[e.goal_kind] = (k + int(e.success), n + 1)
        return out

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
        if self.config is not None and self.config.goal.goal_enabled:
            text += "\n" + self.kind_markdown()
        return text

    def kind_markdown(self) -> str:
        """Goal-conditioned scenarios: success by kind of goal, one row per policy (the
        episodes of each kind among the evaluated goals in the header)."""
        from tether_gym.envs.goal import GOAL_KINDS

        counts = {k: 0 for k in GOAL_KINDS}
        for ev in self.policies.values():
            for kind, (_, n) in ev.success_by_kind().items():
                counts[kind] = max(counts.get(kind, 0), n)
        kinds = [k for k in GOAL_KINDS if counts[k]]
        rows = ["| policy | all | " + " | ".join(f"{k} ({counts[k]})" for k in kinds) + " |",
                "|" + "---|" * (len(kinds) + 2)]
        for name, ev in self.policies.items():
            by = ev.success_by_kind()
            cells = [f"{100 * by[k][0] / by[k][1]:.0f} %" if k in by else "–" for k in kinds]
            rows.append(f"| `{name}` | {100 * ev.success_rate:.0f} % | " + " | ".join(cells)
                        + " |")
        return "\n".join(rows) + "\n\nSuccess by kind of goal (`info[\"goal_kind\"]`).\n"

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


