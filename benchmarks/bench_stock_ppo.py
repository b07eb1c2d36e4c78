"""Stock algorithms learn from the id alone: CleanRL's PPO, default hyperparameters, our ids.

Run as::

    git clone <CleanRL: vwxyzjn/cleanrl on GitHub> /tmp/cleanrl   # not in this repository
    git -C /tmp/cleanrl checkout fe8d8a03c41a7ef5b523e2e354bd01c363e786bb
    pip install tyro                                  # CleanRL's CLI library
    python benchmarks/bench_stock_ppo.py --cleanrl /tmp/cleanrl --quick   # 2048 steps, one id
    python benchmarks/bench_stock_ppo.py --cleanrl /tmp/cleanrl           # 2e6 steps per id
    python benchmarks/bench_stock_ppo.py --cleanrl /tmp/cleanrl --ids TetherGym/HaloRetrieval-v1 \\
        --total-timesteps 500000 --seed 2 --out runs/stock_ppo_retrieval
    python benchmarks/bench_stock_ppo.py table runs/a runs/b   # one table over several runs
    python benchmarks/bench_stock_ppo.py table --readme README.md   # the README's table

What it measures: whether an unmodified stock algorithm, CleanRL's single-file
``cleanrl/ppo_continuous_action.py`` with its default hyperparameters (1 env, 2048 steps a
rollout, 32 minibatches, 10 epochs, lr 3e-4 annealed, gamma 0.99, its own wrappers: clip
action, normalize observation and reward, clip both at 10), learns our tasks given nothing
from this project but ``import tether_gym`` (which registers the ids) and ``gym.make(id)``.
Per id (``--ids``, default the four v1 tasks) it trains for ``--total-timesteps`` (default
2e6) with ``--seed`` (default 1, CleanRL's), then prints and writes a summary: steps, wall
time, number of training episodes, success rate (``info["is_success"]``) of the last tenth of
the training episodes and the mean return (undiscounted, of the env's own reward, as CleanRL's
``RecordEpisodeStatistics`` measures it) of the first and the last tenth.

CleanRL is not part of this repository and must not be copied into it.  ``--cleanrl`` is a
checkout of CleanRL (or the path of its ``cleanrl/ppo_continuous_action.py``); the file must
be the one pinned below (:data:`CLEANRL_SHA256`, the file as of :data:`CLEANRL_COMMIT`,
unchanged since commit 35896b1, 2023-11-27, "Refactor to use tyro"), anything else is refused.
The script targets gymnasium 0.29; this benchmark reads its text, applies exact string
replacements (each asserted to match once, :data:`PATCHES`) in memory and executes the result
as ``__main__`` with its ``sys.argv`` set to ``--env-id ID --total-timesteps N --seed S``:

1. ``gym.wrappers.TransformObservation`` takes an ``observation_space`` argument in gymnasium
   1.x: ``None`` (keep the wrapped env's space).
2. ``gym.vector.SyncVectorEnv(..., autoreset_mode=SAME_STEP)``: gymnasium 1.x resets an ended
   sub-env on the next step by default (one extra step per episode, with reward 0, that
   CleanRL would train on); same-step is 0.29's autoreset, which CleanRL's loop assumes.
3. ``infos["final_info"]`` is a dict of arrays with ``_key`` masks in gymnasium 1.x, no longer
   0.29's array of per-env dicts (or None): the episode-logging loop iterates over
   ``_tg_final_infos(infos, global_step)``, which rebuilds 0.29's per-env list and appends
   every finished episode (global step, return, length, ``is_success``) to the CSV.
4. Only when the ``tensorboard`` package is not installed: CleanRL's ``SummaryWriter`` import
   is replaced by a writer that discards everything (the CSV below is the record).

Training runs in ``--out DIR`` as the working directory (CleanRL's ``runs/`` TensorBoard logs
go there), with ``torch.set_num_threads(--torch-threads)`` (default 1: the machine is shared;
the number of threads is not a hyperparameter).  Files in ``--out`` (default
``runs/bench_stock_ppo``): ``episodes_<Task>.csv`` (one row per finished training episode,
appended as they end: env_id, episode, global_step, return, length, is_success, wall_s),
``cleanrl_<Task>.log`` (CleanRL's own output), ``summary.md`` and ``summary.json`` (written
atomically with :func:`tether_gym.io.atomic_write_text` at the end).  Nothing is timed
against a goal and there is no pass/fail: the numbers are printed.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import hashlib
import importlib.util
import json
import math
import os
import platform
import sys
import time
import types
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np

import tether_gym  # noqa: F401  (registers the ids: all CleanRL gets from this project)
from tether_gym import registration
from tether_gym.io import atomic_write_text

#: the CleanRL commit the patches are written for, and its file's SHA-256
CLEANRL_COMMIT = "fe8d8a03c41a7ef5b523e2e354bd01c363e786bb"
CLEANRL_FILE = "cleanrl/ppo_continuous_action.py"
CLEANRL_SHA256 = "326dd8678bf9cc51abec833eb551ef2409a3804d604b689e1f0a084eca41f655"

DEFAULT_IDS = ("TetherGym/HaloRetrieval-v1", "TetherGym/HaloStationkeeping-v1",
               "TetherGym/HaloDeployment-v1", "TetherGym/L2StaticReconfiguration-v1")
DEFAULT_OUT = os.path.join("runs", "bench_stock_ppo")
QUICK_STEPS = 2048
CLEANRL_BATCH = 2048  # num_envs 1 x num_steps 2048: fewer total steps train nothing
CSV_FIELDS = ("env_id", "episode", "global_step", "return", "length", "is_success", "wall_s")

#: (what, gymnasium 0.29 text, gymnasium 1.x text); each must occur exactly once
PATCHES = (
    ("TransformObservation needs observation_space",
     "gym.wrappers.TransformObservation(env, lambda obs: np.clip(obs, -10, 10))",
     "gym.wrappers.TransformObservation(env, lambda obs: np.clip(obs, -10, 10), None)"),
    ("same-step autoreset (0.29's)",
     "        [make_env(args.env_id, i, args.capture_video, run_name, args.gamma) for i in "
     "range(args.num_envs)]\n    )",
     "        [make_env(args.env_id, i, args.capture_video, run_name, args.gamma) for i in "
     "range(args.num_envs)],\n        autoreset_mode=gym.vector.AutoresetMode.SAME_STEP,\n    )"),
    ("final_info layout, episode record",
     '                for info in infos["final_info"]:\n',
     "                for info in _tg_final_infos(infos, global_step):\n"),
)
TENSORBOARD_PATCH = (
    "no tensorboard: SummaryWriter discards",
    "from torch.utils.tensorboard import SummaryWriter\n",
    "SummaryWriter = _TgNullSummaryWriter  # tensorboard not installed (bench_stock_ppo)\n",
)


class StockPPOError(Exception):
    """A refusal with a message for the user (wrong file, missing tyro...)."""


class _TgNullSummaryWriter:
    """Stands in for torch's SummaryWriter when tensorboard is not installed."""

    def __init__(self, *args, **kwargs):
        pass

    def __getattr__(self, name):
        return lambda *args, **kwargs: None


# ----------------------------------------------------------------------------
# CleanRL's file, checked and patched in memory
# ----------------------------------------------------------------------------


def cleanrl_path(arg: str | os.PathLike) -> Path:
    """The script itself, given a CleanRL checkout or the file's own path."""
    path = Path(arg)
    if path.is_dir():
        path = path / CLEANRL_FILE
    if not path.is_file():
        raise StockPPOError(
            f"{path} not found: --cleanrl is a checkout of CleanRL (vwxyzjn/cleanrl on GitHub, "
            f"at commit {CLEANRL_COMMIT}) or the path of its {CLEANRL_FILE}")
    return path


def read_checked(path: Path) -> str:
    """The file's text, refused unless its SHA-256 is the pinned one."""
    data = path.read_bytes()
    digest = hashlib.sha256(data).hexdigest()
    if digest != CLEANRL_SHA256:
        raise StockPPOError(
            f"{path} has SHA-256 {digest}, expected {CLEANRL_SHA256} (CleanRL's {CLEANRL_FILE} "
            f"at commit {CLEANRL_COMMIT}); the in-memory gymnasium 1.x patches are written for "
            f"that file only: check that commit out (git -C CHECKOUT checkout {CLEANRL_COMMIT})"
            " and do not edit the file")
    return data.decode("utf-8")


def patched_source(text: str, tensorboard: bool) -> str:
    """CleanRL's text with :data:`PATCHES` applied (each asserted to match exactly once)."""
    for what, old, new in PATCHES + (() if tensorboard else (TENSORBOARD_PATCH,)):
        n = text.count(old)
        assert n == 1, f"patch {what!r}: its text occurs {n} times in CleanRL's file, not once"
        text = text.replace(old, new)
    return text


# ----------------------------------------------------------------------------
# The episode record
# ----------------------------------------------------------------------------


def _unbatch(d: dict, i: int) -> dict:
    """Sub-env i's entries of a gymnasium 1.x vector info dict (``_key`` masks honoured)."""
    out = {}
    for key, value in d.items():
        if key.startswith("_"):
            continue
        mask = d.get(f"_{key}")
        if mask is not None and not mask[i]:
            continue
        out[key] = _unbatch(value, i) if isinstance(value, dict) else value[i]
    return out


class EpisodeRecorder:
    """``_tg_final_infos``: 0.29's ``infos["final_info"]`` list from 1.x's layout, and a CSV
    row for every finished episode."""

    def __init__(self, env_id: str, csv_path: Path, total: int):
        self.env_id = env_id
        self.rows: list[dict] = []
        self.t0 = time.perf_counter()
        self.total = total
        self._next_report = 0.1
        self._fh = open(csv_path, "w", newline="", encoding="utf-8")  # noqa: SIM115
        self._csv = csv.DictWriter(self._fh, fieldnames=CSV_FIELDS)
        self._csv.writeheader()
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()

    def final_infos(self, infos: dict, global_step: int) -> list:
        done = infos.get("_final_info")
        if done is None:
            return []
        out = []
        for i, ended in enumerate(done):
            info = _unbatch(infos["final_info"], i) if ended else None
            out.append(info)
            if info and "episode" in info:
                self.record(info, int(global_step))
        return out

    def record(self, info: dict, global_step: int) -> None:
        success = info.get("is_success")
        row = {"env_id": self.env_id, "episode": len(self.rows) + 1, "global_step": global_step,
               "return": float(info["episode"]["r"]), "length": int(info["episode"]["l"]),
               "is_success": "" if success is None else int(bool(success)),
               "wall_s": round(time.perf_counter() - self.t0, 3)}
        self.rows.append(row)
        self._csv.writerow(row)
        self._fh.flush()
        if global_step >= self._next_report * self.total:
            while global_step >= self._next_report * self.total:
                self._next_report += 0.1
            s = summarize(self.rows, global_step, row["wall_s"])
            print(f"  {self.env_id}: {global_step}/{self.total} steps, {len(self.rows)} episodes,"
                  f" last tenth: success {_pct(s['success_rate_last_tenth'])}, mean return "
                  f"{s['mean_return_last_tenth']:.3f}  ({row['wall_s']:.0f} s)",
                  file=sys.__stdout__, flush=True)


def summarize(rows: list[dict], steps: int, wall_s: float) -> dict:
    n = len(rows)
    k = max(1, math.ceil(n / 10))
    first, last = rows[:k], rows[-k:]
    succ = [r["is_success"] for r in last if r["is_success"] != ""]
    nan = float("nan")
    return {"steps": steps, "wall_s": wall_s, "steps_per_s": steps / wall_s if wall_s else nan,
            "episodes": n, "tenth": k if n else 0,
            "success_rate_last_tenth": float(np.mean(succ)) if succ else nan,
            "successes": sum(int(r["is_success"] or 0) for r in rows),
            "mean_return_first_tenth": float(np.mean([r["return"] for r in first])) if n else nan,
            "mean_return_last_tenth": float(np.mean([r["return"] for r in last])) if n else nan}


def _pct(x: float) -> str:
    return "-" if x != x else f"{100 * x:.0f} %"


# ----------------------------------------------------------------------------
# Running CleanRL
# ----------------------------------------------------------------------------


def run_cleanrl(path: Path, source: str, env_id: str, total: int, seed: int,
                out_dir: Path) -> dict:
    """CleanRL's patched script as ``__main__`` on ``env_id``; its summary."""
    name = env_id.removeprefix("TetherGym/").rsplit("-v", 1)[0]
    if env_id.startswith(f"{PREVIEW_NAMESPACE}/"):  # a preview: its version in the file names
        name = env_id.split("/", 1)[1]
    recorder = EpisodeRecorder(env_id, out_dir / f"episodes_{name}.csv", total)
    module = types.ModuleType("__main__")
    module.__file__ = str(path)
    module.__dict__.update(_tg_final_infos=recorder.final_infos,
                           _TgNullSummaryWriter=_TgNullSummaryWriter)
    code = compile(source, str(path), "exec")
    argv = [str(path), "--env-id", env_id, "--total-timesteps", str(total), "--seed", str(seed)]
    saved_main, saved_argv, saved_cwd = sys.modules["__main__"], sys.argv, os.getcwd()
    t0 = time.perf_counter()
    try:
        with open(out_dir / f"cleanrl_{name}.log", "w", encoding="utf-8") as log, \
                contextlib.redirect_stdout(log):
            sys.modules["__main__"] = module
            sys.argv = argv
            os.chdir(out_dir)
            with warnings.catch_warnings():
                # tyro on CleanRL's `wandb_entity: str = None` and `target_kl: float = None`
                warnings.filterwarnings("ignore", message="The field .* is annotated with type",
                                        category=UserWarning)
                exec(code, module.__dict__)  # noqa: S102  (CleanRL's pinned, checked file)
    finally:
        sys.modules["__main__"], sys.argv = saved_main, saved_argv
        os.chdir(saved_cwd)
        recorder.close()
    wall = time.perf_counter() - t0
    steps = int(module.__dict__.get("global_step", 0))
    res = {"env_id": env_id, "seed": seed, "total_timesteps": total,
           **summarize(recorder.rows, steps, wall),
           "csv": str(out_dir / f"episodes_{name}.csv")}
    return res


def markdown(res: dict) -> str:
    lines = [
        "# Stock CleanRL PPO on tether-gym ids",
        "",
        f"CleanRL {CLEANRL_FILE} at {CLEANRL_COMMIT} (SHA-256 {CLEANRL_SHA256[:16]}...), default "
        f"hyperparameters, gymnasium {gym.__version__} patches in memory; seed {res['seed']}; "
        f"torch {res['torch_threads']} thread(s); {res['machine']}; load averages "
        f"{', '.join(f'{v:.2f}' for v in res['load_avg_start'])} at the start, "
        f"{', '.join(f'{v:.2f}' for v in res['load_avg_end'])} at the end.",
        "",
        *([f"Diagnostic, not the task: scenario overrides {res['env_overrides']}.", ""]
          if res.get("env_overrides") else []),
        "| env id | steps | wall s | steps/s | episodes | success, last tenth "
        "| mean return, first tenth | mean return, last tenth |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in res["runs"]:
        lines.append(f"| {r['env_id']} | {r['steps']} | {r['wall_s']:.0f} | "
                     f"{r['steps_per_s']:,.0f} | {r['episodes']} | "
                     f"{_pct(r['success_rate_last_tenth'])} ({r['tenth']} episodes) | "
                     f"{r['mean_return_first_tenth']:.3f} | {r['mean_return_last_tenth']:.3f} |")
    lines.append("")
    return "\n".join(lines)


def _first_success_step(rows: list[dict]) -> int | None:
    """The global step at which the first training episode succeeded (None: none did)."""
    return next((int(r["global_step"]) for r in rows if r["is_success"] == 1), None)


def best_tenth(rows: list[dict]) -> float:
    """The highest success rate of the ten consecutive tenths of the training episodes (the
    last tenth's is the summary's; a run that learned and then lost it shows here)."""
    flags = [r["is_success"] == 1 for r in rows if r["is_success"] != ""]
    if not flags:
        return float("nan")
    k = max(1, math.ceil(len(flags) / 10))
    return max(sum(flags[i:i + k]) / len(flags[i:i + k]) for i in range(0, len(flags), k))


#: the runs the README's table shows (``table --readme README.md`` rewrites it), relative to
#: the repository
README_RUNS = ("results/benchmark/stock_ppo_v2_hold/stationkeeping",
               "results/benchmark/stock_ppo_v2_pace/stationkeeping",
               "results/benchmark/stock_ppo_v2_damper/stationkeeping",
               "results/benchmark/stock_ppo_v2_schedule/retrieval",
               "results/benchmark/stock_ppo_v2_schedule/static_v1_reward",
               "results/benchmark/stock_ppo_v2_schedule/static",
               "results/benchmark/stock_ppo_v2_servo/static",
               "results/benchmark/stock_ppo_v2_servo/static_s2",
               "results/benchmark/stock_ppo_v2_schedule/deployment",
               "results/benchmark/stock_ppo_v2_pump/deployment")
README_MARKERS = ("<!-- stock_ppo:table start -->", "<!-- stock_ppo:table end -->")


def readme_block(text: str) -> str:
    """The README's table, between :data:`README_MARKERS` (a ValueError if absent)."""
    start, end = README_MARKERS
    if text.count(start) != 1 or text.count(end) != 1:
        raise ValueError(f"the README needs one {start} ... {end} block")
    return text.split(start, 1)[1].split(end, 1)[0].strip("\n") + "\n"


def table(run_dirs: list[Path], root: Path) -> str:
    """One markdown table over the summaries of several ``--out`` directories (the README's):
    the id (a diagnostic's overrides named), the seed, steps, wall time, the load at the end, the
    episodes, the first successful episode's step and the last tenth's success rate."""
    lines = ["| env id | seed | steps | wall min (load at the end) | episodes | first success "
             "at step | success, best tenth | success, last tenth |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for d in run_dirs:
        res = _summary_of(d)
        for r in res["runs"]:
            rows = _read_episodes(d / Path(r["csv"]).name)
            first = _first_success_step(rows)
            label = r["env_id"]
            if res.get("env_overrides"):
                label += " with " + ", ".join(f"`{k}={v}`" for k, v in res["env_overrides"].items())
            note = d / "note.txt"  # what differed from the id's task as it is now
            if note.is_file():
                label += f" ({note.read_text(encoding='utf-8').strip()})"
            if res.get("stopped"):
                label += f", stopped at {r['steps']:,} of {r['total_timesteps']:,}"
            page = d / ("summary.md" if (d / "summary.md").is_file() else Path(r["csv"]).name)
            link = page.relative_to(root).as_posix()
            load = "-" if res.get("load_avg_end") is None else f"{res['load_avg_end'][0]:.1f}"
            seed = r.get("seed", res.get("seed"))
            lines.append(f"| [{label}]({link}) | {'-' if seed is None else seed} | "
                         f"{r['steps']:,} | {r['wall_s'] / 60:.0f} "
                         f"({load}) | {r['episodes']:,} | "
                         f"{'-' if first is None else f'{first:,}'} | "
                         f"{_pct(best_tenth(rows))} | "
                         f"{_pct(r['success_rate_last_tenth'])} |")
    return "\n".join(lines) + "\n"


def _read_episodes(csv_path: Path) -> list[dict]:
    with open(csv_path, encoding="utf-8", newline="") as f:
        return [{**r, "return": float(r["return"]),
                 "is_success": "" if r["is_success"] == "" else int(r["is_success"])}
                for r in csv.DictReader(f)]


def _summary_of(d: Path) -> dict:
    """A run's summary.json; for a run stopped before its end (no summary.json), the summary
    of its episodes CSV (``stopped`` set; the load and the step budget from ``stopped.json``,
    which names them, else unknown)."""
    if (d / "summary.json").is_file():
        return json.loads((d / "summary.json").read_text(encoding="utf-8"))
    csvs = sorted(d.glob("episodes_*.csv"))
    if len(csvs) != 1:
        raise ValueError(f"{d}: no summary.json and not one episodes_*.csv")
    rows = _read_episodes(csvs[0])
    if not rows:
        raise ValueError(f"{csvs[0]}: no episode")
    meta = json.loads((d / "stopped.json").read_text(encoding="utf-8")) \
        if (d / "stopped.json").is_file() else {}
    steps, wall = int(rows[-1]["global_step"]), float(rows[-1]["wall_s"])
    run = {"env_id": rows[0]["env_id"], "total_timesteps": meta.get("total_timesteps", 0),
           **summarize(rows, steps, wall), "csv": csvs[0].name}
    return {"stopped": True, "env_overrides": meta.get("env_overrides", {}),
            "load_avg_end": meta.get("load_avg_end"), "runs": [run]}


def _json_safe(obj):
    """NaN (no episode, no success key) as null: strict JSON."""
    if isinstance(obj, float) and obj != obj:
        return None
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_safe(v) for v in obj]
    return obj


def _load() -> tuple[float, float, float]:
    try:
        return os.getloadavg()
    except OSError:
        return (float("nan"),) * 3


#: the namespace of the v2 tasks in progress (the package registers them), and of the
#: diagnostics registered here
PREVIEW_NAMESPACE = registration.PREVIEW_NAMESPACE


def _diagnostic_id(env_id: str, overrides: dict) -> str:
    """``env_id`` with scenario overrides (a diagnostic, not the task): registered here as
    ``TetherGymPreview/<Task>Diagnostic-v<k>``, its overrides in the env's kwargs."""
    spec = gym.spec(env_id)
    name, version = env_id.split("/", 1)[1].rsplit("-v", 1)
    new_id = f"{PREVIEW_NAMESPACE}/{name}Diagnostic-v{version}"
    if new_id not in gym.registry:
        gym.register(id=new_id, entry_point=spec.entry_point,
                     kwargs={**spec.kwargs, **overrides}, max_episode_steps=None)
    return new_id


def _preview_id(name: str) -> str:
    """``name`` itself if it is a registered id; for a v2 scenario in progress
    (``halo_retrieval_v2``), its preview id ``TetherGymPreview/HaloRetrieval-v2``."""
    if name in gym.registry:
        return name
    ids = {scenario: env_id for env_id, scenario in registration.PREVIEW_SCENARIOS.items()}
    return ids.get(name, name)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["table"]:
        tp = argparse.ArgumentParser(prog="bench_stock_ppo.py table",
                                     description="one markdown table over several runs' "
                                                 "summaries (relative links from --root)")
        tp.add_argument("dirs", nargs="*", type=Path, metavar="DIR",
                        help="--out directories holding a summary.json (default, with "
                             "--readme: the README's runs)")
        tp.add_argument("--root", type=Path, default=Path.cwd(),
                        help="the directory the links are relative to (default: here)")
        tp.add_argument("--readme", type=Path, default=None, metavar="README",
                        help="rewrite the table between the README's stock_ppo:table markers "
                             "(atomically) instead of printing it")
        targs = tp.parse_args(argv[1:])
        root = (targs.readme.parent if targs.readme else targs.root).resolve()
        dirs = targs.dirs or ([root / d for d in README_RUNS] if targs.readme else [])
        if not dirs:
            tp.error("no run directories (give DIRs, or --readme for the README's runs)")
        missing = [str(d) for d in dirs if not (d / "summary.json").is_file()
                   and len(list(d.glob("episodes_*.csv"))) != 1]
        if missing:
            tp.error(f"no summary.json (nor one episodes CSV) in: {', '.join(missing)}")
        body = table([d.resolve() for d in dirs], root)
        if targs.readme is None:
            print(body, end="")
            return 0
        text = targs.readme.read_text(encoding="utf-8")
        try:
            readme_block(text)
        except ValueError as exc:
            tp.error(str(exc))
        start, end = README_MARKERS
        head, rest = text.split(start, 1)
        tail = rest.split(end, 1)[1]
        atomic_write_text(targs.readme, f"{head}{start}\n{body}{end}{tail}")
        print(f"wrote the table of {len(dirs)} runs into {targs.readme}")
        return 0
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cleanrl", required=True, metavar="PATH",
                    help=f"a CleanRL checkout at {CLEANRL_COMMIT[:12]} or its {CLEANRL_FILE}")
    ap.add_argument("--quick", action="store_true",
                    help=f"{QUICK_STEPS} steps (one rollout) on the first id only")
    ap.add_argument("--ids", nargs="+", default=None, metavar="ID",
                    help="env ids (default: the four v1 tasks; --quick: the first), or the "
                         "scenario names of the v2 tasks in progress (halo_retrieval_v2 for "
                         f"{PREVIEW_NAMESPACE}/HaloRetrieval-v2)")
    ap.add_argument("--total-timesteps", type=int, default=None,
                    help=f"CleanRL's --total-timesteps per id (default 2000000, --quick "
                         f"{QUICK_STEPS})")
    ap.add_argument("--seed", type=int, default=1, help="CleanRL's --seed (default 1, its own)")
    ap.add_argument("--env-override", action="append", default=[], metavar="KEY=VALUE",
                    help="a scenario override for a diagnostic run (max_thrust_newton=0): the "
                         f"id runs as {PREVIEW_NAMESPACE}/<Task>Diagnostic-v<k>, not the task")
    ap.add_argument("--torch-threads", type=int, default=1, help="torch threads (1)")
    ap.add_argument("--out", metavar="DIR", default=DEFAULT_OUT,
                    help=f"directory of the CSVs, logs and summary (default {DEFAULT_OUT})")
    args = ap.parse_args(argv)
    ids = args.ids or list(DEFAULT_IDS[:1] if args.quick else DEFAULT_IDS)
    total = args.total_timesteps or (QUICK_STEPS if args.quick else 2_000_000)
    if total < CLEANRL_BATCH:
        ap.error(f"--total-timesteps must be >= {CLEANRL_BATCH} (CleanRL's rollout: 1 env x "
                 "2048 steps; fewer trains nothing)")
    ids = [_preview_id(i) for i in ids]
    unknown = [i for i in ids if i not in gym.registry]
    if unknown:
        ap.error(f"unknown env id(s): {', '.join(unknown)} (allowed: registered ids, or the "
                 f"scenario name of a v2 task in progress such as halo_retrieval_v2)")
    if args.env_override:
        from tether_gym.envs import ConfigError, load_scenario
        from tether_gym.overrides import parse_assignments

        try:
            overrides = parse_assignments(args.env_override, "--env-override")
            for env_id in ids:
                load_scenario(gym.spec(env_id).kwargs["scenario"], **overrides)
        except (ConfigError, ValueError) as exc:
            ap.error(str(exc))
        ids = [_diagnostic_id(i, overrides) for i in ids]
    try:
        path = cleanrl_path(args.cleanrl).resolve()
        text = read_checked(path)
        if importlib.util.find_spec("tyro") is None:
            raise StockPPOError("CleanRL's script needs tyro (its CLI library): pip install tyro")
    except StockPPOError as exc:
        print(f"bench_stock_ppo: error: {exc}", file=sys.stderr)
        return 2
    tensorboard = importlib.util.find_spec("tensorboard") is not None
    source = patched_source(text, tensorboard)

    import torch

    torch.set_num_threads(args.torch_threads)
    out_dir = Path(args.out).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    res = {"cleanrl_commit": CLEANRL_COMMIT, "cleanrl_sha256": CLEANRL_SHA256,
           "cleanrl_path": str(path), "seed": args.seed, "total_timesteps": total,
           "torch_threads": args.torch_threads, "tensorboard": tensorboard,
           "machine": f"{platform.machine()}, nproc {len(os.sched_getaffinity(0))}",
           "versions": {"python": platform.python_version(), "gymnasium": gym.__version__,
                        "torch": torch.__version__, "numpy": np.__version__},
           "load_avg_start": _load(),
           "env_overrides": overrides if args.env_override else {}}
    print(f"stock CleanRL PPO ({'quick' if args.quick else 'full'}): {CLEANRL_FILE} at "
          f"{CLEANRL_COMMIT[:12]}, default hyperparameters, {total} steps per id, seed "
          f"{args.seed}; gymnasium {gym.__version__}, torch {torch.__version__} "
          f"({args.torch_threads} thread), {res['machine']}, load averages "
          f"{', '.join(f'{v:.2f}' for v in res['load_avg_start'])}")
    print(f"patched in memory: {'; '.join(p[0] for p in PATCHES)}"
          + ("" if tensorboard else f"; {TENSORBOARD_PATCH[0]}"))
    print(f"output: {out_dir}")
    runs = []
    for env_id in ids:
        r = run_cleanrl(path, source, env_id, total, args.seed, out_dir)
        runs.append(r)
        print(f"{env_id}: {r['steps']} steps in {r['wall_s']:.0f} s ({r['steps_per_s']:,.0f} "
              f"steps/s), {r['episodes']} episodes ({r['successes']} successful); last tenth "
              f"({r['tenth']} episodes): success rate {_pct(r['success_rate_last_tenth'])}; mean "
              f"return first tenth {r['mean_return_first_tenth']:.3f}, last tenth "
              f"{r['mean_return_last_tenth']:.3f}", flush=True)
    res["runs"] = runs
    res["load_avg_end"] = _load()
    print(f"load averages at the end: {', '.join(f'{v:.2f}' for v in res['load_avg_end'])}")
    atomic_write_text(out_dir / "summary.md", markdown(res))
    atomic_write_text(out_dir / "summary.json", json.dumps(_json_safe(res), indent=2) + "\n")
    print(f"wrote {out_dir / 'summary.md'}, {out_dir / 'summary.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
