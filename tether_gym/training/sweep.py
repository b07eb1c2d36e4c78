"""``tether-gym sweep``: a grid of training and scenario settings x seeds on Ray Tune (issue 15).

    tether-gym sweep --scenario HaloRetrieval --algo ppo --grid reward.spin_weight=0.2,2.0 \\
        --seeds 0,1 --total-timesteps 4096 --out sweeps/demo

Each trial is one ``train.py`` run (SB3), its run directory under ``<out>/trials/`` as
``train.py`` writes it.  A ``--grid KEY=V1,V2,...`` whose key is a scenario setting (a leaf name
such as ``spin_weight``, or ``section.leaf`` such as ``reward.spin_weight``) becomes an
``--env-override``, any other key a training ``--set`` (``learning_rate``, ``ent_coef``, ...);
several ``--grid`` flags span their product.  Trials are scored on the **validation** seeds
(``eval_seed`` 5000, 32 episodes by default), never on the held-out 10000+ of the README.

Writes ``<out>/results.csv`` and ``results.md`` (one row per trial: its settings, seed, success
rate, mean return, wall time and run directory, then the mean over seeds per setting), and
``<out>/best.yaml``: the best setting's training config (highest mean success, then return),
keyed by the scenario's short name, which ``train.py --config <out>/best.yaml`` accepts.
Needs the ``[ray]`` extra; ``--address`` runs it on a cluster (the default is a local Ray).
"""

from __future__ import annotations

import argparse
import csv
import io
import itertools
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from tether_gym.envs import ConfigError
from tether_gym.envs.config import LEAF_SECTION
from tether_gym.io import atomic_write_text
from tether_gym.overrides import parse_assignment
from tether_gym.registration import resolve_env_id, short_name

__all__ = ["build_parser", "grid_points", "main", "run_sweep"]

#: Where and how the trials are scored: the validation range, never the held-out seeds.
VALIDATION_SEED = 5000
VALIDATION_EPISODES = 32


def _split_key(key: str) -> tuple[str, str]:
    """("env", leaf) for a scenario setting (``leaf`` or ``section.leaf``), else ("train", key)."""
    leaf = key.split(".", 1)[1] if "." in key and key.split(".", 1)[0] in set(
        LEAF_SECTION.values()) else key
    if leaf in LEAF_SECTION:
        return "env", leaf
    return "train", key


def grid_points(grid: Sequence[str]) -> list[dict[str, Any]]:
    """The product of ``--grid KEY=V1,V2`` flags: a list of {key: value} (YAML values)."""
    axes = []
    for item in grid:
        key, _, raw = str(item).partition("=")
        if not key or not raw:
            raise ConfigError(f"--grid {item!r}: expected KEY=V1,V2,... (e.g. "
                              "reward.spin_weight=0.2,2.0)")
        values = [parse_assignment(f"{key}={v}", "--grid")[1] for v in raw.split(",")]
        axes.append([(key.strip(), v) for v in values])
    return [dict(combo) for combo in itertools.product(*axes)] if axes else [{}]


def _trial_argv(point: dict[str, Any], seed: int, scenario: str, algo: str, total: int | None,
                out: Path, extra_sets: Sequence[str], env_overrides: Sequence[str] = ()
                ) -> list[str]:
    argv = ["--scenario", scenario, "--algo", algo, "--seed", str(seed), "--out", str(out),
            "--no-progress-bar", "--set", f"eval_seed={VALIDATION_SEED}",
            "--set", f"n_eval_episodes={VALIDATION_EPISODES}"]
    for item in extra_sets:
        argv += ["--set", item]
    for item in env_overrides:
        argv += ["--env-override", item]
    if total is not None:
        argv += ["--total-timesteps", str(total)]
    for key, value in point.items():
        kind, name = _split_key(key)
        flag = "--env-override" if kind == "env" else "--set"
        argv += [flag, f"{name}={json.dumps(value)}"]  # JSON is YAML: the trial reads it back
    return argv


def _run_trial(config: dict[str, Any]) -> dict[str, Any]:
    """One Tune trial: train.py in this worker, then its validation score."""
    import time

    from tether_gym.training import parse_args, train

    t0 = time.perf_counter()
    run_dir = train(parse_args(config["argv"]))
    rows = list(csv.DictReader(io.StringIO((Path(run_dir) / "evaluation.csv").read_text())))
    mine = next(r for r in rows if r["policy"] == config["algo"])  # evaluate_run's label
    return {"success_rate": float(mine["success_rate"]),
            "return_mean": float(mine["return_mean"]),
            "wall_s": round(time.perf_counter() - t0, 1), "run_dir": str(run_dir)}


def run_sweep(scenario: str, algo: str, grid: Sequence[str], seeds: Sequence[int],
              total_timesteps: int | None, out: Path, address: str | None = None,
              extra_sets: Sequence[str] = (), cpus_per_trial: float = 1.0,
              env_overrides: Sequence[str] = ()) -> dict[str, Any]:
    """Run the sweep on Ray Tune and write the tables and best.yaml (module docstring)."""
    try:
        import ray
        from ray import tune
    except ImportError:
        raise ConfigError('tether-gym sweep needs Ray Tune: pip install -e ".[ray]"') from None
    env_id = resolve_env_id(scenario)
    points = grid_points(grid)
    out = Path(out).resolve()
    trials_dir = out / "trials"
    trials_dir.mkdir(parents=True, exist_ok=True)
    configs = [{"point": p, "seed": s, "algo": algo,
                "argv": _trial_argv(p, s, env_id, algo, total_timesteps, trials_dir,
                                    extra_sets, env_overrides)}
               for p in points for s in seeds]

    def trainable(config):
        tune.report(_run_trial(config["trial"]))

    started = not ray.is_initialized()
    if started:
        ray.init(address=address, include_dashboard=False, log_to_driver=False,
                 ignore_reinit_error=True)
    try:
        tuner = tune.Tuner(
            tune.with_resources(trainable, {"cpu": cpus_per_trial}),
            param_space={"trial": tune.grid_search(configs)},
            tune_config=tune.TuneConfig(metric="success_rate", mode="max"),
            run_config=tune.RunConfig(storage_path=str(out / "tune"), name="sweep",
                                      verbose=0))
        grid_result = tuner.fit()
    finally:
        if started:
            ray.shutdown()
    rows = []
    for res in grid_result:
        if res.error is not None:
            raise RuntimeError(f"a sweep trial failed: {res.error}")
        cfg = res.config["trial"]
        rows.append({**{k: cfg["point"][k] for k in cfg["point"]}, "seed": cfg["seed"],
                     "success_rate": res.metrics["success_rate"],
                     "return_mean": res.metrics["return_mean"],
                     "wall_s": res.metrics["wall_s"], "run_dir": res.metrics["run_dir"]})
    keys = list(points[0])
    rows.sort(key=lambda r: ([str(r[k]) for k in keys], r["seed"]))
    summary = []
    for p in points:
        mine = [r for r in rows if all(r[k] == p[k] for k in keys)]
        summary.append({**p, "seeds": len(mine),
                        "success_rate": sum(r["success_rate"] for r in mine) / len(mine),
                        "return_mean": sum(r["return_mean"] for r in mine) / len(mine)})
    best = max(summary, key=lambda r: (r["success_rate"], r["return_mean"]))
    _write_tables(out, keys, rows, summary)
    _write_best(out, env_id, algo, best, rows, keys)
    return {"rows": rows, "summary": summary, "best": best}


def _write_tables(out: Path, keys: list[str], rows: list[dict], summary: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([*keys, "seed", "success_rate", "return_mean", "wall_s", "run_dir"])
    for r in rows:
        w.writerow([*(r[k] for k in keys), r["seed"], r["success_rate"], r["return_mean"],
                    r["wall_s"], r["run_dir"]])
    atomic_write_text(out / "results.csv", buf.getvalue())
    head = [*keys, "seed", "success (validation)", "return", "wall time [s]"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append("| " + " | ".join([*(str(r[k]) for k in keys), str(r["seed"]),
                                        f"{r['success_rate']:.0%}", f"{r['return_mean']:.3f}",
                                        f"{r['wall_s']:.0f}"]) + " |")
    lines += ["", "Mean over seeds:", "", "| " + " | ".join([*keys, "seeds", "success",
                                                             "return"]) + " |",
              "|" + "---|" * (len(keys) + 3)]
    for r in summary:
        lines.append("| " + " | ".join([*(str(r[k]) for k in keys), str(r["seeds"]),
                                        f"{r['success_rate']:.0%}",
                                        f"{r['return_mean']:.3f}"]) + " |")
    lines += ["", f"Scored on the validation seeds {VALIDATION_SEED}+ ({VALIDATION_EPISODES} "
                  "episodes per trial), never the held-out 10000+."]
    atomic_write_text(out / "results.md", "\n".join(lines) + "\n")


def _write_best(out: Path, env_id: str, algo: str, best: dict, rows: list[dict],
                keys: list[str]) -> None:
    """best.yaml: the resolved training config of the best setting's first trial (its run
    directory's config.yaml), without the run's identity and the sweep's validation scoring,
    so that ``train.py --config best.yaml`` trains that setting and evaluates it held-out."""
    trial = next(r for r in rows if all(r[k] == best[k] for k in keys))
    saved = yaml.safe_load((Path(trial["run_dir"]) / "config.yaml").read_text())["train"]
    drop = ("algo", "scenario", "seed", "config_file", "eval_seed", "n_eval_episodes")
    block = {k: v for k, v in saved.items() if k not in drop}
    header = (f"# The best setting of `tether-gym sweep` ({algo}, {env_id}): "
              + ", ".join(f"{k} = {best[k]!r}" for k in keys)
              + f"; mean validation success {best['success_rate']:.0%}, return "
              f"{best['return_mean']:.3f} over {best['seeds']} seed(s).\n# Use: python train.py "
              f"--algo {algo} --scenario {short_name(env_id)} --config {out / 'best.yaml'}\n")
    atomic_write_text(out / "best.yaml", header + yaml.safe_dump(
        {"default": {}, short_name(env_id): block}, sort_keys=False))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tether-gym sweep", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="HaloRetrieval")
    p.add_argument("--algo", default="ppo", choices=("ppo", "sac", "td3"))
    p.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2",
                   help="a setting and its values (repeatable: the product is swept)")
    p.add_argument("--seeds", default="0", help="comma-separated training seeds (default 0)")
    p.add_argument("--total-timesteps", type=int, default=None)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a training setting for every trial (repeatable)")
    p.add_argument("--env-override", action="append", default=[], metavar="KEY=VALUE",
                   help="a scenario setting for every trial (repeatable)")
    p.add_argument("--out", default="sweeps/sweep", help="output directory")
    p.add_argument("--address", default=None, help="a Ray cluster (default: a local Ray)")
    p.add_argument("--cpus-per-trial", type=float, default=1.0)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        seeds = [int(s) for s in str(args.seeds).split(",") if s.strip()]
    except ValueError:
        print(f"tether-gym sweep: error: --seeds {args.seeds!r}: comma-separated integers",
              file=sys.stderr)
        return 2
    try:
        result = run_sweep(args.scenario, args.algo, args.grid, seeds, args.total_timesteps,
                           Path(args.out), args.address, args.set, args.cpus_per_trial,
                           args.env_override)
    except (ConfigError, ValueError) as exc:
        print(f"tether-gym sweep: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {Path(args.out) / 'results.csv'}, results.md and best.yaml (best: "
          f"{ {k: v for k, v in result['best'].items() if k not in ('seeds',)} })")
    return 0


if __name__ == "__main__":
    sys.exit(main())
