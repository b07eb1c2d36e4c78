"""The goal-conditioned task's numbers: its goal distribution, and its panel.

Run as::

    python benchmarks/bench_goal.py distribution --out results/benchmark/goal/distribution.json
    python benchmarks/bench_goal.py panel --out results/benchmark/goal/panel.json \\
        [--agent NAME=path/to/model.zip ...] [--readme README.md]

``distribution`` draws 3000 goals (seed 0; start spins from the scenario's randomisation)
and writes their statistics: the mean length factor's quantiles, the shares of payouts and
retrievals beyond 2x and 3x, the kinds, the lengths' range, the goal spin against what
reeling alone leaves, and the budgets.  ``panel`` evaluates the classical controller, the
paper's exponential law, action 0, uniform random actions and any given agents on the 100
held-out goals (seeds 10000-10099) of ``TetherGymPreview/HaloReconfiguration-v1``, success
overall and by kind of goal, and on the paper's own maneuvers as out-of-distribution goals
(500 m -> 50 m and 50 m -> 500 m from 30 n, 10x: outside the drawn goals' 4x); with
``--readme`` it rewrites the README's table between its goal-panel markers.  Written
atomically; nothing passes or fails.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from tether_gym.agents.policies import make_policy
from tether_gym.agents.readme import rewrite_between_markers
from tether_gym.agents.runner import evaluate
from tether_gym.envs import core, load_scenario
from tether_gym.envs import goal as goal_mod
from tether_gym.envs.formation_env import TetherFormationEnv
from tether_gym.io import atomic_write_json

SCENARIO = "halo_reconfiguration"
ENV_ID = "TetherGymPreview/HaloReconfiguration-v1"
SEED, EPISODES = 10_000, 100
BASELINES = ("classical", "exponential", "zero", "random")
#: the paper's maneuvers (Sec. IV.C): start and goal lengths [m], the start spin [n], the goal
#: spin [n] and the budget [days] (the retrieval: the spin reeling leaves, 31 x 10^2 - 1;
#: the deployment: the v2 task's 1 n at the end of its 460 days, within +-15 %)
OOD_GOALS = {
    "paper retrieval 500 m -> 50 m": dict(start_lengths_m=[500.0, 500.0],
                                          goal_lengths_m=[50.0, 50.0],
                                          goal_spin_nmean=31.0 * 100.0 - 1.0,
                                          spin_range_nmean=30.0),
    "paper deployment 50 m -> 500 m": dict(start_lengths_m=[50.0, 50.0],
                                           goal_lengths_m=[500.0, 500.0],
                                           goal_spin_nmean=1.0, spin_range_nmean=30.0,
                                           goal_budget_days=460.0),
}


def distribution(n: int = 3000, seed: int = 0) -> dict:
    cfg = load_scenario(SCENARIO)
    gf = core._mean_g_factor(core.env_params(cfg).reference)
    rng = np.random.default_rng(seed)
    lo, hi = cfg.randomization.spin_range_nmean
    f, lengths, rel, budgets, kinds, spins = [], [], [], [], [], []
    for _ in range(n):
        s0 = rng.uniform(lo, hi)
        g = goal_mod.draw(rng, cfg, s0, gf)
        f.append(float(np.mean(g.lengths_m) / np.mean(g.start_m)))
        lengths += [*g.start_m, *g.lengths_m]
        natural = (s0 + 1.0) * np.mean(g.start_m ** 2) / np.mean(g.lengths_m ** 2)
        rel.append((g.spin_nmean + 1.0) / natural)
        budgets.append(g.budget_days)
        kinds.append(g.kind)
        spins.append(g.spin_nmean)
    f, rel, budgets = np.array(f), np.array(rel), np.array(budgets)
    q = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)
    tol = np.log1p(cfg.goal.goal_spin_tolerance)
    return {
        "goals": n, "seed": seed, "g_factor": gf,
        "quantiles": list(q),
        "mean_length_factor": np.quantile(f, q).tolist(),
        "share_payout_over_2x": float(np.mean(f > 2.0)),
        "share_payout_over_3x": float(np.mean(f > 3.0)),
        "share_retrieval_over_2x": float(np.mean(f < 0.5)),
        "share_retrieval_over_3x": float(np.mean(f < 1.0 / 3.0)),
        "kinds": {k: kinds.count(k) / n for k in goal_mod.GOAL_KINDS},
        "length_range_m": [float(min(lengths)), float(max(lengths))],
        "goal_spin_nmean": np.quantile(spins, q).tolist(),
        "spin_over_natural": np.quantile(rel, q).tolist(),
        "share_spin_change_beyond_tolerance": float(np.mean(np.abs(np.log(rel)) > tol)),
        "budget_days": np.quantile(budgets, q).tolist(),
    }


def _ood(policy, cfg) -> dict:
    env = TetherFormationEnv(SCENARIO, horizon_days=1000.0)
    out = {}
    for name, opts in OOD_GOALS.items():
        obs, info = env.reset(seed=SEED, options=opts)
        while True:
            action, _ = policy.predict(obs, deterministic=True)
            obs, _, term, trunc, info = env.step(action)
            if term or trunc:
                break
        out[name] = {"success": bool(info["is_success"]),
                     "failures": info["success_failures"],
                     "final_lengths_m": [float(x) for x in obs["achieved_goal"][:2]],
                     "final_spin_nmean": float(obs["achieved_goal"][2]),
                     "goal_spin_nmean": float(obs["desired_goal"][2]),
                     "budget_days": float(info["goal_budget_days"])}
    return out


def panel(agents: dict[str, str]) -> dict:
    cfg = load_scenario(SCENARIO)
    policies = {name: make_policy(name, cfg) for name in BASELINES}
    for name, path in agents.items():
        policies[name] = make_policy(path, cfg)
    result = evaluate(policies, SCENARIO, n_episodes=EPISODES, seed=SEED)
    rows = {}
    for name, ev in result.policies.items():
        rows[name] = {"success_rate": ev.success_rate,
                      "by_kind": {k: list(v) for k, v in ev.success_by_kind().items()},
                      "ood": _ood(policies[name], cfg),
                      "path": agents.get(name, "")}
    return {"env_id": ENV_ID, "seed": SEED, "episodes": EPISODES, "policies": rows,
            "markdown": panel_markdown(rows)}


def panel_markdown(rows: dict) -> str:
    kinds = goal_mod.GOAL_KINDS
    counts = {k: max(r["by_kind"].get(k, [0, 0])[1] for r in rows.values()) for k in kinds}
    ood = list(OOD_GOALS)
    head = ("| policy | held-out goals | " + " | ".join(f"{k} ({counts[k]})" for k in kinds)
            + " | " + " | ".join(ood) + " |")
    lines = [head, "|" + "---|" * (2 + len(kinds) + len(ood))]
    for name, r in rows.items():
        cells = [f"{100 * r['success_rate']:.0f} %"]
        for k in kinds:
            s, m = r["by_kind"].get(k, [0, 0])
            cells.append(f"{100 * s / m:.0f} %" if m else "–")
        for o in ood:
            x = r["ood"][o]
            cells.append("yes" if x["success"] else f"no ({x['failures']})")
        label = f"`{name}`" + (" (shipped)" if r.get("path") else "")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("distribution", help="statistics of the goal distribution")
    d.add_argument("--out", type=Path, required=True)
    d.add_argument("--goals", type=int, default=3000)
    p = sub.add_parser("panel", help="the policies on 100 held-out goals and the paper's")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--agent", action="append", default=[], metavar="NAME=PATH",
                   help="an SB3 model to add (repeatable)")
    p.add_argument("--readme", type=Path, help="rewrite this README's goal-panel table")
    args = ap.parse_args(argv)
    if args.cmd == "distribution":
        res = distribution(args.goals)
    else:
        agents = {}
        for item in args.agent:
            name, sep, path = item.partition("=")
            if not sep or not Path(path).is_file():
                print(f"bench_goal: error: --agent {item!r}: expected NAME=PATH of an existing "
                      ".zip", file=sys.stderr)
                return 2
            agents[name] = path
        res = panel(agents)
        if args.readme:
            rewrite_between_markers(args.readme, "goal-panel", res["markdown"], "goal")
        print(res["markdown"])
    atomic_write_json(args.out, res)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
