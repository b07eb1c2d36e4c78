"""The benchmark of from-scratch agents: table and learning curves from the training logs.

Two commands (the README's "Benchmark" section):

    python -m tether_gym.training.benchmark report [--runs results/benchmark/runs] \\
        [--readme README.md]
    python -m tether_gym.training.benchmark train --tasks HaloStationkeeping ... \\
        --algos ppo sac --seeds 0 1 2 [--jobs 2 | --ray [--address HEAD:6379]]
    python -m tether_gym.training.benchmark ship results/benchmark/runs/<run>  # -> pretrained/
    python -m tether_gym.training.benchmark reevaluate results/benchmark/runs/*/  # env revised
    python -m tether_gym.training.benchmark archive --out weights.tar.gz  # the run weights
    python -m tether_gym.training.benchmark restore weights.tar.gz  # or: restore --git REV

run from the repository root (the default paths are relative to the working directory).

git keeps a run's text, not its weights (:mod:`tether_gym.training.weights`): ``ship`` and
``reevaluate`` need the run's ``model.zip`` and VecNormalize file, on the machine that trained
it or brought back by ``restore`` (from an archive, or ``--git REV`` from a commit that still
tracked them); without them they name the missing files and exit 2.

``report`` reads every run directory of ``train.py`` under ``--runs`` (its ``config.yaml``,
``model.json``, ``logs/validation.csv`` and ``evaluation.csv``) and writes

- ``results/benchmark/table.md`` and ``table.csv``: per task x algorithm, the held-out
  success rate and return (mean ± std over training seeds; each seed's numbers are its final
  model's on the 100 held-out seeds 10000-10099, from the run's ``evaluation.csv``), the env
  steps and wall time to train, beside the panel's zero-action, random, paper-law and
  classical rows (run here, 100 held-out episodes each);
- ``docs/figures/benchmark_<task>.png``: success rate and mean return on the validation seeds
  (5000-5031, the deterministic policy, every ``val_freq`` steps) against env steps, mean and
  min-max band over the training seeds, one line per algorithm (needs matplotlib);
- with ``--readme``, the table between ``<!-- benchmark:table start -->`` and
  ``<!-- benchmark:table end -->``.

``train`` runs ``train.py`` once per task x algorithm x seed with the committed benchmark
configs (``configs/train/<algo>.yaml``), ``--jobs`` at a time, into ``--runs``; a run that
already finished there is skipped, so the command resumes a study cut short.  With ``--ray``
the same runs are Ray Tune trials (``tether_gym.training.sweep.run_train_jobs``), on a local Ray
or a cluster (``--address``), into the same run directories.  It takes about
30 minutes per run on this 2-core machine (two at a time): the full study (4 tasks x 2
algorithms x 3 seeds = 24 runs) about 6 hours.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import subprocess
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tether_gym.training.callbacks import BEST_STEM, read_validation_csv
from tether_gym.training.evaluation import BEST_SUFFIX, trained_label

# the study's files, relative to the working directory (the repository root, where the README
# runs these commands)
DEFAULT_RUNS = Path("results") / "benchmark" / "runs"
DEFAULT_OUT = Path("results") / "benchmark"
FIGURES = Path("docs") / "figures"
TASKS = ("HaloStationkeeping", "HaloDeployment", "HaloRetrieval", "L2StaticReconfiguration")
ALGOS = ("ppo", "sac")
#: the panel rows shown beside the agents (make_policy specs; the paper law per task)
BASELINES = ("zero", "random", "law", "classical")
#: the README section the table replaces: <!-- benchmark:table start --> ... end -->
MARKER_PREFIX, MARKER_KEY = "benchmark", "table"


@dataclass
class Run:
    """One training run of ``train.py`` (one task, algorithm and seed)."""

    path: Path
    task: str
    algo: str
    seed: int
    finished: bool
    num_timesteps: int
    wall_seconds: float
    curve: list[dict[str, Any]] = field(default_factory=list)
    success: float = math.nan  # held-out success rate of the final model
    ret: float = math.nan  # its held-out mean return
    eval_episodes: int = 0
    best_success: float = math.nan  # the same of the best validation model (save_best)
    best_ret: float = math.nan
    version: int = 1  # the task's version (2: a TetherGymPreview/<Task>-v2 run)


def task_version(scenario: str) -> int:
    """The version of a run's task: its id's (``TetherGymPreview/HaloRetrieval-v2``: 2), 2
    for a v2 scenario name (``halo_retrieval_v2``), else 1."""
    if "/" in scenario:
        return int(scenario.rsplit("-v", 1)[1])
    return 2 if scenario.endswith("_v2") else 1


def _short(scenario: str) -> str:
    from tether_gym.replay import short_name

    return short_name(scenario)


def _read_evaluation(path: Path, label: str) -> tuple[float, float, int] | None:
    """(success rate, mean return, episodes) of ``label``'s row in an evaluation.csv."""
    if not path.is_file():
        return None
    for row in csv.DictReader(io.StringIO(path.read_text())):
        if row.get("policy") == label:
            return (float(row["success_rate"]), float(row["return_mean"]),
                    int(float(row.get("episodes") or 0)))
    return None


def read_run(path: Path) -> Run | None:
    """The run in ``path``, or None if it is not a train.py run directory."""

    config = path / "config.yaml"
    if not config.is_file():
        return None
    cfg = (yaml.safe_load(config.read_text()) or {}).get("train") or {}
    if "algo" not in cfg or "scenario" not in cfg:
        return None
    curve = read_validation_csv(path / "logs" / "validation.csv")
    meta_path = path / "model.json"
    meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
    steps = meta.get("num_timesteps") or (curve[-1]["num_timesteps"] if curve else 0)
    # finished once train.py wrote the held-out evaluation (it writes model.json first)
    run = Run(path=path, task=_short(cfg["scenario"]), algo=cfg["algo"], seed=int(cfg["seed"]),
              finished=bool(meta) and (path / "evaluation.csv").is_file(),
              num_timesteps=int(steps),
              wall_seconds=float(curve[-1]["time_s"]) if curve else math.nan, curve=curve,
              version=task_version(cfg["scenario"]))
    label = trained_label({"residual": "none", **cfg})
    found = _read_evaluation(path / "evaluation.csv", label)
    if found is not None:
        run.success, run.ret, run.eval_episodes = found
    best = _read_evaluation(path / "evaluation.csv", label + BEST_SUFFIX)
    if best is not None:
        run.best_success, run.best_ret, _ = best
    elif (path / f"{BEST_STEM}.json").is_file() and found is not None:
        run.best_success, run.best_ret = run.success, run.ret  # the best was the final model
    return run


def read_runs(root: Path) -> list[Run]:
    """Every run directory directly under ``root``, sorted by task, algorithm and seed."""
    runs = [r for p in sorted(Path(root).glob("*")) if p.is_dir() and (r := read_run(p))]
    return sorted(runs, key=lambda r: (r.task, r.algo, r.seed, r.path.name))


def _mean_std(values: Sequence[float], scale: float = 1.0, digits: int = 2,
              unit: str = "") -> str:
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=float) * scale
    if v.size == 0:
        return "—"
    if v.size == 1:
        return f"{v[0]:.{digits}f}{unit} (1 seed)"
    return f"{v.mean():.{digits}f} ± {v.std(ddof=1):.{digits}f}{unit}"


def baseline_rows(task: str, n_episodes: int = 100, seed: int = 10_000,
                  version: int = 1) -> list[dict[str, Any]]:
    """The panel's zero, random, paper-law and classical rows on ``task`` (held-out seeds),
    on the task's ``version``."""
    from tether_gym.agents.evaluate import PAPER_LAW, evaluate
    from tether_gym.registration import PREVIEW_NAMESPACE

    specs = {"zero": "zero", "random": "random", PAPER_LAW[task]: PAPER_LAW[task],
             "classical": "classical"}
    env = task if version == 1 else f"{PREVIEW_NAMESPACE}/{task}-v{version}"
    result = evaluate(specs, env, n_episodes=n_episodes, seed=seed)
    rows = []
    for name, ev in result.policies.items():
        r = ev.values("episode_return")
        rows.append({"task": task, "policy": name, "seeds": "—",
                     "success": f"{100 * ev.success_rate:.0f} %",
                     "return": f"{r.mean():.3f} ± {r.std():.3f} (episodes)",
                     "env_steps": "—", "wall_time": "—", "_success": ev.success_rate,
                     "_return": float(r.mean())})
    return rows


def agent_rows(runs: Sequence[Run]) -> list[dict[str, Any]]:
    """One row per task x algorithm over its finished runs."""
    groups: dict[tuple[str, str], list[Run]] = {}
    for r in runs:
        if r.finished and np.isfinite(r.success):
            groups.setdefault((r.task, r.algo), []).append(r)
    rows = []
    for (task, algo), group in sorted(groups.items()):
        steps = sorted({r.num_timesteps for r in group})
        step_text = ", ".join(f"{s:.2g}" for s in steps)
        rows.append({
            "task": task, "policy": f"{algo} (from scratch)",
            "seeds": ", ".join(str(r.seed) for r in group),
            "success": _mean_std([r.success for r in group], 100.0, 0, " %"),
            "return": _mean_std([r.ret for r in group], 1.0, 3),
            "env_steps": step_text,
            "wall_time": _mean_std([r.wall_seconds for r in group], 1 / 60, 0, " min"),
            "_success": float(np.mean([r.success for r in group])),
        })
        best = [r for r in group if np.isfinite(r.best_success)]
        if best:  # model selection on the validation seeds, then the held-out numbers
            rows.append({
                "task": task, "policy": f"{algo} (from scratch, best on validation)",
                "seeds": ", ".join(str(r.seed) for r in best),
                "success": _mean_std([r.best_success for r in best], 100.0, 0, " %"),
                "return": _mean_std([r.best_ret for r in best], 1.0, 3),
                "env_steps": ", ".join(f"{s:.2g}" for s in sorted({r.num_timesteps
                                                                    for r in best})),
                "wall_time": _mean_std([r.wall_seconds for r in best], 1 / 60, 0, " min"),
                "_success": float(np.mean([r.best_success for r in best])),
            })
    return rows


COLUMNS = (("policy", "policy"), ("seeds", "training seeds"), ("success", "success"),
           ("return", "return"), ("env_steps", "env steps"), ("wall_time", "wall time"))


def table_markdown(rows_by_task: Mapping[str, list[dict[str, Any]]]) -> str:
    out = []
    for task, rows in rows_by_task.items():
        out.append(f"#### {task}\n")
        out.append("| " + " | ".join(h for _, h in COLUMNS) + " |")
        out.append("|" + "---|" * len(COLUMNS))
        for row in rows:
            out.append("| " + " | ".join(str(row[k]) for k, _ in COLUMNS) + " |")
        if not any("(from scratch" in row["policy"] for row in rows):
            out.append("| *no finished from-scratch run yet* | | | | | |")
        out.append("")
    out.append("Success and return of an agent: mean ± std over its training seeds of the final "
               "model's held-out numbers (seeds 10000–10099); \"best on validation\": the same "
               "for the model of each run's best validation point (seeds 5000–5031, "
               "`save_best`), where the run kept one; baselines: 100 held-out episodes "
               "(± over episodes). Wall time: training on this 2-core machine, two to four "
               "runs at a time, including the validation evaluations. Learning curves: "
               "`docs/figures/benchmark_<task>.png`.")
    return "\n".join(out) + "\n"


def table_csv(rows_by_task: Mapping[str, list[dict[str, Any]]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["task", *(k for k, _ in COLUMNS)])
    for task, rows in rows_by_task.items():
        for row in rows:
            w.writerow([task, *(row[k] for k, _ in COLUMNS)])
    return buf.getvalue()


#: the success goal of each task's from-scratch agents (mean over three training seeds, on
#: held-out seeds), drawn on the curves
SUCCESS_GOAL = {"HaloStationkeeping": 90.0, "HaloRetrieval": 90.0,
                "L2StaticReconfiguration": 90.0, "HaloDeployment": 50.0,
                "HaloStationkeepingSRP": 90.0}


def plot_curves(runs: Sequence[Run], task: str, path: Path, version: int = 1,
                controller: dict[str, float] | None = None) -> Path | None:
    """:func:`curves_figure` written to ``path`` (PNG) and a PDF beside it; None (nothing
    written) if ``task`` has no finished run with a curve."""
    from tether_gym.figures import _pyplot
    from tether_gym.io import atomic_path

    fig = curves_figure(runs, task, version, controller)
    if fig is None:
        return None
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    with atomic_path(path.with_suffix(".pdf")) as tmp:
        fig.savefig(tmp, format="pdf", metadata={"CreationDate": None, "ModDate": None})
    _pyplot().close(fig)
    return path


def curves_figure(runs: Sequence[Run], task: str, version: int = 1,
                  controller: dict[str, float] | None = None):
    """Success rate and mean return on the validation seeds against env steps (left) and
    wall-clock minutes (right, where off-policy runs of few steps are readable beside PPO):
    each training seed's line, thin, and their mean, thick, per algorithm; the task's
    success goal (:data:`SUCCESS_GOAL`) and, if given, the classical controller's success and
    return (``controller``: ``{"success": [0, 1], "return": ...}``) as horizontal lines.
    None if ``task`` has no finished run with a curve."""
    from tether_gym.figures import _pyplot

    group = [r for r in runs if r.task == task and r.curve and r.finished]
    if not group:
        return None
    plt = _pyplot()
    # two columns, 8.25 in at 100 dpi (825 px): shown at its own size in the README
    fig, axes = plt.subplots(2, 2, figsize=(8.25, 6.4), dpi=100, constrained_layout=True,
                             sharey="row")
    colors = {"ppo": "tab:blue", "sac": "tab:orange", "td3": "tab:green", "tqc": "tab:purple"}
    for algo in sorted({r.algo for r in group}):
        mine = sorted((r for r in group if r.algo == algo), key=lambda r: r.seed)
        color = colors.get(algo)
        grid = np.array(sorted({row["num_timesteps"] for r in mine for row in r.curve}),
                        dtype=float)
        for row_axes, key, scale in ((axes[0], "success_rate", 100.0),
                                     (axes[1], "return_mean", 1.0)):
            ys = []
            for k, r in enumerate(mine):
                x = np.array([row["num_timesteps"] for row in r.curve], dtype=float)
                minutes = np.array([row["time_s"] for row in r.curve], dtype=float) / 60.0
                y = np.array([row[key] for row in r.curve], dtype=float) * scale
                label = f"{algo}, each seed" if k == 0 and len(mine) > 1 else None
                for ax, xs in ((row_axes[0], x), (row_axes[1], minutes)):
                    ax.plot(xs, y, color=color, lw=0.8, alpha=0.45,
                            label=label if len(mine) > 1 else f"{algo}, seed {r.seed}")
                ys.append(np.interp(grid, x, y, right=np.nan))
            if len(mine) > 1:
                mean = np.nanmean(np.array(ys), axis=0)
                row_axes[0].plot(grid, mean, color=color, lw=2.0,
                                 label=f"{algo}, mean of {len(mine)} seeds")
    goal = SUCCESS_GOAL.get(task)
    for ax in axes[0]:
        if goal is not None:
            ax.axhline(goal, color="tab:red", ls="--", lw=1.0, label=f"goal: {goal:.0f} %")
        if controller is not None:
            ax.axhline(100.0 * controller["success"], color="k", ls=":", lw=1.0,
                       label="classical controller")
    if controller is not None:
        for ax in axes[1]:
            ax.axhline(controller["return"], color="k", ls=":", lw=1.0,
                       label="classical controller")
    axes[0][0].set_ylabel("success on validation seeds [%]")
    axes[0][0].set_ylim(-3, 103)
    axes[1][0].set_ylabel("mean return")
    axes[1][0].set_xlabel("env steps")
    axes[1][1].set_xlabel("wall-clock minutes")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, frameon=False, fontsize=8)
    fig.suptitle(f"{task}-v{version}: from-scratch agents, validation seeds 5000-5031 (thin: "
                 "each training seed; thick: their mean;\nclassical controller and goal: "
                 "held-out seeds 10000-10099)", fontsize=9)
    return fig


def report(runs_dir: Path = DEFAULT_RUNS, out_dir: Path = DEFAULT_OUT,
           figures_dir: Path = FIGURES, readme: Path | None = None,
           tasks: Sequence[str] = TASKS, baselines: bool = True, version: int = 1) -> str:
    """Write the table (and the curves, and the README section); returns the markdown.  With
    ``version`` 2, of the runs on the v2 tasks: the baselines on them, the curves as
    ``benchmark_v2_<task>.png`` and the README's ``benchmark_v2:table`` section."""
    from tether_gym.agents.evaluate import replace_between_markers
    from tether_gym.io import atomic_write_text

    runs = [r for r in read_runs(runs_dir) if r.version == version]
    tag = "" if version == 1 else f"_v{version}"
    rows_by_task: dict[str, list[dict[str, Any]]] = {}
    for task in tasks:
        rows = baseline_rows(task, version=version) if baselines else []
        controller = next(({"success": r["_success"], "return": r["_return"]}
                           for r in rows if r["policy"] == "classical"), None)
        rows += agent_rows([r for r in runs if r.task == task])
        rows_by_task[task] = rows
        try:
            plot_curves(runs, task, figures_dir / f"benchmark{tag}_{task}.png", version,
                        controller)
        except ImportError as exc:
            print(f"no learning curves: {exc}")
    text = table_markdown(rows_by_task).replace("benchmark_<task>.png",
                                                  f"benchmark{tag}_<task>.png")
    out_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out_dir / "table.md", text)
    atomic_write_text(out_dir / "table.csv", table_csv(rows_by_task))
    if readme is not None:
        atomic_write_text(readme, replace_between_markers(readme.read_text(), [MARKER_KEY], text,
                                                          prefix=MARKER_PREFIX + tag))
    return text


def study_jobs(tasks: Sequence[str], algos: Sequence[str], seeds: Sequence[int],
               runs_dir: Path = DEFAULT_RUNS, extra: Sequence[str] = ()) -> list[dict[str, Any]]:
    """The train.py flags (``argv``) and log file (``log``) of every task x algo x seed not
    finished yet in ``runs_dir``; one cut short continues from its checkpoint.  The paths are
    absolute (a Ray Tune trial runs in its own working directory)."""
    runs_dir = Path(runs_dir).resolve()
    found = read_runs(runs_dir)
    done = {(r.task, r.algo, r.seed) for r in found if r.finished}
    unfinished = {(r.task, r.algo, r.seed): r.path for r in found if not r.finished
                  and list((r.path / "checkpoints").glob("model_*_steps.json"))}
    jobs = []
    for task, algo, seed in [(t, a, s) for t in tasks for a in algos for s in seeds]:
        if (task, algo, seed) in done:
            continue
        if (task, algo, seed) in unfinished:  # cut short: continue it from its checkpoint
            argv = ["--resume", str(unfinished[task, algo, seed]), "--no-progress-bar"]
        else:
            argv = ["--algo", algo, "--scenario", task, "--seed", str(seed), "--out",
                    str(runs_dir), "--no-progress-bar", *extra]
        jobs.append({"argv": argv, "log": str(runs_dir / f"{task}__{algo}__{seed}.log")})
    return jobs


def train_study(tasks: Sequence[str], algos: Sequence[str], seeds: Sequence[int],
                runs_dir: Path = DEFAULT_RUNS, jobs: int = 2,
                extra: Sequence[str] = (), ray: bool = False,
                address: str | None = None) -> list[int]:
    """Run train.py for every task x algo x seed not finished yet in ``runs_dir``: ``jobs``
    subprocesses at a time, or with ``ray`` as Ray Tune trials (a local Ray, or the cluster
    at ``address``; :func:`tether_gym.training.sweep.run_train_jobs`)."""
    runs_dir = Path(runs_dir).resolve()
    todo = study_jobs(tasks, algos, seeds, runs_dir, extra)
    runs_dir.mkdir(parents=True, exist_ok=True)
    if ray:
        from tether_gym.training.sweep import run_train_jobs

        results = run_train_jobs(todo, runs_dir / ".tune", address)
        for job, res in zip(todo, results, strict=True):
            print(f"done: {res['run_dir']} ({res['wall_s']:.0f} s; log {job['log']})")
        return [0] * len(todo)
    codes: list[int] = []
    running: list[subprocess.Popen] = []
    for job in todo:
        while len(running) >= jobs:
            running[0].wait()
            codes.append(running.pop(0).returncode)
        cmd = [sys.executable, "-m", "tether_gym.training", *job["argv"]]
        print("running:", " ".join(cmd), flush=True)
        with open(job["log"], "a") as handle:
            running.append(subprocess.Popen(cmd, stdout=handle, stderr=subprocess.STDOUT))
    for p in running:
        p.wait()
        codes.append(p.returncode)
    return codes


def ship_dest() -> Path:
    """Where ``ship`` writes by default: ``agents/pretrained/`` of the checkout the command
    runs in (the directory its sidecar's ``"run"`` path is relative to), else the installed
    package's.  An editable install may point at another clone of the repository (CI's):
    shipping into it from here would change that clone, not this one."""
    from tether_gym.agents.evaluate import PRETRAINED_DIR

    here = Path.cwd() / "agents" / "pretrained"
    return here if here.is_dir() else PRETRAINED_DIR


def ship(run_dir: Path, dest: Path | None = None, best: bool = False) -> Path:
    """Copy a finished run's model into ``<dest>/<task>_<algo>[_residual].zip`` (``dest``:
    :func:`ship_dest` unless given) with its VecNormalize statistics and JSON sidecar
    (``"vecnormalize"`` renamed to match, ``"run"`` naming where it came from); every file
    written atomically.  With ``best``, the
    model of the run's best validation point (``best_model.zip``, ``save_best``) and its
    held-out success rate instead of the final model's (``"model": "best_model.zip"``)."""
    import shutil

    from tether_gym.agents.evaluate import task_stem
    from tether_gym.agents.sb3_policy import (
        acts_on_the_env_alone,
        refuse_action_maps,
        refuse_plain_loading,
    )
    from tether_gym.io import atomic_path, atomic_write_json
    from tether_gym.training.weights import require_weights

    run = read_run(Path(run_dir))
    if run is None or not run.finished:
        raise ValueError(f"{run_dir}: not a finished train.py run (no model.json)")
    name = "best_model" if best else "model"
    if not (run.path / f"{name}.json").is_file():
        raise ValueError(f"{run_dir}: no {name}.zip with its sidecar (--best needs a run "
                         "trained with save_best: true)")
    meta = json.loads((run.path / "model.json").read_text())
    if best:  # the run's sidecar (training config, times), with the best model's own fields
        meta.update(json.loads((run.path / "best_model.json").read_text()))
    refuse_action_maps(meta, run.path / f"{name}.json")  # a model no loader can act with
    # a run from before the maps' removal records them at their "no map" values: dropped
    from tether_gym.agents.sb3_policy import MAP_FIELDS

    meta = {k: v for k, v in meta.items() if k not in MAP_FIELDS}
    if isinstance(meta.get("train_config"), dict):
        meta["train_config"] = {k: v for k, v in meta["train_config"].items()
                                if k not in MAP_FIELDS}
    version = ""  # a preview id's agent is named with its version, beside the v1 agent
    scenario = str(meta.get("scenario") or "")
    if "/" in scenario and not scenario.startswith("TetherGym/"):
        version = "_v" + scenario.rsplit("-v", 1)[1]
    stem = f"{task_stem(run.task)}{version}_{run.algo}" + ("_residual" if meta.get("residual")
                                                          else "")
    dest = Path(dest) if dest is not None else ship_dest()
    if dest.exists() and not dest.is_dir():
        raise ValueError(f"--dest = {dest}: a file (allowed: a directory, created if missing; "
                         "by default agents/pretrained/ of the checkout)")
    require_weights(run.path, [f"{name}.zip"] + ([meta["vecnormalize"]]
                                                  if meta.get("vecnormalize") else []))
    with atomic_path(dest / f"{stem}.zip") as tmp:
        shutil.copyfile(run.path / f"{name}.zip", tmp)
    stats = run.path / meta["vecnormalize"] if meta.get("vecnormalize") else None
    if acts_on_the_env_alone(meta, stats):
        # PPO.load(zip) on gym.make(id) is the agent: reward statistics are not needed to act
        meta["vecnormalize"] = None
    else:
        # plain PPO.load would act wrongly: the zip says so, naming the loader to use
        refuse_plain_loading(dest / f"{stem}.zip")
    if meta.get("vecnormalize"):
        with atomic_path(dest / f"{stem}.vecnormalize.pkl") as tmp:
            shutil.copyfile(run.path / meta["vecnormalize"], tmp)
        meta["vecnormalize"] = f"{stem}.vecnormalize.pkl"
    try:
        meta["run"] = str(run.path.resolve().relative_to(Path.cwd()))
    except ValueError:
        meta["run"] = str(run.path)
    rate = run.best_success if best else run.success
    meta["held_out_success_rate"] = rate if np.isfinite(rate) else None
    atomic_write_json(dest / f"{stem}.json", meta)
    return dest / f"{stem}.zip"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tether_gym.training.benchmark",
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("report", help="the table and the curves from the training logs")
    rep.add_argument("--runs", type=Path, default=DEFAULT_RUNS)
    rep.add_argument("--out", type=Path, default=DEFAULT_OUT)
    rep.add_argument("--figures", type=Path, default=FIGURES)
    rep.add_argument("--readme", type=Path, default=None)
    rep.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS)
    rep.add_argument("--version", type=int, default=1, choices=(1, 2),
                     help="the tasks' version whose runs to report (2: the TetherGymPreview "
                          "v2 tasks; write it with --out and --figures of its own)")
    tr = sub.add_parser("train", help="rerun the training behind the table")
    tr.add_argument("--runs", type=Path, default=DEFAULT_RUNS)
    tr.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS)
    tr.add_argument("--algos", nargs="+", default=list(ALGOS), choices=ALGOS)
    tr.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    tr.add_argument("--jobs", type=int, default=2)
    tr.add_argument("--ray", action="store_true",
                    help="run the runs as Ray Tune trials (pip install -e \".[ray]\"), on a "
                         "local Ray or the cluster at --address")
    tr.add_argument("--address", default=None, help="with --ray: a running Ray cluster")
    ev = sub.add_parser("reevaluate", help="evaluate finished runs again on the env as it is "
                        "now (after an env revision); then run report")
    ev.add_argument("runs", type=Path, nargs="+")
    sh = sub.add_parser("ship", help="copy a finished run into agents/pretrained/")
    sh.add_argument("run", type=Path)
    sh.add_argument("--best", action="store_true",
                    help="ship the model of the run's best validation point (save_best)")
    sh.add_argument("--dest", type=Path, default=None,
                    help="the directory to ship into (default: agents/pretrained/ of the "
                         "checkout the command runs in, else the installed package's)")
    ar = sub.add_parser("archive", help="pack the run weights under --root into a checksummed "
                        "tarball (git keeps none)")
    ar.add_argument("--out", type=Path, required=True, help="the archive, e.g. weights.tar.gz "
                    "(a .sha256 file is written beside it)")
    ar.add_argument("--root", type=Path, default=Path("results"),
                    help="the results directory (default: results)")
    rs = sub.add_parser("restore", help="bring run weights back from an archive or from a git "
                        "commit that still tracked them")
    rs.add_argument("archive", type=Path, nargs="?", help="an archive made by archive")
    rs.add_argument("--git", metavar="REV", default=None,
                    help="restore from git history instead: the weights commit REV tracked")
    rs.add_argument("--root", type=Path, default=Path("results"),
                    help="the results directory (default: results)")
    args = parser.parse_args(argv)
    if args.command == "restore" and (args.archive is None) == (args.git is None):
        parser.error("restore: give an ARCHIVE or --git REV (one of them)")
    from tether_gym.training import weights

    try:  # the commands that need run weights: a missing or bad file is exit 2, named
        if args.command == "archive":
            out = weights.archive(args.out, args.root)
            print(f"{out} ({out.stat().st_size / 2**20:.1f} MiB), {out}.sha256")
            return 0
        if args.command == "restore":
            print(weights.restore_from_git(args.git, args.root) if args.git is not None
                  else weights.restore(args.archive, args.root))
            return 0
        if args.command == "ship":
            print(ship(args.run, args.dest, best=args.best))
            return 0
        if args.command == "reevaluate":
            from tether_gym.training.evaluation import reevaluate

            for run in args.runs:
                reevaluate(run)
            return 0
    except weights.WeightsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.command == "report":
        print(report(args.runs, args.out, args.figures, args.readme, args.tasks,
                     version=args.version))
        return 0
    if args.jobs < 1:
        parser.error(f"--jobs = {args.jobs}: allowed an integer >= 1")
    codes = train_study(args.tasks, args.algos, args.seeds, args.runs, args.jobs,
                        ray=args.ray, address=args.address)
    return 0 if all(c == 0 for c in codes) else 1


if __name__ == "__main__":
    sys.exit(main())
