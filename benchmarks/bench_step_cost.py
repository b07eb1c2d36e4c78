"""Step cost of the v1 tasks under extreme actions, and the cost of the dense geometry tracking.

Run as::

    python benchmarks/bench_step_cost.py            # full: whole episodes, 16 per case
    python benchmarks/bench_step_cost.py --quick    # 2 episodes of 30 steps per case (seconds)
    python benchmarks/bench_step_cost.py --json out.json

(``python benchmarks/bench_envs.py --step-cost`` runs this too, in a fresh process.)

All times are CPU times (:func:`time.process_time`, one thread: every env here runs its kernel
on the calling thread), so a busy shared machine changes them less than wall times.  Nothing
fails on a time: the goals are printed as PASS / MISS and the exit code is 0 either way.

1. **Steps per CPU-second**, per task (``TetherGym/<Task>-v1`` of the four tasks, or
   ``--ids``) and per action case, over whole episodes:

   - ``zero``: every action component 0;
   - ``reel_out`` / ``reel_in``: +1 / -1 on every reel (saturated), thrust 0;
   - ``random``: uniform in [-1, 1] on every component (reels and thrust);
   - ``bang_bang``: each reel +1 or -1 at random each step, thrust 0.

   *Vector*: the native vector env ``TetherFormationVectorEnv(E, scenario=...,
   autoreset_mode=AutoresetMode.DISABLED, parallel=False)`` reset with seed 0 (sub-env i:
   seed i), stepped until every sub-env has ended; only live sub-env steps count (an ended
   sub-env is frozen, not stepped).  CPU time of the ``step`` calls only (actions are drawn
   outside it).  *Scalar*: ``gymnasium.make(id)`` (with its default wrappers), ``S``
   episodes (seeds 0, 1, ...); its mean steps per CPU-second and the CPU time of its worst
   single step.  Also printed: the mean episode length, the share of steps in which the
   tension governor flew the interval again (``info["governor_engaged"]``), and how the
   vector episodes ended.

   Goal: >= 200 steps per CPU-second in the worst case (the slowest case of every task, in
   whole-episode steps per CPU-second, vector and scalar); the worst single step is shown
   beside it as 1/t (5 ms = 200 steps/s; the paper's retrieval at 3000 n costs ~2.5 ms a step).

2. **Dense geometry tracking**: the CPU time of
   :func:`tether_gym.physics.integrate.dop853_interval` with a geometry array (the extremes
   of the out-of-plane angle, spacing and separation over every integrator step, as the env
   tracks them) over the same one without (``NO_GEOMETRY``), on the same chain of 1-day
   intervals, run by a small compiled driver (so no Python call overhead dilutes the ratio):

   - the exponential retrieval 500 -> 50 m through the physics core (:class:`ExponentialLaw`
     with HaloRetrieval's lambda = ln(50/500)/446.18 days, from its seed-0 initial state);
   - 360 days of 200 m station-keeping (:class:`ConstantLength`, HaloStationkeeping's seed-0
     initial state, 10 n).

   Both variants take the same integrator steps (the tracking only reads the states): the
   benchmark checks that their final states are bitwise equal.  Each chain is timed
   ``--repeats`` times per variant, alternately, best kept.  Goal: ratio <= 1.20.  (``--quick``
   runs the intervals from a Python loop instead, which needs no compilation, ~5 s, but adds a
   Python call to every interval.)

Only ``--json PATH`` writes to disk (atomically).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time

import gymnasium as gym
import numba
import numpy as np
from gymnasium.vector import AutoresetMode
from numba import njit

from tether_gym.envs import SCENARIOS  # importing tether_gym.envs registers the ids
from tether_gym.envs.config import load_scenario
from tether_gym.envs.core import FormationBatch
from tether_gym.envs.vector_env import TetherFormationVectorEnv
from tether_gym.io import atomic_write_json
from tether_gym.physics import eom, units
from tether_gym.physics.integrate import NO_GEOMETRY, dop853_interval
from tether_gym.physics.laws import ConstantLength, ExponentialLaw

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_envs import _load  # noqa: E402  (the 1-minute load average)

TASKS = ("TetherGym/HaloStationkeeping-v1", "TetherGym/HaloDeployment-v1",
         "TetherGym/HaloRetrieval-v1", "TetherGym/L2StaticReconfiguration-v1")
CASES = ("zero", "reel_out", "reel_in", "random", "bang_bang")


def _scenario(env_id: str) -> str:
    """The scenario of a registered id: a task's, or a v2 task's in progress."""
    from tether_gym.registration import PREVIEW_SCENARIOS

    if env_id in SCENARIOS:
        return SCENARIOS[env_id]
    if env_id in PREVIEW_SCENARIOS:
        return PREVIEW_SCENARIOS[env_id]
    raise ValueError(f"--ids: {env_id!r} is not a task id (allowed: "
                     f"{', '.join([*SCENARIOS, *PREVIEW_SCENARIOS])})")

GOAL_STEPS_PER_CPU_S = 200.0
GOAL_GEOMETRY_RATIO = 1.20
PAPER_RETRIEVAL_MS = 2.5

QUICK_MAX_STEPS = 30


# ----------------------------------------------------------------------------
# 1. step cost
# ----------------------------------------------------------------------------
def case_actions(case: str, rng: np.random.Generator, batch: int, n_reels: int) -> np.ndarray:
    """Actions (batch, n_reels + 3) of one step of ``case``."""
    a = np.zeros((batch, n_reels + 3), np.float32)
    if case == "reel_out":
        a[:, :n_reels] = 1.0
    elif case == "reel_in":
        a[:, :n_reels] = -1.0
    elif case == "random":
        a[:] = rng.uniform(-1.0, 1.0, a.shape)
    elif case == "bang_bang":
        a[:, :n_reels] = rng.choice(np.array([-1.0, 1.0], np.float32), (batch, n_reels))
    elif case != "zero":
        raise ValueError(f"unknown case {case!r}: allowed {', '.join(CASES)}")
    return a


def bench_vector_case(env_id: str, case: str, episodes: int, max_steps: int | None) -> dict:
    """Whole episodes of ``case`` on the native vector env (one thread), live steps only."""
    env = TetherFormationVectorEnv(episodes, scenario=_scenario(env_id),
                                   autoreset_mode=AutoresetMode.DISABLED, parallel=False,
                                   max_episode_steps=max_steps)
    n = env.n_tethers
    rng = np.random.default_rng(1)
    env.reset(seed=0)
    live = np.ones(episodes, dtype=bool)
    length = np.zeros(episodes, dtype=np.int64)
    reasons: dict[str, int] = {}
    steps = 0
    governed = 0
    cpu = 0.0
    step = env.step
    while live.any():
        actions = case_actions(case, rng, episodes, n)
        c0 = time.process_time()
        _, _, terminated, truncated, info = step(actions)
        cpu += time.process_time() - c0
        steps += int(live.sum())
        length += live
        governed += int(np.count_nonzero(info["governor_engaged"][live] > 0.5))
        for i in np.flatnonzero(live & terminated):
            r = str(info["termination_reason"][i])
            reasons[r] = reasons.get(r, 0) + 1
        live &= ~(terminated | truncated)
    env.close()
    truncated_n = episodes - sum(reasons.values())
    if truncated_n:
        reasons = {"horizon": truncated_n, **reasons}
    return {"episodes": episodes, "steps": steps, "cpu_s": cpu,
            "steps_per_cpu_s": steps / max(cpu, 1e-12),
            "mean_episode_steps": float(length.mean()), "governed_frac": governed / steps,
            "ended": reasons}


def bench_scalar_case(env_id: str, case: str, episodes: int, max_steps: int | None) -> dict:
    """``episodes`` episodes of ``case`` through ``gymnasium.make``: mean and worst step."""
    kwargs = {} if max_steps is None else {"max_episode_steps": max_steps}
    env = gym.make(env_id, **kwargs)
    n = env.unwrapped.n_tethers
    rng = np.random.default_rng(2)
    steps = 0
    cpu = 0.0
    worst = 0.0
    worst_at = (0, 0)
    step = env.step
    for ep in range(episodes):
        env.reset(seed=ep)
        k = 0
        while True:
            action = case_actions(case, rng, 1, n)[0]
            c0 = time.process_time()
            _, _, terminated, truncated, _ = step(action)
            dt = time.process_time() - c0
            cpu += dt
            steps += 1
            if dt > worst:
                worst, worst_at = dt, (ep, k)
            k += 1
            if terminated or truncated:
                break
    env.close()
    return {"episodes": episodes, "steps": steps, "cpu_s": cpu,
            "steps_per_cpu_s": steps / max(cpu, 1e-12), "worst_step_ms": worst * 1e3,
            "worst_step_at": list(worst_at)}


def warm_up() -> float:
    """Load (or compile) the kernels outside the timings; the wall time it took."""
    c0 = time.perf_counter()
    for env_id in TASKS:
        env = TetherFormationVectorEnv(1, scenario=_scenario(env_id),
                                       autoreset_mode=AutoresetMode.DISABLED, parallel=False)
        env.reset(seed=0)
        for _ in range(3):
            env.step(np.zeros((1, env.n_tethers + 3), np.float32))
        env.close()
        env = gym.make(env_id)
        env.reset(seed=0)
        env.step(np.zeros(env.action_space.shape, np.float32))
        env.close()
    return time.perf_counter() - c0


def step_cost(episodes: int, scalar_episodes: int, max_steps: int | None) -> list[dict]:
    rows = []
    for env_id in TASKS:
        for case in CASES:
            row = {"env_id": env_id, "case": case,
                   "vector": bench_vector_case(env_id, case, episodes, max_steps)}
            if scalar_episodes > 0:
                row["scalar"] = bench_scalar_case(env_id, case, scalar_episodes, max_steps)
            rows.append(row)
    return rows


# ----------------------------------------------------------------------------
# 2. dense geometry tracking
# ----------------------------------------------------------------------------
@njit
def _run_chain(y0, ta, tb, segs, mu, fp, fsub, model, rtol, atol, max_steps, geo, passes,
               record):
    """``passes`` times: y0 advanced over the intervals [ta[m], tb[m]] (segments segs[m]), the
    step estimate carried from one interval to the next as the env does; geometry tracked
    (``geo`` of N + 2) or not (``geo`` = ``NO_GEOMETRY``).  Returns the final state, the
    accepted steps of one pass and (``record``) the largest |u_z| over the chain (0 when not
    tracked or not recorded; the timed calls do not record)."""
    n_sub = mu.shape[0]
    y = y0.copy()
    tmin = np.empty(n_sub)
    tend = np.empty(n_sub)
    track = geo.shape[0] > 0
    steps = 0
    uz = 0.0
    for _ in range(passes):
        y[:] = y0
        h = -1.0
        steps = 0
        uz = 0.0
        for m in range(ta.shape[0]):
            h, ns, _, st = dop853_interval(y, ta[m], tb[m], segs[m], mu, fp, fsub, model, rtol,
                                           atol, h, max_steps, True, tmin, tend, geo)
            if st != 0:
                return y, -1, 0.0
            steps += ns
            if track and record:
                for i in range(n_sub):
                    uz = max(uz, geo[i])
    return y, steps, uz


def _initial(scenario: str):
    """(config, y0, mass ratios, l0, control interval) of a scenario's seed-0 initial state."""
    cfg = load_scenario(scenario)
    batch = FormationBatch(cfg, 1, parallel=False)
    batch.reset_member(0, np.random.default_rng(0))
    return cfg, batch.y[0].copy(), batch.state.mu[0].copy(), batch.l[0].copy(), batch.dt


def _chain_of(law, t_end: float, dt: float):
    """The control intervals of [0, t_end] (length dt), split at the law's switches."""
    ta, tb, segs = [], [], []
    k = 0
    while k * dt < t_end * (1.0 - 1e-12):
        for a, b, seg in law.pieces(k * dt, min((k + 1) * dt, t_end)):
            if b > a:
                ta.append(a)
                tb.append(b)
                segs.append(seg)
        k += 1
    return np.array(ta), np.array(tb), np.ascontiguousarray(np.array(segs))


def geometry_chains() -> list[dict]:
    """The two interval chains of part 2 (inputs of :func:`_run_chain`)."""
    chains = []
    cfg, y0, mu, l0, dt = _initial("halo_retrieval")
    (t0_days, _), (t1_days, l1_m) = cfg.task.length_schedule[:2]
    l1 = units.m_to_nd(np.asarray(l1_m, dtype=float))
    t1 = units.days_to_tau(t1_days - t0_days)
    lam = float(np.log(l1[0] / l0[0]) / t1)
    law = ExponentialLaw(l0, lam, l1)
    chains.append({"name": f"retrieval 500 -> 50 m (exponential, {t1_days:g} d)", "cfg": cfg,
                   "y0": y0, "mu": mu, "chain": _chain_of(law, t1, dt)})
    cfg, y0, mu, l0, dt = _initial("halo_stationkeeping")
    law = ConstantLength(l0)
    chains.append({"name": "station-keeping 200 m (constant, 360 d)", "cfg": cfg, "y0": y0,
                   "mu": mu, "chain": _chain_of(law, units.days_to_tau(360.0), dt)})
    return chains


def geometry_overhead(repeats: int, target_s: float, compiled: bool = True) -> list[dict]:
    """CPU-time ratio of dop853_interval with / without geometry tracking, per chain
    (``compiled``: the chains run by :func:`_run_chain`, which compiles in ~5 s; else by
    the same function run by the Python interpreter, ``_run_chain.py_func``)."""
    run = _run_chain if compiled else _run_chain.py_func
    rows = []
    for c in geometry_chains():
        cfg = c["cfg"]
        ta, tb, segs = c["chain"]
        n = c["mu"].size
        args = (c["y0"], ta, tb, segs, c["mu"], np.zeros(3), np.zeros((n, 3)),
                eom._equation_model(cfg.physics.equations), cfg.physics.rtol, cfg.physics.atol,
                int(cfg.physics.max_steps_per_interval))
        # compile (first chain only), then size the passes to ~target_s per timing
        y_g, steps, uz = run(*args, np.empty(n + 2), 1, True)
        c0 = time.process_time()
        y_n, steps_n, _ = run(*args, NO_GEOMETRY, 1, False)
        one = max(time.process_time() - c0, 1e-6)
        passes = max(1, int(math.ceil(target_s / one)))
        times = {True: [], False: []}
        for _ in range(repeats):
            for track in (False, True):
                geo = np.empty(n + 2) if track else NO_GEOMETRY
                c0 = time.process_time()
                run(*args, geo, passes, False)
                times[track].append((time.process_time() - c0) / passes)
        t_geo = min(times[True])
        t_none = min(times[False])
        rows.append({"chain": c["name"], "driver": "compiled" if compiled else "python",
                     "intervals": int(ta.size), "steps": int(steps),
                     "passes": passes, "repeats": repeats,
                     "cpu_ms_geometry": t_geo * 1e3, "cpu_ms_none": t_none * 1e3,
                     "us_per_step_geometry": t_geo / max(steps, 1) * 1e6,
                     "us_per_step_none": t_none / max(steps, 1) * 1e6,
                     "ratio": t_geo / t_none,
                     "same_steps": bool(steps == steps_n),
                     "same_final_state": bool(np.array_equal(y_g, y_n)),
                     "max_phi_deviation_deg": math.degrees(math.asin(min(1.0, uz)))})
    return rows


# ----------------------------------------------------------------------------
# Report
# ----------------------------------------------------------------------------
def _uptime() -> str:
    try:
        with open("/proc/loadavg", encoding="ascii") as fh:
            return "load averages (1, 5, 15 min) " + " ".join(fh.read().split()[:3])
    except OSError:
        return f"load average {_load():.2f}"


def summary(rows: list[dict]) -> dict:
    """Worst case per task and overall (steps per CPU-second), and the worst single step."""
    per_task = {}
    for env_id in TASKS:
        cands = []
        for r in rows:
            if r["env_id"] != env_id:
                continue
            cands.append((r["vector"]["steps_per_cpu_s"], "vector", r["case"]))
            if "scalar" in r:
                cands.append((r["scalar"]["steps_per_cpu_s"], "scalar", r["case"]))
        v, mode, case = min(cands)
        scalar = [(r["scalar"]["worst_step_ms"], r["case"]) for r in rows
                  if r["env_id"] == env_id and "scalar" in r]
        worst_step = max(scalar) if scalar else (float("nan"), "-")
        per_task[env_id] = {"steps_per_cpu_s": v, "mode": mode, "case": case,
                            "worst_step_ms": worst_step[0], "worst_step_case": worst_step[1],
                            "status": "PASS" if v >= GOAL_STEPS_PER_CPU_S else "MISS"}
    worst_env = min(per_task, key=lambda k: per_task[k]["steps_per_cpu_s"])
    return {"per_task": per_task, "worst_env_id": worst_env, **{
        f"worst_{k}": v for k, v in per_task[worst_env].items()}}


def print_report(res: dict) -> None:
    rows = res["step_cost"]
    has_scalar = "scalar" in rows[0]
    print("\n1. Step cost: whole episodes, steps per CPU-second (one thread)")
    hdr = (f"{'task':<26} {'case':<10} {'episodes':>8} {'mean len':>8} {'vector st/CPU-s':>15}"
           + (f" {'scalar st/CPU-s':>15} {'worst step ms':>13}" if has_scalar else "")
           + f" {'governed':>8}  ended")
    print(hdr)
    for r in rows:
        v = r["vector"]
        name = r["env_id"].removeprefix("TetherGym/")
        ended = ", ".join(f"{k} {n}" for k, n in v["ended"].items())
        line = (f"{name:<26} {r['case']:<10} {v['episodes']:>8d} {v['mean_episode_steps']:>8.1f}"
                f" {v['steps_per_cpu_s']:>15,.0f}")
        if has_scalar:
            s = r["scalar"]
            line += f" {s['steps_per_cpu_s']:>15,.0f} {s['worst_step_ms']:>13.3f}"
        line += f" {100 * v['governed_frac']:>7.1f}%  {ended}"
        print(line)
    print("(vector: TetherFormationVectorEnv, autoreset disabled, parallel=False, live sub-env "
          "steps only; scalar: gymnasium.make, CPU time of each step call; governed: share of "
          "vector steps the tension governor flew again)")
    sm = res["summary"]
    print("\nWorst case per task (the slowest case, vector or scalar)")
    for env_id, t in sm["per_task"].items():
        ws = (f"; worst single step {t['worst_step_ms']:.3f} ms ({t['worst_step_case']}) = "
              f"{1e3 / t['worst_step_ms']:,.0f} steps/CPU-s" if has_scalar else "")
        print(f"  {env_id.removeprefix('TetherGym/'):<26} {t['steps_per_cpu_s']:>9,.0f} steps/CPU-s"
              f" ({t['mode']}, {t['case']}; goal >= {GOAL_STEPS_PER_CPU_S:g}) {t['status']}{ws}")
    print(f"worst case across everything: {sm['worst_steps_per_cpu_s']:,.0f} steps/CPU-s "
          f"({sm['worst_env_id'].removeprefix('TetherGym/')}, {sm['worst_mode']}, "
          f"{sm['worst_case']}) (goal >= {GOAL_STEPS_PER_CPU_S:g} steps/CPU-s) "
          f"{sm['worst_status']}")
    if has_scalar:
        ws = max(t["worst_step_ms"] for t in sm["per_task"].values())
        print(f"worst single step across everything: {ws:.3f} ms = {1e3 / ws:,.0f} steps/CPU-s "
              f"({'within' if 1e3 / ws >= GOAL_STEPS_PER_CPU_S else 'over'} the 5 ms of "
              f"{GOAL_STEPS_PER_CPU_S:g} steps/s; the paper's retrieval at 3000 n: "
              f"~{PAPER_RETRIEVAL_MS:g} ms a step)")
    print("\n2. Dense geometry tracking: dop853_interval with a geometry array / NO_GEOMETRY")
    g = res["geometry"]
    w = max(len(r["chain"]) for r in g)
    print(f"{'chain':<{w}} {'intervals':>9} {'steps':>7} {'ms geometry':>11} {'ms none':>9}"
          f" {'us/step':>13}  same steps & state  ratio")
    for r in g:
        same = "yes" if r["same_steps"] and r["same_final_state"] else "NO"
        print(f"{r['chain']:<{w}} {r['intervals']:>9d} {r['steps']:>7d} "
              f"{r['cpu_ms_geometry']:>11.3f} {r['cpu_ms_none']:>9.3f} "
              f"{r['us_per_step_geometry']:>6.3f}/{r['us_per_step_none']:<6.3f}  {same:<18}  "
              f"{r['ratio']:.3f}")
    for r in g:
        status = "PASS" if r["ratio"] <= GOAL_GEOMETRY_RATIO else "MISS"
        print(f"ratio geometry / none, {r['chain']}: {r['ratio']:.3f}x "
              f"(goal <= {GOAL_GEOMETRY_RATIO:.2f}) {status}")
    driver = ("a compiled driver" if g[0]["driver"] == "compiled" else
              "a Python loop (--quick: each interval's Python call dilutes the ratio)")
    print(f"(CPU time per pass, best of {g[0]['repeats']} timings of >= "
          f"{min(r['passes'] for r in g)} passes each, alternating; intervals run by {driver})")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help=f"2 vector episodes and 1 scalar episode of {QUICK_MAX_STEPS} steps per "
                         "case, 1 short geometry timing (a few seconds)")
    ap.add_argument("--episodes", type=int, default=None,
                    help="vector sub-envs (episodes) per case (default 16, --quick 2)")
    ap.add_argument("--scalar-episodes", type=int, default=None,
                    help="scalar episodes per case for the worst step (default 2, --quick 1; "
                         "0: none)")
    ap.add_argument("--max-steps", type=int, default=None,
                    help=f"episode horizon in steps (default: each task's own; --quick "
                         f"{QUICK_MAX_STEPS})")
    ap.add_argument("--repeats", type=int, default=None,
                    help="geometry timings per variant, best kept (default 5, --quick 3)")
    ap.add_argument("--json", metavar="PATH", help="also write the numbers as JSON to PATH")
    ap.add_argument("--ids", nargs="+", metavar="ID", default=None,
                    help="the task ids to time (default: the four v1 tasks; the v2 tasks in "
                         "progress are TetherGymPreview/<Task>-v2)")
    args = ap.parse_args(argv)
    global TASKS
    if args.ids:
        for env_id in args.ids:
            _scenario(env_id)  # a clear error before any timing
        TASKS = tuple(args.ids)
    episodes = args.episodes if args.episodes is not None else (2 if args.quick else 16)
    scalar = (args.scalar_episodes if args.scalar_episodes is not None
              else (1 if args.quick else 2))
    max_steps = args.max_steps if args.max_steps is not None else (
        QUICK_MAX_STEPS if args.quick else None)
    repeats = args.repeats if args.repeats is not None else (3 if args.quick else 5)
    if episodes < 1 or scalar < 0 or repeats < 1 or (max_steps is not None and max_steps < 1):
        ap.error("--episodes, --repeats and --max-steps must be >= 1, --scalar-episodes >= 0")

    wall0 = time.perf_counter()
    print(f"tether-gym step-cost benchmark ({'quick' if args.quick else 'full'}): python "
          f"{platform.python_version()}, gymnasium {gym.__version__}, numpy {np.__version__}, "
          f"numba {numba.__version__}, {platform.machine()}, {os.cpu_count()} CPUs, "
          f"{_uptime()}")
    horizon = "each task's horizon" if max_steps is None else f"{max_steps} steps"
    print(f"cases {', '.join(CASES)}: {episodes} vector episodes and {scalar} scalar episodes "
          f"per case, {horizon}")
    res = {"quick": args.quick, "episodes": episodes, "scalar_episodes": scalar,
           "max_steps": max_steps, "cpus": os.cpu_count(), "load_avg_1min": _load(),
           "versions": {"python": platform.python_version(), "gymnasium": gym.__version__,
                        "numpy": np.__version__, "numba": numba.__version__}}
    res["warmup_s"] = warm_up()
    res["step_cost"] = step_cost(episodes, scalar, max_steps)
    res["summary"] = summary(res["step_cost"])
    res["geometry"] = geometry_overhead(repeats, 0.02 if args.quick else 0.3,
                                        compiled=not args.quick)
    res["load_avg_1min_after"] = _load()
    res["wall_s"] = time.perf_counter() - wall0
    print_report(res)
    print(f"\ntotal wall time {res['wall_s']:.1f} s (warm-up {res['warmup_s']:.1f} s), load "
          f"average {res['load_avg_1min']:.2f} before, {res['load_avg_1min_after']:.2f} after")
    if args.json:
        atomic_write_json(args.json, res)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
