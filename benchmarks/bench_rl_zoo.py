"""Stock algorithms learn from the id alone: RL Baselines3 Zoo's PPO, one hyperparameter file.

Run as::

    python benchmarks/bench_rl_zoo.py --ids TetherGymPreview/HaloRetrieval-v2 --seed 0
    python benchmarks/bench_rl_zoo.py --algo tqc --ids TetherGymPreview/HaloStationkeeping-v2
    python benchmarks/bench_rl_zoo.py --quick          # 16,384 steps on the station-keeping
    python benchmarks/bench_rl_zoo.py table            # the table of the runs in --out
    python benchmarks/bench_rl_zoo.py table --readme README.md   # the README's table
    python benchmarks/bench_rl_zoo.py reevaluate --work runs/rl_zoo \
        results/benchmark/rl_zoo_v2/HaloRetrieval_s0   # the env revised: held out again

What it measures: whether RL Zoo (``rl_zoo3``, installed from the package index, not part of
this repository) trains our tasks with one hyperparameter file for every task,
``hyperparams/ppo.yml``, given nothing from this project but ``--gym-packages tether_gym``
(which registers the ids); with ``--algo tqc`` the off-policy rows, from
``hyperparams/tqc.yml``, one budget for every task of about 30 minutes here.
Per id (``--ids``, default the v2 tasks) and ``--seed`` it runs, as a subprocess in a
scratch log folder (``--work``, default ``runs/rl_zoo``)::

    python -m rl_zoo3.train --algo ALGO --env ID --gym-packages tether_gym \\
        --conf-file hyperparams/ALGO.yml --seed S --num-threads 1 -f WORK/S

with the zoo's own defaults for everything else (its evaluation every 25,000 steps on 5
episodes, which it uses to keep ``best_model.zip``).  ``--num-threads 1``: the machine is
shared; the number of threads is not a hyperparameter.  Then it loads the zoo's final model
and its best model with plain ``PPO.load`` (``TQC.load``; no VecNormalize
file: the recipes do not normalise observations) and runs each, deterministically, on
``gym.make(ID)`` for 100 episodes on held-out seeds 10000-10099, which no tuning touched.

Files in ``--out`` (default ``results/benchmark/rl_zoo_v2``), per run ``<Task>_s<seed>/``
(``<Task>_<algo>_s<seed>/`` for an algorithm other than PPO):
``summary.json`` (steps, wall time, the load average at the end, the success rate of the last
tenth of the training episodes, as the zoo's monitor recorded them, and the held-out success
of the final and the best model), ``episodes.csv`` (every training episode: reward, length,
time, is_success), ``config.yml`` and ``args.yml`` (the zoo's record of the hyperparameters
and arguments) and ``train.log`` (the zoo's output).  Only text: the models stay in
``--work``.  Every file is written atomically; a run whose ``summary.json`` exists is not
repeated (an interrupted run starts again).  Nothing is timed against a goal and there is no
pass/fail: the numbers are printed.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym

import tether_gym  # noqa: F401  (registers the ids)
from tether_gym.io import atomic_write_json, atomic_write_text

ROOT = Path(__file__).resolve().parents[1]
HYPERPARAMS = ROOT / "hyperparams" / "ppo.yml"
#: the algorithms this benchmark runs: PPO, and the off-policy TQC (sb3-contrib)
ALGOS = ("ppo", "tqc")
V2_IDS = ("TetherGymPreview/HaloStationkeeping-v2", "TetherGymPreview/HaloRetrieval-v2",
          "TetherGymPreview/L2StaticReconfiguration-v2", "TetherGymPreview/HaloDeployment-v2")
#: the held-out seeds of the evaluation (the recipes' held-out seeds: no tuning touched them)
HELD_OUT_SEEDS = range(10_000, 10_100)
README_MARKERS = ("<!-- rl_zoo:table start -->", "<!-- rl_zoo:table end -->")
TEXT_FILES = ("config.yml", "args.yml")


def zoo_name(env_id: str) -> str:
    """The zoo's folder name of ``env_id`` (``TetherGymPreview/HaloRetrieval-v2``:
    ``TetherGymPreview-HaloRetrieval-v2``)."""
    return env_id.replace("/", "-").replace(":", "-")


def run_dir_name(env_id: str, seed: int, algo: str = "ppo") -> str:
    task = env_id.split('/')[-1].rsplit('-v', 1)[0]
    return f"{task}_s{seed}" if algo == "ppo" else f"{task}_{algo}_s{seed}"


def algo_class(algo: str):
    """The SB3 (or sb3-contrib) class that loads a zoo model of ``algo``."""
    if algo == "tqc":
        from sb3_contrib import TQC

        return TQC
    import stable_baselines3

    return getattr(stable_baselines3, algo.upper())


def merged_episodes(log_dir: Path) -> list[dict]:
    """Every training episode of the zoo's monitor files (one per env), in time order."""
    rows = []
    for path in sorted(log_dir.glob("*.monitor.csv")):
        with open(path, encoding="utf-8", newline="") as f:
            f.readline()  # the monitor's JSON header
            for r in csv.DictReader(f):
                rows.append({"r": float(r["r"]), "l": int(r["l"]), "t": float(r["t"]),
                             "is_success": r.get("is_success", "")})
    rows.sort(key=lambda r: r["t"])
    return rows


def last_tenth_success(rows: list[dict]) -> float | None:
    tail = rows[len(rows) - math.ceil(len(rows) / 10):] if rows else []
    flags = [r["is_success"] for r in tail if r["is_success"] != ""]
    if not flags:
        return None
    return sum(str(f).lower() in ("true", "1", "1.0") for f in flags) / len(flags)


def held_out_success(model_path: Path, env_id: str, seeds=HELD_OUT_SEEDS,
                     algo: str = "ppo") -> float:
    """The share of ``seeds`` whose deterministic episode of ``PPO.load(model_path)`` (the
    class of ``algo``) on ``gym.make(env_id)`` succeeds."""
    import torch

    torch.set_num_threads(1)
    model = algo_class(algo).load(model_path, device="cpu")
    env = gym.make(env_id)
    wins = 0
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        wins += bool(info.get("is_success", False))
    env.close()
    return wins / len(seeds)


def run(env_id: str, seed: int, out: Path, work: Path, n_timesteps: int | None,
        hyperparams: Path = HYPERPARAMS, seeds=HELD_OUT_SEEDS, algo: str = "ppo") -> dict:
    """Train ``env_id`` with the zoo and evaluate it; the summary (see the module's text)."""
    if env_id not in gym.registry:
        raise ValueError(f"--ids: {env_id!r} is not a registered id (tether_gym registers "
                         f"{', '.join(V2_IDS)} and the v1 ids)")
    dest = out / run_dir_name(env_id, seed, algo)
    if (dest / "summary.json").is_file():
        print(f"{dest}: done before, kept")
        return json.loads((dest / "summary.json").read_text(encoding="utf-8"))
    folder = work / f"s{seed}"
    log_dir = folder / algo / f"{zoo_name(env_id)}_1"
    if log_dir.exists():  # an interrupted run starts again
        shutil.rmtree(log_dir)
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", env_id,
           "--gym-packages", "tether_gym", "--conf-file", str(hyperparams), "--seed", str(seed),
           "--num-threads", "1", "-f", str(folder)]
    if n_timesteps is not None:
        cmd += ["-n", str(n_timesteps)]
    print(" ".join(cmd), flush=True)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    load = os.getloadavg()
    dest.mkdir(parents=True, exist_ok=True)
    atomic_write_text(dest / "train.log", proc.stdout[-200_000:] + proc.stderr[-50_000:])
    if proc.returncode != 0:
        raise RuntimeError(f"rl_zoo3 failed (exit {proc.returncode}); see {dest / 'train.log'}")
    for name in TEXT_FILES:
        src = log_dir / zoo_name(env_id) / name
        if src.is_file():
            atomic_write_text(dest / name, src.read_text(encoding="utf-8"))
    rows = merged_episodes(log_dir)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=["r", "l", "t", "is_success"], lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(dest / "episodes.csv", buf.getvalue())
    final = log_dir / f"{zoo_name(env_id)}.zip"
    best = log_dir / "best_model.zip"
    summary = {
        "env_id": env_id, "seed": seed, "algo": algo,
        "hyperparams": hyperparams.relative_to(ROOT).as_posix()
        if hyperparams.is_relative_to(ROOT) else str(hyperparams),
        "steps": algo_class(algo).load(final, device="cpu").num_timesteps,
        "episodes": len(rows), "wall_s": wall,
        "load_avg_end": list(load), "success_last_tenth": last_tenth_success(rows),
        "held_out_seeds": [seeds.start, seeds.stop - 1],
        "held_out_success_final": held_out_success(final, env_id, seeds, algo),
        "held_out_success_best": (held_out_success(best, env_id, seeds, algo) if best.is_file()
                                  else None),
    }
    atomic_write_json(dest / "summary.json", summary)
    print(json.dumps(summary, indent=1))
    return summary


def reevaluate(dest: Path, work: Path, seeds=HELD_OUT_SEEDS) -> dict:
    """Run a finished run's final and best models (in ``work``, as :func:`run` left them)
    again on the held-out seeds of its id as the env is now (after an env revision); the
    summary gets the new held-out rates, the ones before (``*_before``) and the time
    (``reevaluated``), written atomically."""
    import datetime as dt

    path = dest / "summary.json"
    if not path.is_file():
        raise ValueError(f"{dest}: no summary.json (not a finished run)")
    s = json.loads(path.read_text(encoding="utf-8"))
    algo, env_id = s.get("algo", "ppo"), s["env_id"]
    log_dir = work / f"s{s['seed']}" / algo / f"{zoo_name(env_id)}_1"
    final, best = log_dir / f"{zoo_name(env_id)}.zip", log_dir / "best_model.zip"
    if not final.is_file():
        raise FileNotFoundError(f"{dest}: its final model {final} is missing (--work is the "
                                "folder the run was trained in)")
    for key, model in (("held_out_success_final", final), ("held_out_success_best", best)):
        s.setdefault(f"{key}_before", s[key])
        s[key] = held_out_success(model, env_id, seeds, algo) if model.is_file() else None
    s["reevaluated"] = dt.datetime.now().isoformat(timespec="seconds")
    atomic_write_json(path, s)
    print(f"{dest}: held out {_pct(s['held_out_success_final'])} final, "
          f"{_pct(s['held_out_success_best'])} best (before "
          f"{_pct(s['held_out_success_final_before'])}, "
          f"{_pct(s['held_out_success_best_before'])})", flush=True)
    return s


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.0f} %"


def table(out: Path, root: Path) -> str:
    """One markdown row per run summary in ``out`` (links relative to ``root``)."""
    lines = ["| env id | algorithm | seed | steps | wall min (load at the end) | success, last "
             "tenth of training | held out, final model | held out, zoo's best model |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for path in sorted(out.glob("*/summary.json")):
        s = json.loads(path.read_text(encoding="utf-8"))
        link = path.relative_to(root).as_posix()
        lines.append(f"| [{s['env_id']}]({link}) | {s.get('algo', 'ppo').upper()} | "
                     f"{s['seed']} | {s['steps']:,} | "
                     f"{s['wall_s'] / 60:.0f} ({s['load_avg_end'][0]:.1f}) | "
                     f"{_pct(s['success_last_tenth'])} | {_pct(s['held_out_success_final'])} | "
                     f"{_pct(s['held_out_success_best'])} |")
    return "\n".join(lines) + "\n"


def write_readme(readme: Path, text: str) -> None:
    """The table between the README's ``rl_zoo:table`` markers, rewritten atomically."""
    from tether_gym.agents.readme import rewrite_between_markers

    rewrite_between_markers(readme, "table", text, prefix="rl_zoo")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["table"]:
        tp = argparse.ArgumentParser(prog="bench_rl_zoo.py table",
                                     description="the markdown table of the runs in --out")
        tp.add_argument("--out", type=Path, default=ROOT / "results/benchmark/rl_zoo_v2")
        tp.add_argument("--readme", type=Path, default=None,
                        help="rewrite the table between the README's rl_zoo:table markers")
        a = tp.parse_args(argv[1:])
        root = (a.readme.parent if a.readme else Path.cwd()).resolve()
        text = table(a.out.resolve(), root)
        if a.readme:
            write_readme(a.readme, text)
        else:
            print(text, end="")
        return 0
    if argv[:1] == ["reevaluate"]:
        rp = argparse.ArgumentParser(prog="bench_rl_zoo.py reevaluate",
                                     description="held out again, on the env as it is now")
        rp.add_argument("dirs", nargs="+", type=Path, help="run directories (<Task>_s<seed>)")
        rp.add_argument("--work", type=Path, default=Path("runs/rl_zoo"),
                        help="the zoo's log folder the runs were trained in (default "
                             "runs/rl_zoo)")
        a = rp.parse_args(argv[1:])
        for d in a.dirs:
            reevaluate(d, a.work)
        return 0
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ids", nargs="+", default=list(V2_IDS), metavar="ID",
                    help="registered env ids (default: the four v2 tasks)")
    ap.add_argument("--seed", type=int, default=0, help="the zoo's --seed (default 0)")
    ap.add_argument("--out", type=Path, default=ROOT / "results/benchmark/rl_zoo_v2",
                    help="where the runs' text goes (default results/benchmark/rl_zoo_v2)")
    ap.add_argument("--work", type=Path, default=Path("runs/rl_zoo"),
                    help="the zoo's log folder: models, VecNormalize files (default runs/rl_zoo)")
    ap.add_argument("--algo", choices=ALGOS, default="ppo",
                    help="the zoo's --algo (default ppo; tqc needs sb3-contrib)")
    ap.add_argument("--hyperparams", type=Path, default=None,
                    help="the zoo's --conf-file (default hyperparams/<algo>.yml)")
    ap.add_argument("--quick", action="store_true",
                    help="16,384 steps on the station-keeping into --work, 4 held-out "
                         "episodes (a smoke test)")
    a = ap.parse_args(argv)
    if a.quick:
        a.ids, a.out = [V2_IDS[0]], a.work / "quick"
    hyperparams = a.hyperparams or ROOT / "hyperparams" / f"{a.algo}.yml"
    if not hyperparams.is_file():
        ap.error(f"--hyperparams: no file {hyperparams}")
    for env_id in a.ids:
        run(env_id, a.seed, a.out, a.work, 16_384 if a.quick else None, hyperparams.resolve(),
            range(10_000, 10_004) if a.quick else HELD_OUT_SEEDS, a.algo)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
