"""The ``tether-gym evaluate`` command: evaluate policies on held-out seeds of a scenario, or
the panel of policies on every task, and write the tables.

CLI (``python -m tether_gym.agents.evaluate`` is the same command)::

    tether-gym evaluate --scenario HaloDeployment \\
        --policies exponential classical classical:noise=0.01 runs/ppo/model.zip \\
        --episodes 100 --seed 10000 --out results/ [--markdown FILE] [--csv FILE] \\
        [--readme README.md] [--wide] [--set horizon_days=100 ...]

    tether-gym evaluate --panel [--version 2] [--tasks HaloDeployment ...] \\
        [--episodes 100] [--readme README.md] [--out results/]

``--out`` writes ``<scenario>.md``, ``<scenario>.csv`` (one row per policy) and
``<scenario>_episodes.csv`` (one row per episode), or for the panel ``panel.md``,
``panel.csv`` and ``panel_episodes.csv``; ``--readme`` replaces the text between
``<!-- eval:<scenario> start -->`` and ``<!-- eval:<scenario> end -->`` (``<scenario>`` the
scenario name, e.g. ``halo_deployment``, or its short name ``HaloDeployment``), for the panel
between ``<!-- panel:<Task> start -->`` and ``<!-- panel:<Task> end -->`` of every task
(``--version 2``, the panel of the v2 tasks and agents: ``<!-- panel_v2:<Task> start -->``).
The markers are checked before the run.  Markdown tables are compact (``--wide``: every column;
the CSV files always have every column).  Every file is written atomically (a temporary file
in the same directory, then ``os.replace``).

The work is done by the modules below; this one re-exports their public names, so
``from tether_gym.agents.evaluate import evaluate, make_policy, ...`` keeps working:

- :mod:`tether_gym.agents.simple`: ``zero``, ``random`` and the noise wrappers
  (:class:`NoisyPolicy`, :class:`ObservationNoisePolicy`), seeded per episode.
- :mod:`tether_gym.agents.policies`: :func:`make_policy`, a policy from its spec
  (``classical:noise=0.01``, the path of an SB3 ``.zip``, ...).
- :mod:`tether_gym.agents.runner`: the episodes on the vector env (:func:`evaluate`,
  :func:`run_policy_batch`, :func:`run_scalar_episode`); success is the env's
  ``info["is_success"]``.
- :mod:`tether_gym.agents.results`: the episode rows, the aggregates and the markdown / CSV
  tables (:class:`EvaluationResult`, :func:`describe_success`).
- :mod:`tether_gym.agents.panel`: the panel (:data:`PANEL_TASKS`, :func:`panel_policies`,
  :func:`evaluate_panel`).
- :mod:`tether_gym.agents.readme`: the README sections between markers
  (:func:`update_readme`, :func:`update_readme_panel`).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tether_gym.agents.base import resolve_scenario
from tether_gym.agents.panel import (
    PANEL_NOISE,
    PANEL_TASKS,
    PANEL_VERSIONS,
    PAPER_LAW,
    PRETRAINED_DIR,
    evaluate_panel,
    panel_markdown,
    panel_marker_prefix,
    panel_policies,
    panel_task_id,
    shipped_agents,
)
from tether_gym.agents.policies import POLICY_NAMES, make_policy
from tether_gym.agents.readme import (
    check_readme,
    marker_keys,
    replace_between_markers,
    rewrite_between_markers,
    update_readme,
    update_readme_panel,
)
from tether_gym.agents.results import (
    COMPACT_COLUMNS,
    MISSION_COLUMNS,
    TABLE_COLUMNS,
    EpisodeResult,
    EvaluationResult,
    PolicyEvaluation,
    SuccessCriteria,
    describe_success,
)
from tether_gym.agents.runner import DEFAULT_SEED, evaluate, run_policy_batch, run_scalar_episode
from tether_gym.agents.simple import (
    NoisyPolicy,
    ObservationNoisePolicy,
    RandomPolicy,
    ZeroPolicy,
    seed_policy_episodes,
)
from tether_gym.envs.config import load_scenario
from tether_gym.io import atomic_write_text
from tether_gym.overrides import parse_assignments
from tether_gym.registration import task_stem

__all__ = ["COMPACT_COLUMNS", "DEFAULT_SEED", "MISSION_COLUMNS", "PANEL_NOISE", "PANEL_TASKS",
           "PANEL_VERSIONS", "PAPER_LAW", "POLICY_NAMES", "PRETRAINED_DIR", "TABLE_COLUMNS",
           "EpisodeResult", "EvaluationResult", "NoisyPolicy", "ObservationNoisePolicy",
           "PolicyEvaluation", "RandomPolicy", "SuccessCriteria", "ZeroPolicy", "build_parser",
           "check_readme", "describe_success", "evaluate", "evaluate_panel", "main", "make_policy",
           "marker_keys", "panel_marker_prefix", "panel_markdown", "panel_policies",
           "panel_task_id", "replace_between_markers", "rewrite_between_markers",
           "run_policy_batch", "run_scalar_episode", "seed_policy_episodes", "shipped_agents",
           "task_stem", "update_readme", "update_readme_panel"]


def _parse_set(items: Sequence[str]) -> dict[str, Any]:
    return parse_assignments(items, "--set")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="tether-gym evaluate",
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
    p.add_argument("--version", type=int, default=1, choices=PANEL_VERSIONS,
                   help="the panel's task version: 1 (TetherGym/<Task>-v1 and the v1 agents; "
                        "README markers <!-- panel:<Task> ... -->) or 2 "
                        "(TetherGymPreview/<Task>-v2 and the v2 agents; <!-- panel_v2:<Task> "
                        "... -->)"),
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



def _progress(line: str) -> None:
    print(line, flush=True)


def _main_panel(parser: argparse.ArgumentParser, args: argparse.Namespace,
                overrides: dict[str, Any]) -> int:
    if args.scenario or args.policies or args.markdown or args.csv or args.wide:
        parser.error("--panel takes --version, --tasks, --episodes, --seed, --out, --readme "
                     "and --set, not --scenario, --policies, --markdown, --csv or --wide")
    tasks = list(dict.fromkeys(args.tasks))
    prefix = panel_marker_prefix(args.version)
    try:
        if args.readme is not None:
            check_readme(args.readme, prefix, [[t] for t in tasks])
        t0 = time.perf_counter()
        results = evaluate_panel(tasks, args.episodes, args.seed, version=args.version,
                                 progress=_progress, **overrides)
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
        written.append(update_readme_panel(args.readme, results, prefix=prefix))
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
    if args.version != 1:
        parser.error("--version chooses the panel's tasks: it needs --panel (for one "
                     "scenario, give its id: --scenario TetherGymPreview/HaloRetrieval-v2)")
    if not args.scenario or not args.policies:
        parser.error("--scenario and --policies are required (or --panel)")
    try:
        if args.readme is not None:  # check the markers before a long run
            env_id, scen = resolve_scenario(args.scenario)
            name = load_scenario(scen).name if scen.endswith((".yaml", ".yml")) else scen
            check_readme(args.readme, "eval", [marker_keys(name, env_id)])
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
