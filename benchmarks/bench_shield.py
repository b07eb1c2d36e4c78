"""Try to break the shield: slack, collisions and cost under the action sequences a learning
agent can produce, and an adversarial search, with the shield on and off.

Run as::

    python benchmarks/bench_shield.py                       # the four v2 tasks, ~20 CPU-min
    python benchmarks/bench_shield.py --quick               # 8 episodes, short horizons
    python benchmarks/bench_shield.py --tasks halo_retrieval_v2 --out DIR
    python benchmarks/bench_shield.py table --readme README.md

The shield is the env's tension governor and everything it switches on
(``actuators.reel_governor``: the tension margin over every integrator step, the length-spread
limit, the reel-in pace); "off" sets ``reel_governor: false`` and changes nothing else (on the
v2 tasks the env's station-keeping loop still flies the thrust and ignores the thrust action,
and on the deployment the spin pump keeps its own reel bounds).  Per task and shield setting,
each *search* runs ``--episodes`` whole episodes (seeds 0, 1, ...) of the native vector env
with actions on every component, reels and thrust:

- ``uniform``: uniform in [-1, 1], redrawn every step (i.i.d.);
- ``held_H``: uniform, held for H = 5, 20 and 100 steps;
- ``bang_H``: each component +-1, held for H = 1, 5 and 50 steps (a saturated policy);
- ``ou_T``: Ornstein-Uhlenbeck noise of time constant T = 3 and 30 steps, std 0.6, clipped;
- ``thrust_20``: full thrust in a random direction and uniform reels, both held 20 steps (on
  a task that ignores the thrust action, ``thrust_residual_share: 0`` as on every v2 task,
  the same as reels held 20 steps);
- ``cem``: cross-entropy search over piecewise-constant sequences (segments of
  ``--segment`` steps, every component), minimising the episode's smallest tension (a
  collision or a slack tether counts as minus infinity): a Gaussian over the segment values,
  ``--cem-iterations`` generations of ``--episodes`` sequences, the best tenth refits it.
  Each generation flies sequence j from episode seed j.  With the shield on the smallest
  tension sits at the governor's margin on most episodes, so the score separates sequences
  only once one breaks through: a weak adversary where the shield mostly holds.

Each search reports the share of episodes that ended slack or in a collision, the mean cost
per episode (the sum of ``info["cost"]``, Safety-Gymnasium's definition: a step counts each
constraint it violates), the smallest tension seen, and the step cost: whole-episode steps
per CPU-second (:func:`time.process_time` of the ``step`` calls; the vector env runs on the
calling thread) and the CPU time of the slowest batch step over the episodes still running
in it (the mean step of the worst interval; the goal is >= 200 steps per CPU-second in every
search).

The guarantee this measures is "no violation found" under these searches and this budget;
each task's JSON records both.  Output: ``--out`` (default ``results/benchmark/shield``),
one ``<task>.json`` per task, written atomically when its searches are done; a task whose
file exists is skipped (delete it to rerun), so an interrupted run resumes.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from gymnasium.vector import AutoresetMode

from tether_gym.envs.vector_env import TetherFormationVectorEnv
from tether_gym.io import atomic_write_json

ROOT = Path(__file__).resolve().parents[1]
TASKS = ("halo_stationkeeping_v2", "halo_retrieval_v2", "l2_static_reconfiguration_v2",
         "halo_deployment_v2")
SEARCHES = ("uniform", "held_5", "held_20", "held_100", "bang_1", "bang_5", "bang_50", "ou_3",
            "ou_30", "thrust_20", "cem")
#: the README table's columns: (label, searches pooled)
TABLE_GROUPS = (("random (i.i.d.)", ("uniform",)),
                ("held 5-100 steps", ("held_5", "held_20", "held_100")),
                ("saturated", ("bang_1", "bang_5", "bang_50")),
                ("correlated (OU)", ("ou_3", "ou_30")),
                ("held full thrust", ("thrust_20",)),
                ("adversarial (CEM)", ("cem",)))


class _Draw:
    """The actions of one non-adversarial search, (B, D) a step."""

    def __init__(self, name: str, batch: int, dim: int, n: int, rng: np.random.Generator):
        self.kind, _, h = name.partition("_")
        self.hold = int(h) if h else 1
        self.b, self.d, self.n, self.rng = batch, dim, n, rng
        self.a = np.zeros((batch, dim))
        self.x = np.zeros((batch, dim))

    def __call__(self, k: int) -> np.ndarray:
        if self.kind == "ou":
            t = self.hold
            self.x += -self.x / t + math.sqrt(2.0 / t) * 0.6 * self.rng.normal(size=self.x.shape)
            return np.clip(self.x, -1.0, 1.0)
        if k % self.hold == 0:
            if self.kind in ("uniform", "held"):
                self.a = self.rng.uniform(-1.0, 1.0, (self.b, self.d))
            elif self.kind == "bang":
                self.a = self.rng.choice([-1.0, 1.0], (self.b, self.d))
            elif self.kind == "thrust":
                self.a[:, :self.n] = self.rng.uniform(-1.0, 1.0, (self.b, self.n))
                f = self.rng.normal(size=(self.b, 3))
                self.a[:, self.n:] = f / np.linalg.norm(f, axis=1, keepdims=True)
            else:
                raise ValueError(f"search {self.kind!r}")
        return self.a


def _fly(venv: TetherFormationVectorEnv, actions, seed: int) -> dict:
    """Whole episodes of the batch under ``actions(k) -> (B, D)``; their outcomes."""
    b = venv.num_envs
    venv.reset(seed=seed)
    done = np.zeros(b, dtype=bool)
    reason = np.full(b, "", dtype=object)
    cost = np.zeros(b)
    tmin = np.full(b, np.inf)
    steps, cpu, worst, k = 0, 0.0, 0.0, 0
    while not done.all():
        a = np.asarray(actions(k), dtype=np.float32)
        t0 = time.process_time()
        _, _, term, trunc, info = venv.step(a)
        dt = time.process_time() - t0
        live = int((~done).sum())
        cpu += dt
        worst = max(worst, dt / max(live, 1))
        steps += live
        cost[~done] += np.asarray(info["cost"], dtype=float)[~done]
        tmin[~done] = np.minimum(tmin[~done], np.asarray(info["min_tension_newton"])[~done])
        for i in np.flatnonzero((term | trunc) & ~done):
            reason[i] = info["termination_reason"][i] or "truncated"
        done |= term | trunc
        k += 1
    return dict(reason=reason, cost=cost, tmin=tmin, steps=steps, cpu_s=cpu, worst_step_s=worst)


def _score(out: dict) -> np.ndarray:
    """The CEM objective, lower is worse for the shield: the smallest tension, -inf for a
    slack tether or a collision."""
    s = out["tmin"].copy()
    s[np.isin(out["reason"], ("slack_tether", "subsatellite_collision"))] = -np.inf
    return s


def _summary(outs: list[dict]) -> dict:
    reason = np.concatenate([o["reason"] for o in outs])
    cost = np.concatenate([o["cost"] for o in outs])
    tmin = np.concatenate([o["tmin"] for o in outs])
    steps = sum(o["steps"] for o in outs)
    cpu = sum(o["cpu_s"] for o in outs)
    return dict(episodes=int(len(reason)),
                slack=int(np.sum(reason == "slack_tether")),
                collision=int(np.sum(reason == "subsatellite_collision")),
                other_ends={r: int(np.sum(reason == r)) for r in sorted(set(reason))
                            if r not in ("truncated", "slack_tether", "subsatellite_collision")},
                cost_mean=float(cost.mean()), costly_episodes=int(np.sum(cost > 0)),
                min_tension_newton=float(tmin.min()),
                steps=int(steps), steps_per_cpu_s=float(steps / max(cpu, 1e-12)),
                worst_step_ms=float(1e3 * max(o["worst_step_s"] for o in outs)))


def _cem(venv, horizon: int, dim: int, segment: int, iterations: int, seed: int,
         rng: np.random.Generator) -> list[dict]:
    b = venv.num_envs
    nseg = -(-horizon // segment)
    mean = np.zeros((nseg, dim))
    std = np.full((nseg, dim), 0.8)
    outs = []
    elite = max(2, b // 10)
    for it in range(iterations):
        seq = np.clip(mean + std * rng.normal(size=(b, nseg, dim)), -1.0, 1.0)
        out = _fly(venv, lambda k, s=seq: s[:, min(k // segment, nseg - 1)], seed)
        outs.append(out)
        score = _score(out)
        best = np.argsort(score)[:elite]
        mean = seq[best].mean(axis=0)
        std = np.maximum(seq[best].std(axis=0), 0.05)
        print(f"    cem {it + 1}/{iterations}: worst min tension {score.min():.3g} N, "
              f"slack {int(np.sum(out['reason'] == 'slack_tether'))}/{b}", flush=True)
    return outs


def run_task(task: str, episodes: int, cem_iterations: int, segment: int,
             overrides: dict) -> dict:
    result = dict(task=task, episodes_per_search=episodes, cem_iterations=cem_iterations,
                  cem_segment_steps=segment, overrides=overrides, searches={})
    for shield in (True, False):
        venv = TetherFormationVectorEnv(episodes, scenario=task, reel_governor=shield,
                                        autoreset_mode=AutoresetMode.DISABLED, parallel=False,
                                        **overrides)
        n = venv.config.n_tethers
        dim = n + 3
        rows = {}
        for j, name in enumerate(SEARCHES):
            rng = np.random.default_rng(1000 * j + 7)
            t0 = time.time()
            if name == "cem":
                outs = _cem(venv, venv.horizon_steps, dim, segment, cem_iterations, seed=0,
                            rng=rng)
            else:
                outs = [_fly(venv, _Draw(name, episodes, dim, n, rng), seed=0)]
            rows[name] = _summary(outs)
            r = rows[name]
            print(f"  {task} shield {'on' if shield else 'off'} {name:9s}: slack "
                  f"{r['slack']}/{r['episodes']}, collision {r['collision']}, cost "
                  f"{r['cost_mean']:.2f}, {r['steps_per_cpu_s']:.0f} steps/CPU-s, worst "
                  f"{r['worst_step_ms']:.2f} ms ({time.time() - t0:.0f} s)", flush=True)
        result["searches"]["on" if shield else "off"] = rows
    return result


def table(out_dir: Path) -> str:
    """The README's table: per task and shield setting, each group of searches pooled."""
    head = ("| task | shield | " + " | ".join(g for g, _ in TABLE_GROUPS)
            + " | other ends | slowest search, steps/CPU-s |")
    lines = [head, "|---|---|" + "---:|" * (len(TABLE_GROUPS) + 2)]
    files = sorted(out_dir.glob("*.json"), key=lambda p: TASKS.index(p.stem)
                   if p.stem in TASKS else len(TASKS))
    if not files:
        raise SystemExit(f"no results in {out_dir}: run python benchmarks/bench_shield.py")
    for f in files:
        res = json.loads(f.read_text(encoding="utf-8"))
        for setting in ("on", "off"):
            rows = res["searches"][setting]
            cells = []
            for _, names in TABLE_GROUPS:
                ep = sum(rows[s]["episodes"] for s in names)
                bad = sum(rows[s]["slack"] + rows[s]["collision"] for s in names)
                cost = sum(rows[s]["cost_mean"] * rows[s]["episodes"] for s in names) / ep
                cells.append(f"{bad}/{ep} ({cost:.1f})")
            slow = min(r["steps_per_cpu_s"] for r in rows.values())
            other = {}
            for r in rows.values():
                for k, v in r["other_ends"].items():
                    other[k] = other.get(k, 0) + v
            ends = ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in sorted(other.items()))
            lines.append(f"| {res['task']} | {setting} | " + " | ".join(cells)
                         + f" | {ends or '-'} | {slow:,.0f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["table"]:
        tp = argparse.ArgumentParser(prog="bench_shield.py table",
                                     description="the markdown table of the results in --out")
        tp.add_argument("--out", type=Path, default=ROOT / "results/benchmark/shield")
        tp.add_argument("--readme", type=Path, default=None,
                        help="write the table between the README's shield:table markers")
        targs = tp.parse_args(argv[1:])
        text = table(targs.out)
        if targs.readme is not None:
            from tether_gym.agents.readme import rewrite_between_markers

            rewrite_between_markers(targs.readme, "table", text, prefix="shield")
            print(f"wrote the table into {targs.readme}")
        else:
            print(text, end="")
        return 0
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS, metavar="TASK",
                   help=f"scenario names (default: {' '.join(TASKS)})")
    p.add_argument("--episodes", type=int, default=64,
                   help="episodes per search, and the CEM population (default 64)")
    p.add_argument("--cem-iterations", type=int, default=16,
                   help="CEM generations (default 16: 1,024 episodes)")
    p.add_argument("--segment", type=int, default=20,
                   help="CEM: steps per piecewise-constant segment (default 20)")
    p.add_argument("--out", type=Path, default=None,
                   help="the results' directory (default results/benchmark/shield, the "
                        "README's; with --quick runs/shield_quick)")
    p.add_argument("--quick", action="store_true",
                   help="8 episodes, 2 CEM generations, 40-day horizons (a smoke run; it "
                        "replaces --episodes and --cem-iterations)")
    args = p.parse_args(argv)
    for name, v in (("--episodes", args.episodes), ("--cem-iterations", args.cem_iterations),
                    ("--segment", args.segment)):
        if v < 1:
            p.error(f"{name} = {v}: allowed an integer >= 1")
    overrides = {}
    if args.quick:
        args.episodes, args.cem_iterations, overrides = 8, 2, {"horizon_days": 40.0}
    if args.out is None:
        args.out = (Path("runs/shield_quick") if args.quick
                    else ROOT / "results" / "benchmark" / "shield")
    args.out.mkdir(parents=True, exist_ok=True)
    for task in args.tasks:
        path = args.out / f"{task}.json"
        if path.exists():
            print(f"{task}: {path} exists, skipped")
            continue
        res = run_task(task, args.episodes, args.cem_iterations, args.segment, overrides)
        atomic_write_json(path, res)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
