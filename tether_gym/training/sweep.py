"""``tether-gym sweep``: a grid or a search space of training and scenario settings x seeds on
Ray Tune.

    tether-gym sweep --scenario HaloRetrieval --algo ppo --grid reward.spin_weight=0.2,2.0 \\
        --seeds 0,1 --total-timesteps 4096 --out sweeps/demo
    tether-gym sweep --scenario HaloRetrieval --search learning_rate=loguniform:1e-5,1e-3 \\
        --search ent_coef=uniform:0,0.01 --num-samples 8 --seeds 0,1 --out sweeps/optuna
    tether-gym sweep --backend rllib --grid lr=1e-4,3e-4 --out sweeps/rllib

Each run is one ``train.py`` run (SB3, or RLlib PPO with ``--backend rllib``), its run
directory under ``<out>/trials/`` as ``train.py`` writes it; a grid trial is one point and one
seed.  ``--search KEY=DIST`` samples
a setting from ``loguniform:LO,HI``, ``uniform:LO,HI``, ``randint:LO,HI`` (HI excluded) or
``choice:V1,V2,...``, with Optuna's TPE (``OptunaSearch``) choosing ``--num-samples`` points;
each point is trained on every seed and scored by the mean over them.  RLlib trials sample in
the trial's own process (``num_env_runners=0`` unless ``--set`` says otherwise), so that a
trial holds exactly its ``--cpus-per-trial``.

A ``--grid KEY=V1,V2,...`` (or ``--search`` key) whose key is a scenario setting (a leaf name
such as ``spin_weight``, or ``section.leaf`` such as ``reward.spin_weight``) becomes an
``--env-override``, any other key a training ``--set`` (``learning_rate``, ``ent_coef``, ...);
several ``--grid`` flags span their product.  Trials are scored on the **validation** seeds
(``eval_seed`` 5000, 32 episodes by default), never on the held-out 10000+ of the README.

Writes ``<out>/results.csv`` and ``results.md`` (one row per run: its settings, seed, success
rate, mean return, wall time and run directory, then the mean over seeds per setting), and
``<out>/best.yaml``: the best setting's training config (highest mean success, then return),
keyed by the scenario's short name, which ``train.py --config <out>/best.yaml`` accepts (with
``--backend rllib`` for an RLlib sweep).
Needs the ``[ray]`` extra; ``--address`` runs it on a cluster (the default is a local Ray).
"""

from __future__ import annotations

import argparse
import csv
import io
import itertools
import json
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from tether_gym.envs import ConfigError
from tether_gym.envs.config import LEAF_SECTION
from tether_gym.io import atomic_write_text
from tether_gym.overrides import parse_assignment, yaml_number, yaml_text
from tether_gym.registration import resolve_env_id, short_name
from tether_gym.training.args import Args

__all__ = ["build_parser", "grid_points", "main", "run_sweep", "run_train_jobs",
           "search_space"]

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


#: the distributions of ``--search KEY=DIST:ARGS`` (Ray Tune's search-space functions)
DISTRIBUTIONS = ("loguniform", "uniform", "randint", "choice")


def search_space(search: Sequence[str]) -> dict[str, tuple[str, list[Any]]]:
    """``--search KEY=DIST:ARGS`` flags as {key: (dist, args)} (YAML values), checked."""
    space: dict[str, tuple[str, list[Any]]] = {}
    for item in search:
        key, _, spec = str(item).partition("=")
        dist, _, raw = spec.partition(":")
        if not key or dist not in DISTRIBUTIONS or not raw:
            raise ConfigError(f"--search {item!r}: expected KEY=DIST:ARGS with DIST one of "
                              f"{', '.join(DISTRIBUTIONS)} (e.g. "
                              "learning_rate=loguniform:1e-5,1e-3 or n_steps=choice:256,512)")
        values = [yaml_number(parse_assignment(f"{key}={v}", "--search")[1])
                  for v in raw.split(",")]
        if dist != "choice":
            if len(values) != 2 or not all(isinstance(v, int | float)
                                           and not isinstance(v, bool) for v in values):
                raise ConfigError(f"--search {item!r}: {dist} needs two numbers LO,HI")
            lo, hi = values
            if not lo < hi or (dist == "loguniform" and lo <= 0):
                raise ConfigError(f"--search {item!r}: allowed LO < HI"
                                  + (" with LO > 0" if dist == "loguniform" else ""))
            if dist == "randint" and not all(float(v).is_integer() for v in values):
                raise ConfigError(f"--search {item!r}: randint needs integers")
        space[key.strip()] = (dist, values)
    return space


def _tune_space(space: Mapping[str, tuple[str, list[Any]]]) -> dict[str, Any]:
    from ray import tune

    out = {}
    for key, (dist, v) in space.items():
        out[key] = (tune.choice(v) if dist == "choice"
                    else tune.randint(int(v[0]), int(v[1])) if dist == "randint"
                    else getattr(tune, dist)(float(v[0]), float(v[1])))
    return out


def _trial_argv(point: dict[str, Any], seed: int, scenario: str, algo: str, total: int | None,
                out: Path, extra_sets: Sequence[str], env_overrides: Sequence[str] = (),
                backend: str = "sb3") -> list[str]:
    argv = ["--scenario", scenario, "--algo", algo, "--seed", str(seed), "--out", str(out),
            "--no-progress-bar", "--backend", backend, "--set", f"eval_seed={VALIDATION_SEED}",
            "--set", f"n_eval_episodes={VALIDATION_EPISODES}"]
    if backend == "rllib" and not any(str(x).startswith("num_env_runners=")
                                      for x in extra_sets):
        argv += ["--set", "num_env_runners=0"]  # sample in the trial's own process
    for item in extra_sets:
        argv += ["--set", item]
    for item in env_overrides:
        argv += ["--env-override", item]
    if total is not None:
        argv += ["--total-timesteps", str(total)]
    for key, value in point.items():
        kind, name = _split_key(key)
        flag = "--env-override" if kind == "env" else "--set"
        argv += [flag, f"{name}={yaml_text(value)}"]
    return argv


def _run_trial(config: dict[str, Any]) -> dict[str, Any]:
    """One Tune trial: train.py for each of its seeds in this worker, then the validation
    scores (each run's, and their mean: what the search optimises)."""
    import time

    from tether_gym.training import parse_args, train
    from tether_gym.training.evaluation import trained_label

    runs = []
    for seed in config["seeds"]:
        t0 = time.perf_counter()
        argv = _trial_argv(config["point"], seed, config["scenario"], config["algo"],
                           config["total"], Path(config["trials_dir"]), config["extra_sets"],
                           config["env_overrides"], config["backend"])
        run_dir = train(parse_args(argv))
        saved = yaml.safe_load((Path(run_dir) / "config.yaml").read_text())["train"]
        label = trained_label({"residual": "none", **saved})  # evaluate_run's row
        rows = list(csv.DictReader(io.StringIO((Path(run_dir) / "evaluation.csv").read_text())))
        mine = next(r for r in rows if r["policy"] == label)
        runs.append({"seed": seed, "success_rate": float(mine["success_rate"]),
                     "return_mean": float(mine["return_mean"]),
                     "wall_s": round(time.perf_counter() - t0, 1), "run_dir": str(run_dir)})
    n = len(runs)
    return {"success_rate": sum(r["success_rate"] for r in runs) / n,
            "return_mean": sum(r["return_mean"] for r in runs) / n,
            "runs": json.dumps(runs)}


def run_sweep(scenario: str, algo: str, grid: Sequence[str], seeds: Sequence[int],
              total_timesteps: int | None, out: Path, address: str | None = None,
              extra_sets: Sequence[str] = (), cpus_per_trial: float = 1.0,
              env_overrides: Sequence[str] = (), search: Sequence[str] = (),
              num_samples: int = 8, backend: str = "sb3") -> dict[str, Any]:
    """Run the sweep on Ray Tune and write the tables and best.yaml (module docstring)."""
    if grid and search:
        raise ConfigError("--grid and --search cannot be combined: a grid is every point, a "
                          "search samples points (give one of them)")
    if backend not in ("sb3", "rllib"):
        raise ConfigError(f"--backend = {backend!r}: allowed sb3, rllib")
    if backend == "rllib" and algo != "ppo":
        raise ConfigError(f"--algo = {algo!r}: --backend rllib trains PPO only (allowed ppo)")
    if not (isinstance(num_samples, int) and num_samples >= 1):
        raise ConfigError(f"--num-samples = {num_samples!r}: allowed an integer >= 1")
    if not seeds:
        raise ConfigError("--seeds: give at least one seed")
    env_id = resolve_env_id(scenario)
    space = search_space(search)
    points = grid_points(grid)
    try:
        from ray import tune
    except ImportError:
        raise ConfigError('tether-gym sweep needs Ray Tune: pip install -e ".[ray]"') from None
    out = Path(out).resolve()
    trials_dir = out / "trials"
    trials_dir.mkdir(parents=True, exist_ok=True)
    common = {"seeds": list(seeds), "scenario": env_id, "algo": algo, "backend": backend,
              "total": total_timesteps, "trials_dir": str(trials_dir),
              "extra_sets": list(extra_sets), "env_overrides": list(env_overrides)}

    def trainable(config):
        seeds_ = [config["seed"]] if "seed" in config else common["seeds"]
        tune.report(_run_trial({**common, "point": dict(config["point"]), "seeds": seeds_}))

    if space:
        from ray.tune.search.optuna import OptunaSearch

        param_space = {"point": _tune_space(space)}
        tune_config = tune.TuneConfig(metric="success_rate", mode="max", num_samples=num_samples,
                                      search_alg=OptunaSearch())
    else:
        # one trial per point and seed (they run in parallel as the CPUs allow)
        param_space = {"point": tune.grid_search(points), "seed": tune.grid_search(list(seeds))}
        tune_config = tune.TuneConfig(metric="success_rate", mode="max")
    results = _fit(trainable, param_space, out / "tune", "sweep", address, cpus_per_trial,
                   tune_config)
    rows, sampled = [], []
    for res in results:
        point = dict(res.config["point"])
        sampled.append(point)
        for run in json.loads(res.metrics["runs"]):
            rows.append({**point, **run})
    keys = list(space) if space else list(points[0])
    rows.sort(key=lambda r: ([str(r[k]) for k in keys], r["seed"]))
    summary = []
    for p in (sampled if space else points):
        mine = [r for r in rows if all(r[k] == p[k] for k in keys)]
        if not mine or any(all(q[k] == p[k] for k in keys) for q in summary):
            continue
        summary.append({**{k: p[k] for k in keys}, "seeds": len(mine),
                        "success_rate": sum(r["success_rate"] for r in mine) / len(mine),
                        "return_mean": sum(r["return_mean"] for r in mine) / len(mine)})
    best = max(summary, key=lambda r: (r["success_rate"], r["return_mean"]))
    _write_tables(out, keys, rows, summary)
    _write_best(out, env_id, algo, best, rows, keys, backend)
    return {"rows": rows, "summary": summary, "best": best}


def _fit(trainable, param_space: Mapping[str, Any], storage: Path, name: str,
         address: str | None, cpus_per_trial: float, tune_config=None) -> list:
    """Ray Tune over ``param_space`` (a local Ray unless one is running or ``address`` names a
    cluster), ``cpus_per_trial`` per trial; the results, a failed trial raising."""
    import ray
    from ray import tune

    started = not ray.is_initialized()
    if started:
        ray.init(address=address, include_dashboard=False, log_to_driver=False,
                 ignore_reinit_error=True)
    try:
        tuner = tune.Tuner(
            tune.with_resources(trainable, {"cpu": cpus_per_trial}),
            param_space=dict(param_space), tune_config=tune_config,
            run_config=tune.RunConfig(storage_path=str(Path(storage).resolve()), name=name,
                                      verbose=0))
        results = list(tuner.fit())
    finally:
        if started:
            ray.shutdown()
    for res in results:
        if res.error is not None:
            raise RuntimeError(f"a {name} trial failed: {res.error}")
    return results


def _run_job(job: Mapping[str, Any]) -> dict[str, Any]:
    """One ``train.py`` argv in this worker, its output appended to ``job["log"]``."""
    import contextlib
    import time

    from tether_gym.training import parse_args, train

    t0 = time.perf_counter()
    with open(job["log"], "a") as log, contextlib.redirect_stdout(log), \
            contextlib.redirect_stderr(log):
        print("running on Ray: train.py", " ".join(job["argv"]), flush=True)
        run_dir = train(parse_args(job["argv"]))
    return {"run_dir": str(run_dir), "wall_s": round(time.perf_counter() - t0, 1)}


def run_train_jobs(jobs: Sequence[Mapping[str, Any]], storage: Path,
                   address: str | None = None, cpus_per_trial: float = 1.0
                   ) -> list[dict[str, Any]]:
    """Each job (``{"argv": train.py flags, "log": path}``) as one Ray Tune trial, as many at
    once as the cluster's CPUs allow (``cpus_per_trial`` each): how ``benchmark train --ray``
    runs the benchmark's seeds on a cluster.  Returns the trials' results (run_dir, wall_s)
    in the order of ``jobs``; a failed trial raises."""
    try:
        from ray import tune
    except ImportError:
        raise ConfigError('--ray needs Ray Tune: pip install -e ".[ray]"') from None

    def trainable(config):
        tune.report(_run_job(config["job"]))

    results = _fit(trainable, {"job": tune.grid_search([dict(j) for j in jobs])}, storage,
                   "benchmark", address, cpus_per_trial)
    out = {}
    for res in results:
        out[tuple(res.config["job"]["argv"])] = {"run_dir": res.metrics["run_dir"],
                                                 "wall_s": res.metrics["wall_s"]}
    return [out[tuple(j["argv"])] for j in jobs]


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
                keys: list[str], backend: str = "sb3") -> None:
    """best.yaml: the resolved training config of the best setting's first trial (its run
    directory's config.yaml), without the run's identity and the sweep's validation scoring,
    so that ``train.py --config best.yaml`` trains that setting and evaluates it held-out."""
    trial = next(r for r in rows if all(r[k] == best[k] for k in keys))
    saved = yaml.safe_load((Path(trial["run_dir"]) / "config.yaml").read_text())["train"]
    drop = ("algo", "scenario", "seed", "config_file", "eval_seed", "n_eval_episodes",
            "residual", "backend") if backend == "rllib" else (
        "algo", "scenario", "seed", "config_file", "eval_seed", "n_eval_episodes")
    block = {k: v for k, v in saved.items() if k not in drop}
    header = (f"# The best setting of `tether-gym sweep` ({algo}, {env_id}): "
              + ", ".join(f"{k} = {best[k]!r}" for k in keys)
              + f"; mean validation success {best['success_rate']:.0%}, return "
              f"{best['return_mean']:.3f} over {best['seeds']} seed(s).\n# Use: python train.py "
              + ("--backend rllib " if backend == "rllib" else "")
              + f"--algo {algo} --scenario {env_id} --config {out / 'best.yaml'}\n")
    atomic_write_text(out / "best.yaml", header + yaml.safe_dump(
        {"default": {}, short_name(env_id): block}, sort_keys=False))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tether-gym sweep", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default=Args().scenario,
                   help=f"the env, as train.py takes it (default train.py's, {Args().scenario})")
    p.add_argument("--algo", default="ppo", choices=("ppo", "sac", "td3"))
    p.add_argument("--backend", default="sb3", choices=("sb3", "rllib"),
                   help="the trials' trainer: SB3 (default) or RLlib PPO")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2",
                   help="a setting and its values (repeatable: the product is swept)")
    p.add_argument("--search", action="append", default=[], metavar="KEY=DIST:ARGS",
                   help="a setting sampled by Optuna from loguniform:LO,HI, uniform:LO,HI, "
                        "randint:LO,HI or choice:V1,V2 (repeatable; not with --grid)")
    p.add_argument("--num-samples", type=int, default=8,
                   help="with --search: how many points Optuna samples (default 8)")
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
                           args.env_override, args.search, args.num_samples, args.backend)
    except (ConfigError, ValueError) as exc:
        print(f"tether-gym sweep: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {Path(args.out) / 'results.csv'}, results.md and best.yaml (best: "
          f"{ {k: v for k, v in result['best'].items() if k not in ('seeds',)} })")
    return 0


if __name__ == "__main__":
    sys.exit(main())
