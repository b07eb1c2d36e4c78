"""Environment throughput of tether-gym: single envs, the native vector env, CartPole.

Run as::

    python benchmarks/bench_envs.py            # full: 3000 steps per timing
    python benchmarks/bench_envs.py --quick    # 300 steps per timing (a few seconds)
    python benchmarks/bench_envs.py --json out.json
    python benchmarks/bench_envs.py --step-cost     # then benchmarks/bench_step_cost.py

Everything is measured in one run and printed as one table of steps per second with
ratios; nothing here fails on a time (the goals are printed as PASS / MISS, the exit code
is 0 either way: the machine is shared and timings are noisy).

1. Each registered scenario (the keys of :data:`tether_gym.envs.SCENARIOS`) as a single
   env through ``gymnasium.make(id)`` (with its default wrappers), stepped with zero
   actions ``np.zeros(env.action_space.shape, np.float32)`` and reset when terminated or
   truncated (resets are inside the timing).
2. The native vector env ``gymnasium.make_vec("TetherGym/HaloStationkeeping-v1",
   num_envs=B, vectorization_mode="vector_entry_point")`` at B = 1, 16, 256, zero
   actions of shape (B, 5), autoreset by the env itself (next-step mode); one call counts
   B env-steps.  For B >= 64 the kernel runs numba threads over the formations; B = 256 is
   also timed with ``parallel=False`` for comparison.  Then the Stable-Baselines3 adapter
   :class:`tether_gym.envs.sb3.SB3VecEnv` at B = 256 (``seed()``, ``reset()``,
   ``step(np.zeros((256, 5)))``, same-step autoreset).
3. gymnasium's ``CartPole-v1`` through ``gymnasium.make``, same method, same run (its
   action space is discrete: the zero action is ``0``, push left, so its episodes end after
   ~10 steps and resets weigh more in its timing).

Method: every env is created and stepped first outside the timings (warm-up: numba loads
or compiles its kernels on the first make/step of a process, ~10 s on a cache miss;
the warm-up wall time is reported).  Then the same env is timed ``--repeats`` times
(default 3) with :func:`time.perf_counter` over a fixed number of calls and the best
repeat is kept: ``--steps`` calls (default 3000, ``--quick`` 300) for a single env, and
``max(ceil(steps / B), --vec-calls)`` calls (default 300, ``--quick`` 30) for a vector env.
A single env and a vector env of B = 1 thus do the same number of env-steps.

Ratios (goals): HaloStationkeeping single / CartPole (>= 0.25), vector B = 256
env-steps/s / single HaloStationkeeping steps/s (>= 5), vector B = 16 / single (no goal).

4. With ``--step-cost``: then ``benchmarks/bench_step_cost.py`` (``--quick`` passed on) in a
   fresh process (no numba worker threads left from the threaded timings in its CPU times):
   steps per CPU-second of every task under zero, saturated, random and bang-bang actions
   over whole episodes, the worst single step, and the CPU-time ratio of the integrator with
   the env's dense geometry tracking to the integrator without it.  Its report follows this
   one, and with ``--json`` its numbers are under the key ``"step_cost"``.

Only ``--json PATH`` writes to disk (atomically: a temporary file in the same directory,
then :func:`os.replace`).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time

import gymnasium as gym
import numba
import numpy as np

from tether_gym.envs import SCENARIOS  # importing tether_gym.envs registers the ids
from tether_gym.io import atomic_write_json

VEC_ID = "TetherGym/HaloStationkeeping-v1"
CARTPOLE_ID = "CartPole-v1"
VEC_SIZES = (1, 16, 256)
SB3_B = 256

GOAL_SINGLE_VS_CARTPOLE = 0.25
GOAL_VEC256_VS_SINGLE = 5.0

WARMUP_STEPS = 50
WARMUP_VEC_CALLS = 5

HEADER = "env / mode"


# ----------------------------------------------------------------------------
# Timing
# ----------------------------------------------------------------------------


def _best(times: list[float], env_steps: int) -> dict:
    best = min(times)
    return {
        "env_steps_per_repeat": env_steps,
        "repeat_s": times,
        "best_s": best,
        "steps_per_s": env_steps / best,
        "steps_per_s_median": env_steps / float(np.median(times)),
        "us_per_step": best / env_steps * 1e6,
    }


def bench_single(env_id: str, steps: int, repeats: int) -> dict:
    """steps/s of ``gymnasium.make(env_id)`` under zero actions, best of ``repeats``."""
    c0 = time.perf_counter()
    env = gym.make(env_id)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, np.float32)
    if not env.action_space.contains(action):  # discrete spaces (CartPole): action 0
        action = np.zeros(env.action_space.shape, np.int64)[()]
    for _ in range(WARMUP_STEPS):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    env.reset(seed=1)
    warmup = time.perf_counter() - c0
    times = []
    resets = 0
    step = env.step
    reset = env.reset
    for _ in range(repeats):
        n_reset = 0
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, _ = step(action)
            if terminated or truncated:
                reset()
                n_reset += 1
        times.append(time.perf_counter() - t0)
        resets += n_reset
    env.close()
    out = _best(times, steps)
    out.update(kind="single", env_id=env_id, num_envs=1, calls_per_repeat=steps,
               warmup_s=warmup, episodes_ended=resets)
    return out


def bench_vector(num_envs: int, calls: int, repeats: int, parallel: bool | None = None) -> dict:
    """env-steps/s of the native vector env (``B`` env-steps per call), best of ``repeats``."""
    kwargs = {} if parallel is None else {"parallel": parallel}
    c0 = time.perf_counter()
    env = gym.make_vec(VEC_ID, num_envs=num_envs, vectorization_mode="vector_entry_point",
                       **kwargs)
    env.reset(seed=0)
    actions = np.zeros((num_envs, *env.single_action_space.shape), np.float32)
    for _ in range(WARMUP_VEC_CALLS):
        env.step(actions)
    env.reset(seed=1)
    warmup = time.perf_counter() - c0
    threaded = bool(env.unwrapped._batch.parallel)
    times = []
    ended = 0
    step = env.step
    for _ in range(repeats):
        n_end = 0
        t0 = time.perf_counter()
        for _ in range(calls):
            _, _, terminated, truncated, _ = step(actions)
            n_end += int(np.count_nonzero(terminated | truncated))
        times.append(time.perf_counter() - t0)
        ended += n_end
    env.close()
    out = _best(times, calls * num_envs)
    out.update(kind="vector", env_id=VEC_ID, num_envs=num_envs, calls_per_repeat=calls,
               warmup_s=warmup, episodes_ended=ended, threaded=threaded)
    return out


def bench_sb3(num_envs: int, calls: int, repeats: int) -> dict:
    """env-steps/s of the SB3 adapter over the native vector env, best of ``repeats``."""
    from tether_gym.envs.sb3 import SB3VecEnv

    c0 = time.perf_counter()
    env = SB3VecEnv(VEC_ID, num_envs)
    env.seed(0)
    env.reset()
    actions = np.zeros((num_envs, *env.action_space.shape))
    for _ in range(WARMUP_VEC_CALLS):
        env.step(actions)
    env.seed(1)
    env.reset()
    warmup = time.perf_counter() - c0
    threaded = bool(env.venv._batch.parallel)
    times = []
    ended = 0
    step = env.step
    for _ in range(repeats):
        n_end = 0
        t0 = time.perf_counter()
        for _ in range(calls):
            _, _, dones, _ = step(actions)
            n_end += int(np.count_nonzero(dones))
        times.append(time.perf_counter() - t0)
        ended += n_end
    env.close()
    out = _best(times, calls * num_envs)
    out.update(kind="sb3", env_id=VEC_ID, num_envs=num_envs, calls_per_repeat=calls,
               warmup_s=warmup, episodes_ended=ended, threaded=threaded)
    return out


# ----------------------------------------------------------------------------
# Report
# ----------------------------------------------------------------------------


def _load() -> float:
    """1-minute load average (a busy machine inflates the threaded timings)."""
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")


def _label(row: dict) -> str:
    name = row["env_id"].removeprefix("TetherGym/")
    if row["kind"] == "single":
        return f"{name} single (gym.make)"
    if row["kind"] == "vector":
        mode = "" if row.get("parallel_arg") is None else ", parallel=False"
        return f"{name} vector B={row['num_envs']}{mode}"
    return f"{name} SB3VecEnv B={row['num_envs']}"


def ratios(res: dict) -> list[dict]:
    single = res["single"]["TetherGym/HaloStationkeeping-v1"]["steps_per_s"]
    cart = res["cartpole"]["steps_per_s"]
    vec = {r["num_envs"]: r["steps_per_s"] for r in res["vector"] if r.get("parallel_arg") is None}
    rows = [
        ("HaloStationkeeping single / CartPole-v1", single / cart, GOAL_SINGLE_VS_CARTPOLE),
        ("vector B=256 / HaloStationkeeping single", vec[256] / single, GOAL_VEC256_VS_SINGLE),
        ("vector B=16 / HaloStationkeeping single", vec[16] / single, None),
    ]
    serial = [r for r in res["vector"] if r.get("parallel_arg") is False]
    if serial:
        rows.append(("vector B=256 serial / HaloStationkeeping single",
                     serial[0]["steps_per_s"] / single, None))
    rows.append((f"SB3VecEnv B={SB3_B} / HaloStationkeeping single",
                 res["sb3"]["steps_per_s"] / single, None))
    out = []
    for name, value, goal in rows:
        status = "-" if goal is None else ("PASS" if value >= goal else "MISS")
        out.append({"ratio": name, "value": value, "goal": goal, "status": status})
    return out


def print_report(res: dict) -> None:
    rows = [*res["single"].values(), res["cartpole"], *res["vector"], res["sb3"]]
    labels = [_label(r) if r is not res["cartpole"] else "CartPole-v1 single (gym.make)"
              for r in rows]
    w0 = max(len(HEADER), *map(len, labels))
    print(f"\n{HEADER:<{w0}}  {'thr':>3}  {'calls':>6}  {'env-steps/s':>12}  {'median/s':>10}"
          f"  {'us/env-step':>11}  {'episodes':>8}  {'warm-up s':>9}")
    for label, r in zip(labels, rows, strict=True):
        thr = "yes" if r.get("threaded") else "no"
        print(f"{label:<{w0}}  {thr:>3}  {r['calls_per_repeat']:>6d}  {r['steps_per_s']:>12,.0f}"
              f"  {r['steps_per_s_median']:>10,.0f}  {r['us_per_step']:>11.2f}"
              f"  {r['episodes_ended']:>8d}  {r['warmup_s']:>9.2f}")
    print(f"(best of {res['repeats']} repeats; thr = numba threads over formations; episodes = "
          "episodes ended during the timed repeats, resets included in the timing)")
    print("\nRatios")
    w1 = max(len(r["ratio"]) for r in res["ratios"])
    for r in res["ratios"]:
        goal = "(no goal)" if r["goal"] is None else f"(goal >= {r['goal']:g}) {r['status']}"
        print(f"ratio {r['ratio']:<{w1}}  {r['value']:>8.2f}x  {goal}")
    vec = {r["num_envs"]: r for r in res["vector"] if r.get("parallel_arg") is None}
    serial = [r for r in res["vector"] if r.get("parallel_arg") is False]
    if serial and vec[256]["steps_per_s"] < serial[0]["steps_per_s"]:
        print(f"note: threaded B=256 slower than serial B=256 ({numba.get_num_threads()} "
              f"numba threads, load average {res['load_avg_1min_after']:.2f}): probably another "
              "process holding a CPU, each parallel region then waits for its descheduled "
              "worker thread; rerun for a steadier number")


def run_step_cost(quick: bool, want_json: bool) -> dict | None:
    """benchmarks/bench_step_cost.py in a fresh process (its report goes to our stdout); its
    JSON numbers when ``want_json`` (through a temporary directory, removed after)."""
    cmd = [sys.executable, os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                        "bench_step_cost.py")]
    if quick:
        cmd.append("--quick")
    print()
    sys.stdout.flush()
    if not want_json:
        subprocess.run(cmd, check=True)
        return None
    with tempfile.TemporaryDirectory(prefix="bench_step_cost.") as tmp:
        path = os.path.join(tmp, "step_cost.json")
        subprocess.run([*cmd, "--json", path], check=True)
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="300 steps per single-env timing and >= 30 calls per vector timing")
    ap.add_argument("--steps", type=int, default=None,
                    help="calls per single-env timing (default 3000, --quick 300)")
    ap.add_argument("--vec-calls", type=int, default=None,
                    help="minimum calls per vector timing (default 300, --quick 30)")
    ap.add_argument("--repeats", type=int, default=3, help="timed repeats, best kept (3)")
    ap.add_argument("--json", metavar="PATH", help="also write the numbers as JSON to PATH")
    ap.add_argument("--step-cost", action="store_true",
                    help="then run benchmarks/bench_step_cost.py (step cost under extreme "
                         "actions, dense-geometry overhead) in a fresh process")
    args = ap.parse_args(argv)
    steps = args.steps if args.steps is not None else (300 if args.quick else 3000)
    vec_calls = args.vec_calls if args.vec_calls is not None else (30 if args.quick else 300)
    if steps < 1 or vec_calls < 1 or args.repeats < 1:
        ap.error("--steps, --vec-calls and --repeats must be >= 1")

    wall0 = time.perf_counter()
    print(f"tether-gym env benchmark ({'quick' if args.quick else 'full'}): "
          f"python {platform.python_version()}, gymnasium {gym.__version__}, numpy "
          f"{np.__version__}, numba {numba.__version__}, {platform.machine()}, "
          f"{os.cpu_count()} CPUs, {numba.get_num_threads()} numba threads, load average "
          f"{_load():.2f}")
    print(f"timing: {steps} steps per single env, max(ceil({steps} / B), {vec_calls}) calls per "
          f"vector env, best of {args.repeats}, zero actions")
    res = {"quick": args.quick, "steps": steps, "vec_min_calls": vec_calls,
           "repeats": args.repeats, "cpus": os.cpu_count(),
           "numba_threads": numba.get_num_threads(), "load_avg_1min": _load(),
           "versions": {"python": platform.python_version(), "gymnasium": gym.__version__,
                        "numpy": np.__version__, "numba": numba.__version__}}

    res["single"] = {env_id: bench_single(env_id, steps, args.repeats) for env_id in SCENARIOS}
    res["cartpole"] = bench_single(CARTPOLE_ID, steps, args.repeats)
    res["vector"] = []
    for b in VEC_SIZES:
        row = bench_vector(b, max(math.ceil(steps / b), vec_calls), args.repeats)
        row["parallel_arg"] = None
        res["vector"].append(row)
    row = bench_vector(256, max(math.ceil(steps / 256), vec_calls), args.repeats, parallel=False)
    row["parallel_arg"] = False
    res["vector"].append(row)
    res["sb3"] = bench_sb3(SB3_B, max(math.ceil(steps / SB3_B), vec_calls), args.repeats)
    res["load_avg_1min_after"] = _load()
    res["ratios"] = ratios(res)
    res["wall_s"] = time.perf_counter() - wall0

    print_report(res)
    print(f"\ntotal wall time {res['wall_s']:.1f} s, load average {res['load_avg_1min']:.2f} "
          f"before, {res['load_avg_1min_after']:.2f} after")
    if args.step_cost:
        res["step_cost"] = run_step_cost(args.quick, args.json is not None)
    else:
        print("(step cost under extreme actions and the dense-geometry overhead: "
              "--step-cost, or python benchmarks/bench_step_cost.py)")
    if args.json:
        atomic_write_json(args.json, res)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
