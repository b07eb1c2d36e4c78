"""How much each policy loses under documented shifts from its training conditions.

    python -m tether_gym.agents.robustness --tasks HaloRetrieval --policies classical \\
        agents/pretrained/halo_retrieval_ppo_residual.zip [--episodes 100] [--readme README.md]

Each policy runs the held-out seeds 10000-10099 of its task, once as trained and once under
each shift (:func:`shifts`), all drawn at reset through ``reset(options=...)`` except the
sensor noise:

- ``injection x2``: the injection box twice the scenario's per axis (0.1 km and 1e-5 m/s
  where the scenario has none).  On HaloStationkeeping it reaches |c| = 0.83 km along the
  unstable mode, beyond the 0.63 km that along-line firing can catch (docs/environments.md):
  some loss is physics, not the policy.
- ``mass ratio 0.25``: every subsatellite's m_i/m at 0.25 instead of the scenario's masses
  (1/3 on every task), total mass kept.
- ``spin -20 %``: the initial spin range scaled by 0.8 (tasks that ask for spin).
- ``obs noise 0.01``: Gaussian noise of std 0.01 on every observation component (each of
  order one), seeded per episode (:class:`agents.evaluate.ObservationNoisePolicy`).

The table gives the success rate per shift and, in brackets, the change from the nominal row.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from tether_gym.agents.base import resolve_scenario
from tether_gym.agents.evaluate import (
    DEFAULT_SEED,
    ObservationNoisePolicy,
    evaluate,
    make_policy,
    replace_between_markers,
    task_stem,
)
from tether_gym.envs.config import ScenarioConfig

#: the README section the table replaces: <!-- robustness:table start --> ... end -->
MARKER_PREFIX, MARKER_KEY = "robustness", "table"
OBS_NOISE = 0.01


def shifts(cfg: ScenarioConfig) -> dict[str, tuple[dict[str, Any], float]]:
    """``{name: (reset options, observation noise std)}`` of ``cfg``'s task."""
    rz = cfg.randomization
    pos = 2.0 * rz.injection_position_km if rz.injection_position_km > 0 else 0.1
    vel = 2.0 * rz.injection_velocity_m_s if rz.injection_velocity_m_s > 0 else 1e-5
    out: dict[str, tuple[dict[str, Any], float]] = {
        "nominal": ({}, 0.0),
        "injection x2": ({"injection_position_km": pos, "injection_velocity_m_s": vel}, 0.0),
        "mass ratio 0.25": ({"mass_ratio_range": [0.25, 0.25]}, 0.0),
    }
    if cfg.task.target_spin_nmean > 0:
        lo, hi = (rz.spin_range_nmean if rz.spin_range_nmean is not None
                  else (cfg.formation.spin_nmean,) * 2)
        out["spin -20 %"] = ({"spin_range_nmean": [0.8 * lo, 0.8 * hi]}, 0.0)
    out[f"obs noise {OBS_NOISE:g}"] = ({}, OBS_NOISE)
    return out


def robustness(policies: Sequence[str], task: str, n_episodes: int = 100,
               seed: int = DEFAULT_SEED) -> dict[str, dict[str, float]]:
    """``{policy: {shift: success rate}}`` on ``task``."""
    from tether_gym.envs.vector_env import TetherFormationVectorEnv

    _, scenario = resolve_scenario(task)
    probe = TetherFormationVectorEnv(1, scenario=scenario)
    cfg, low, high = probe.config, probe.single_observation_space.low, \
        probe.single_observation_space.high
    probe.close()
    table: dict[str, dict[str, float]] = {str(p): {} for p in policies}
    for name, (options, noise) in shifts(cfg).items():
        built = {}
        for spec in policies:
            policy = make_policy(spec, cfg)
            if noise > 0:
                policy = ObservationNoisePolicy(policy, noise, low=low, high=high)
            built[str(spec)] = policy
        result = evaluate(built, task, n_episodes=n_episodes, seed=seed,
                          options=options or None)
        for label, ev in result.policies.items():
            table[label][name] = ev.success_rate
    return table


def _label(spec: str) -> str:
    p = Path(spec)
    return f"pretrained/{p.stem}" if p.suffix == ".zip" else spec


def markdown(tables: Mapping[str, Mapping[str, Mapping[str, float]]], n_episodes: int) -> str:
    out = []
    for task, table in tables.items():
        names = list(next(iter(table.values())))
        out.append(f"#### {task}\n")
        out.append("| policy | " + " | ".join(names) + " |")
        out.append("|---|" + "---|" * len(names))
        for policy, row in table.items():
            nominal = row["nominal"]
            cells = [f"{100 * nominal:.0f} %"] + [
                f"{100 * row[n]:.0f} % ({100 * (row[n] - nominal):+.0f})" for n in names[1:]]
            out.append(f"| `{_label(policy)}` | " + " | ".join(cells) + " |")
        out.append("")
    out.append(f"Success on the held-out seeds ({n_episodes} episodes per cell) under each shift "
               "of `agents/robustness.py`; in brackets the change from the nominal column, in "
               "points.")
    return "\n".join(out) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tether_gym.agents.robustness",
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", nargs="+", required=True)
    parser.add_argument("--policies", nargs="+", required=True,
                        help="make_policy specs; a .zip path applies to the task it names in "
                             "its file name (halo_retrieval_ppo_residual.zip: HaloRetrieval); "
                             "any other .zip is skipped with a note")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED)
    parser.add_argument("--readme", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes = {args.episodes}: allowed an integer >= 1")
    tables = {}
    for task in args.tasks:
        mine = [p for p in args.policies
                if not p.endswith(".zip") or Path(p).name.startswith(task_stem(task) + "_")]
        for p in sorted(set(args.policies) - set(mine)):
            if not any(Path(p).name.startswith(task_stem(t) + "_") for t in args.tasks):
                print(f"note: {p} names none of the tasks {args.tasks}; skipped")
        if not mine:
            print(f"note: no policy for {task}; skipped")
            continue
        tables[task] = robustness(mine, task, args.episodes, args.seed)
        print(f"{task}: done", flush=True)
    text = markdown(tables, args.episodes)
    print(text)
    if args.readme is not None:
        from tether_gym.io import atomic_write_text

        try:
            body = replace_between_markers(args.readme.read_text(), [MARKER_KEY], text,
                                           prefix=MARKER_PREFIX)
        except ValueError as exc:
            parser.error(f"{args.readme}: {exc}")
        atomic_write_text(args.readme, body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
