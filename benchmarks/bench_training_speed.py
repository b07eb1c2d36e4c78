"""SB3 PPO training throughput on tether-gym's ids against CartPole-v1, same settings, one run.

Run as::

    python benchmarks/bench_training_speed.py            # full: >= 1e5 env-steps per run,
                                                         # 16 envs then 1 env (~20 min on 2 cores)
    python benchmarks/bench_training_speed.py --quick    # >= 4096 env-steps per run
    python benchmarks/bench_training_speed.py --ids TetherGym/HaloRetrieval-v1 --n-envs 16 \\
        --steps 20000
    python benchmarks/bench_training_speed.py --out training_speed.md   # also a markdown table

What is timed: ``model.learn(total_timesteps=--steps)`` of Stable-Baselines3's PPO from an
untrained policy (rollouts, resets and updates inside the timing), on each ``--ids`` id
(default the four v1 tasks) and on ``CartPole-v1``, at each ``--n-envs`` (default ``16 1``),
all in one process so that the ratios are measured under the same load.  Throughput is
env-steps per wall-second, ``model.num_timesteps / wall``; learn stops after the first whole
rollout that reaches ``--steps``, so ``num_timesteps`` is a multiple of the rollout size.

Settings (the same for every env):

* ``PPO("MlpPolicy", venv, n_steps=max(64, 2048 // n_envs), seed=--seed, device="cpu")``:
  one rollout is 2048 env-steps in all (n_steps 128 at 16 envs, 2048 at 1 env), every other
  hyperparameter is SB3's default (batch_size 64, n_epochs 10, learning_rate 3e-4, gamma
  0.99, gae_lambda 0.95, clip_range 0.2, net_arch [64, 64]): 320 gradient steps a rollout.
* ``torch.set_num_threads(1)`` (and numba's default threads: the native batch runs numba
  threads over the formations only from 64 envs up, so not at 16 or 1).
* tether-gym ids: :class:`tether_gym.envs.sb3.SB3VecEnv` ``(id, n_envs)`` (the native batch,
  one compiled call per step, Monitor statistics built in), ``seed(--seed)``, with none of the
  training side's action maps (line frame, reel modes, residual).
* CartPole-v1: SB3's ``make_vec_env("CartPole-v1", n_envs, seed=--seed)`` (a DummyVecEnv of
  Monitor-wrapped ``gym.make`` envs).
* Both then in ``VecNormalize(norm_obs=True, norm_reward=True)`` (SB3's clip_obs 10, gamma
  0.99), as the project's PPO configs train; ``--no-normalize`` drops it from both.

Method: before any timing, one 2048-step PPO learn on CartPole warms torch up, and every env
is created, reset and stepped 5 times with sampled actions outside its timing (numba loads or
compiles its kernels on the first step of a process).  At each n_envs CartPole is timed
before and after the tether-gym ids; its reference throughput is the mean of the two (both
printed: their spread shows how much the load moved).  Also printed: the CPU share of each
run (process CPU time / wall time: under 100 % the process waited for a core), the load
averages at the start and the end, and the machine.

Ratios (goals): tether-gym id env-steps/s / CartPole-v1 env-steps/s, >= 0.8 at 16 envs and
>= 0.25 at 1 env (no goal at other n_envs).  The goals are printed as PASS / MISS; the exit
code is 0 either way (the machine is shared and timings are noisy).

Only ``--out PATH`` writes to disk: a markdown table (atomically, with
:func:`tether_gym.io.atomic_write_text`).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import gymnasium as gym
import numpy as np
import stable_baselines3
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

import tether_gym  # noqa: F401  (registers the ids)
from tether_gym.envs.sb3 import SB3VecEnv
from tether_gym.io import atomic_write_text

DEFAULT_IDS = ("TetherGym/HaloRetrieval-v1", "TetherGym/HaloStationkeeping-v1",
               "TetherGym/HaloDeployment-v1", "TetherGym/L2StaticReconfiguration-v1")
CARTPOLE_ID = "CartPole-v1"
ROLLOUT = 2048
MIN_N_STEPS = 64
GOALS = {16: 0.8, 1: 0.25}
WARMUP_STEPS = 5


# ----------------------------------------------------------------------------
# Timing
# ----------------------------------------------------------------------------


def n_steps_for(n_envs: int) -> int:
    return max(MIN_N_STEPS, ROLLOUT // n_envs)


def make_venv(env_id: str, n_envs: int, seed: int, normalize: bool, **overrides) -> VecEnv:
    """The VecEnv PPO trains on (see the module docstring), warmed up with sampled actions;
    ``overrides``: scenario settings of a tether-gym id."""
    if env_id == CARTPOLE_ID:
        venv = make_vec_env(CARTPOLE_ID, n_envs=n_envs, seed=seed)
    else:
        venv = SB3VecEnv(env_id, n_envs, **overrides)
        venv.seed(seed)
    venv.action_space.seed(seed)
    venv.reset()
    for _ in range(WARMUP_STEPS):
        venv.step(np.stack([venv.action_space.sample() for _ in range(n_envs)]))
    if env_id != CARTPOLE_ID:
        venv.seed(seed)  # the timed learn starts from the seeded initial states
    if normalize:
        venv = VecNormalize(venv, norm_obs=True, norm_reward=True)
    return venv


def time_learn(env_id: str, n_envs: int, steps: int, seed: int, normalize: bool,
               **overrides) -> dict:
    """Wall and CPU time of ``PPO.learn(steps)`` from an untrained policy (``overrides``: the
    scenario settings of a tether-gym id)."""
    c0 = time.perf_counter()
    venv = make_venv(env_id, n_envs, seed, normalize, **overrides)
    n_steps = n_steps_for(n_envs)
    model = PPO("MlpPolicy", venv, n_steps=n_steps, seed=seed, device="cpu", verbose=0)
    setup = time.perf_counter() - c0
    p0 = time.process_time()
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - p0
    env_steps = int(model.num_timesteps)
    venv.close()
    return {"env_id": env_id, "n_envs": n_envs, "n_steps": n_steps, "env_steps": env_steps,
            "wall_s": wall, "cpu_s": cpu, "cpu_share": cpu / wall, "setup_s": setup,
            "steps_per_s": env_steps / wall, "load_avg_1min_after": _load()[0]}


def warm_up_torch(seed: int) -> float:
    c0 = time.perf_counter()
    venv = make_vec_env(CARTPOLE_ID, n_envs=1, seed=seed)
    PPO("MlpPolicy", venv, n_steps=ROLLOUT, seed=seed, device="cpu").learn(ROLLOUT)
    venv.close()
    return time.perf_counter() - c0


# ----------------------------------------------------------------------------
# Report
# ----------------------------------------------------------------------------


def _load() -> tuple[float, float, float]:
    try:
        return os.getloadavg()
    except OSError:
        return (float("nan"),) * 3


def _cpu_model() -> str:
    name = platform.processor()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    name = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return name or platform.machine()


def _nproc() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def machine() -> str:
    return (f"{_cpu_model()} ({platform.machine()}), nproc {_nproc()}, os.cpu_count "
            f"{os.cpu_count()}, python {platform.python_version()}, torch {torch.__version__} "
            f"({torch.get_num_threads()} thread), stable-baselines3 {stable_baselines3.__version__}"
            f", gymnasium {gym.__version__}")


def ratio_rows(runs: list[dict]) -> list[dict]:
    """One row per tether-gym id and n_envs: its throughput against CartPole's."""
    rows = []
    for n_envs in dict.fromkeys(r["n_envs"] for r in runs):
        at_n = [r for r in runs if r["n_envs"] == n_envs]
        cart = [r for r in at_n if r["env_id"] == CARTPOLE_ID]
        ref = float(np.mean([r["steps_per_s"] for r in cart]))
        goal = GOALS.get(n_envs)
        for r in at_n:
            if r["env_id"] == CARTPOLE_ID:
                continue
            ratio = r["steps_per_s"] / ref
            rows.append({**r, "cartpole_steps_per_s": ref,
                         "cartpole_runs_steps_per_s": [c["steps_per_s"] for c in cart],
                         "ratio": ratio, "goal": goal,
                         "status": "-" if goal is None else ("PASS" if ratio >= goal else "MISS")})
    return rows


def _name(env_id: str) -> str:
    return env_id.removeprefix("TetherGym/")


def print_report(res: dict) -> None:
    runs = res["runs"]
    w0 = max(len("env id"), *(len(_name(r["env_id"])) for r in runs))
    print(f"\n{'env id':<{w0}}  {'n_envs':>6}  {'n_steps':>7}  {'env-steps':>9}  {'wall s':>7}"
          f"  {'CPU %':>5}  {'env-steps/s':>11}  {'load after':>10}")
    for r in runs:
        print(f"{_name(r['env_id']):<{w0}}  {r['n_envs']:>6d}  {r['n_steps']:>7d}"
              f"  {r['env_steps']:>9d}  {r['wall_s']:>7.1f}  {100 * r['cpu_share']:>5.0f}"
              f"  {r['steps_per_s']:>11,.0f}  {r['load_avg_1min_after']:>10.2f}")
    print("(runs in the order timed; CPU % = process CPU time / wall time of the learn call)")
    print("\nRatios (env-steps/s of the id / CartPole-v1's, mean of the CartPole runs before and "
          "after)")
    w1 = max(len(_name(r["env_id"])) for r in res["ratios"])
    for r in res["ratios"]:
        goal = "(no goal)" if r["goal"] is None else f"(goal >= {r['goal']:g}) {r['status']}"
        carts = " / ".join(f"{c:,.0f}" for c in r["cartpole_runs_steps_per_s"])
        print(f"ratio {_name(r['env_id']):<{w1}} / CartPole-v1, {r['n_envs']:>2d} envs: "
              f"{r['ratio']:>5.2f}x  {goal}  ({r['steps_per_s']:,.0f} vs {carts} env-steps/s)")


def markdown(res: dict) -> str:
    la0 = ", ".join(f"{v:.2f}" for v in res["load_avg_start"])
    la1 = ", ".join(f"{v:.2f}" for v in res["load_avg_end"])
    lines = [
        "# SB3 PPO training throughput: tether-gym ids / CartPole-v1",
        "",
        f"Machine: {res['machine']}.  Load averages (1, 5, 15 min): {la0} at the start, {la1} "
        f"at the end.  Settings: PPO MlpPolicy, SB3 defaults except n_steps = max(64, 2048 // "
        f"n_envs); >= {res['steps']} env-steps per run; "
        f"{'VecNormalize(obs, reward)' if res['normalize'] else 'no VecNormalize'}; "
        f"torch 1 thread; seed {res['seed']}; wall time {res['wall_s']:.0f} s.",
        "",
        "| env id | n_envs | n_steps | env-steps | wall s | CPU % | env-steps/s "
        "| CartPole-v1 env-steps/s | ratio | goal |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in res["ratios"]:
        carts = " / ".join(f"{c:,.0f}" for c in r["cartpole_runs_steps_per_s"])
        goal = "-" if r["goal"] is None else f">= {r['goal']:g} {r['status']}"
        lines.append(f"| {r['env_id']} | {r['n_envs']} | {r['n_steps']} | {r['env_steps']} "
                     f"| {r['wall_s']:.1f} | {100 * r['cpu_share']:.0f} "
                     f"| {r['steps_per_s']:,.0f} | {r['cartpole_steps_per_s']:,.0f} ({carts}) "
                     f"| {r['ratio']:.2f}x | {goal} |")
    lines += ["", "CartPole-v1: timed before and after the ids at each n_envs, the mean of the "
              "two (in brackets) is the reference.", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="4096 env-steps per run (two rollouts)")
    ap.add_argument("--ids", nargs="+", default=list(DEFAULT_IDS), metavar="ID",
                    help="tether-gym ids or shipped scenario names (default: the four v1 "
                         "tasks)")
    ap.add_argument("--n-envs", nargs="+", type=int, default=[16, 1], metavar="N",
                    help="numbers of envs, each timed in turn (default: 16 1)")
    ap.add_argument("--steps", type=int, default=None,
                    help="env-steps per learn call (default 100000, --quick 4096)")
    ap.add_argument("--seed", type=int, default=0, help="PPO and env seed (0)")
    ap.add_argument("--no-normalize", action="store_true",
                    help="no VecNormalize on either env")
    ap.add_argument("--out", metavar="PATH", help="also write the table as markdown to PATH")
    args = ap.parse_args(argv)
    steps = args.steps if args.steps is not None else (4096 if args.quick else 100_000)
    if steps < 1 or any(n < 1 for n in args.n_envs):
        ap.error("--steps and --n-envs must be >= 1")
    from tether_gym.registration import scenario_names

    # a registered id, or a shipped scenario without one (the v2 scenarios): SB3VecEnv takes both
    unknown = [i for i in args.ids if i not in gym.registry and i not in scenario_names()]
    if unknown:
        ap.error(f"unknown env id(s): {', '.join(unknown)} (allowed: registered ids or shipped "
                 f"scenario names)")
    normalize = not args.no_normalize

    torch.set_num_threads(1)
    wall0 = time.perf_counter()
    res = {"quick": args.quick, "steps": steps, "seed": args.seed, "normalize": normalize,
           "ids": list(args.ids), "n_envs": list(args.n_envs), "machine": machine(),
           "load_avg_start": _load()}
    print(f"tether-gym training-speed benchmark ({'quick' if args.quick else 'full'}): "
          f"{res['machine']}")
    print(f"load averages (1, 5, 15 min) at the start: "
          f"{', '.join(f'{v:.2f}' for v in res['load_avg_start'])}")
    print(f"PPO MlpPolicy, SB3 defaults, n_steps = max(64, 2048 // n_envs), >= {steps} env-steps "
          f"per run, {'VecNormalize(obs, reward)' if normalize else 'no VecNormalize'}, "
          f"n_envs {' '.join(map(str, args.n_envs))}")
    res["warmup_s"] = warm_up_torch(args.seed)
    runs = []
    for n_envs in args.n_envs:
        for env_id in [CARTPOLE_ID, *args.ids, CARTPOLE_ID]:
            r = time_learn(env_id, n_envs, steps, args.seed, normalize)
            print(f"  {_name(env_id)}, {n_envs} envs: {r['steps_per_s']:,.0f} env-steps/s "
                  f"({r['env_steps']} in {r['wall_s']:.1f} s, CPU {100 * r['cpu_share']:.0f} %, "
                  f"load {r['load_avg_1min_after']:.2f})", flush=True)
            runs.append(r)
    res["runs"] = runs
    res["ratios"] = ratio_rows(runs)
    res["load_avg_end"] = _load()
    res["wall_s"] = time.perf_counter() - wall0
    print_report(res)
    print(f"\nload averages (1, 5, 15 min): {', '.join(f'{v:.2f}' for v in res['load_avg_start'])}"
          f" at the start, {', '.join(f'{v:.2f}' for v in res['load_avg_end'])} at the end; "
          f"total wall time {res['wall_s']:.1f} s (torch warm-up {res['warmup_s']:.1f} s)")
    if args.out:
        atomic_write_text(args.out, markdown(res))
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
