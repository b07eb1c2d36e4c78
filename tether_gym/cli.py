"""The ``tether-gym`` command: replay, evaluate, reproduce and benchmark.

Each subcommand delegates to the module that owns it:

==============  ==================================================================
subcommand      runs
==============  ==================================================================
``replay``      one episode of a policy, recorded to an ``.rrd`` file
                (:func:`tether_gym.replay.record_episode`); open it with ``rerun FILE``
``evaluate``    :mod:`tether_gym.agents.evaluate` (policies over held-out seeds)
``reproduce``   ``python -m tether_gym.reproduce`` (the paper's numbers; ``--figures``)
``benchmark``   ``benchmarks/bench_<name>.py`` (``physics``, ``envs``, ``replay``)
==============  ==================================================================

Examples::

    tether-gym replay --policy exponential --scenario HaloDeployment --out deploy.rrd
    tether-gym replay --policy agents/pretrained/halo_deployment_ppo_residual.zip --out agent.rrd
    tether-gym evaluate --scenario HaloRetrieval --policies exponential classical
    tether-gym reproduce --equations paper
    tether-gym benchmark envs --quick
"""

from __future__ import annotations

import argparse
import runpy
import sys
from collections.abc import Sequence
from pathlib import Path

from tether_gym.overrides import parse_assignments

BENCHMARKS = ("physics", "envs", "replay", "training_speed", "stock_ppo")
BENCHMARK_DIR = Path(__file__).resolve().parents[1] / "benchmarks"


def _parse_overrides(items: Sequence[str]) -> dict:
    try:
        return parse_assignments(items, "--set")
    except ValueError as exc:
        raise SystemExit(f"tether-gym: error: {exc}") from None


def _replay(args: argparse.Namespace) -> int:
    from tether_gym.agents.base import resolve_scenario
    from tether_gym.agents.evaluate import make_policy
    from tether_gym.envs.config import ConfigError, load_scenario
    from tether_gym.replay import record_episode

    overrides = _parse_overrides(args.set)
    try:
        _, scenario = resolve_scenario(args.scenario)
        cfg = load_scenario(scenario, **overrides)
        policy = make_policy(args.policy, cfg)
        summary = record_episode(policy, args.scenario, args.out, seed=args.seed,
                                 max_steps=args.max_steps, **overrides)
    except (ConfigError, ValueError, FileNotFoundError) as exc:
        print(f"tether-gym replay: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {summary['path']}: {summary['steps']} steps, return {summary['return']:.2f}, "
          f"end: {summary['termination_reason'] or 'truncated'}  (open it with: rerun "
          f"{summary['path']})")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tether-gym", description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Run `tether-gym <subcommand> --help` for each subcommand's options.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="SUBCOMMAND")
    rp = sub.add_parser("replay", help="record one episode of a policy to an .rrd file",
                        description="Record one episode of a policy (a law name: constant, "
                                    "linear, exponential; classical; or a path to an SB3 "
                                    ".zip) to a rerun .rrd file; open it with `rerun FILE`.")
    rp.add_argument("--policy", default="exponential",
                    help="constant, linear, exponential, classical, or a path to an SB3 zip "
                         "(default exponential)")
    rp.add_argument("--scenario", default="HaloDeployment",
                    help="short name (HaloDeployment), id or scenario name (default "
                         "HaloDeployment)")
    rp.add_argument("--out", default="episode.rrd", help="the .rrd file to write")
    rp.add_argument("--seed", type=int, default=0, help="reset seed (default 0)")
    rp.add_argument("--max-steps", type=int, default=None, help="stop after this many steps")
    rp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="scenario override, e.g. horizon_days=30 (repeatable)")
    for name, help_text in (("train", "train an SB3 agent (python train.py)"),
                            ("evaluate", "evaluate policies over held-out seeds "
                                         "(python -m tether_gym.agents.evaluate)"),
                            ("reproduce", "the paper's numbers and figures "
                                          "(python -m tether_gym.reproduce)"),
                            ("sweep", "a grid of settings x seeds on Ray Tune (needs the [ray] "
                                      "extra; python -m tether_gym.training.sweep)")):
        p = sub.add_parser(name, help=help_text, add_help=False)
        p.add_argument("rest", nargs=argparse.REMAINDER)
    bp = sub.add_parser("benchmark", help="run a benchmark (benchmarks/bench_<name>.py)",
                        add_help=False)
    bp.add_argument("rest", nargs=argparse.REMAINDER)
    return parser


def _benchmark(rest: list[str]) -> int:
    if not rest or rest[0] in ("-h", "--help"):
        print(f"usage: tether-gym benchmark {{{','.join(BENCHMARKS)}}} [options]\n\n"
              "Runs benchmarks/bench_<name>.py; `tether-gym benchmark envs --help` shows its "
              "options (e.g. --quick, --json PATH).")
        return 0
    name, args = rest[0], rest[1:]
    if name not in BENCHMARKS:
        print(f"tether-gym benchmark: error: unknown benchmark {name!r}: allowed "
              f"{', '.join(BENCHMARKS)}", file=sys.stderr)
        return 2
    path = BENCHMARK_DIR / f"bench_{name}.py"
    if not path.is_file():
        print(f"tether-gym benchmark: error: {path} not found (the benchmarks live in the "
              "repository checkout; install with `pip install -e .`)", file=sys.stderr)
        return 2
    module = runpy.run_path(str(path), run_name="tether_gym_benchmark")
    return int(module["main"](args) or 0)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    # the delegating subcommands pass everything after their name to their module's own parser
    if argv and argv[0] == "evaluate":
        from tether_gym.agents.evaluate import main as evaluate_main

        sys.argv[0] = "tether-gym evaluate"
        return int(evaluate_main(argv[1:]) or 0)
    if argv and argv[0] == "train":
        from tether_gym.training import main as train_main

        sys.argv[0] = "tether-gym train"
        return int(train_main(argv[1:]) or 0)
    if argv and argv[0] == "reproduce":
        from tether_gym.reproduce import main as reproduce_main

        sys.argv[0] = "tether-gym reproduce"
        return int(reproduce_main(argv[1:]) or 0)
    if argv and argv[0] == "sweep":
        from tether_gym.training.sweep import main as sweep_main

        sys.argv[0] = "tether-gym sweep"
        return int(sweep_main(argv[1:]) or 0)
    if argv and argv[0] == "benchmark":
        return _benchmark(argv[1:])
    args = build_parser().parse_args(argv)
    return _replay(args)


if __name__ == "__main__":
    raise SystemExit(main())
