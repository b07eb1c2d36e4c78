"""Env-steps per second sampled by RLlib PPO with 1 and 2 env runners, against SB3 PPO on the
same task, measured in one run (issue 15).  Needs the ``[ray]`` extra.

    python benchmarks/bench_rllib.py            # HaloStationkeeping, 16 formations per runner
    python benchmarks/bench_rllib.py --iterations 3 --json out.json

Each RLlib configuration trains ``--iterations`` PPO iterations of 16 x 512 = 8192 env steps
(the committed configs/train/rllib_ppo.yaml, the project's vector env in each runner); the rate
is the env steps sampled divided by RLlib's own sampling timer (``env_runner_sampling_timer``),
so the learner's update and Ray's start-up are not in it (start-up is printed apart).  SB3 PPO
(configs/train/ppo.yaml: 16 envs, n_steps 512) trains the same number of steps; its rate is
SB3's ``time/fps`` (sampling and updates together, as SB3 logs it), and its sampling alone is
timed too (``collect_rollouts``).  Prints the rates and their ratios; fails on nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import time


def bench_rllib(runners: int, iterations: int, scenario: str) -> dict:
    import ray

    from tether_gym.training import rllib as rl

    cfg = rl.resolve_config(scenario, None, [f"num_env_runners={runners}"], [])
    t0 = time.perf_counter()
    ray.init(num_cpus=runners + 1, include_dashboard=False, log_to_driver=False)
    try:
        algo = rl._ppo_config(cfg, rl.resolve_env_id(scenario), 0).build_algo()
        startup = time.perf_counter() - t0
        steps, sample_s = 0, 0.0
        for _ in range(iterations):
            result = algo.train()
            runners_res = result.get("env_runners", {})
            steps_now = int(runners_res.get("num_env_steps_sampled_lifetime", 0))
            timer = result.get("timers", {}).get("env_runner_sampling_timer")
            if timer is None:
                timer = runners_res.get("sample", float("nan"))
            sample_s += float(timer)
            steps = steps_now
        algo.stop()
    finally:
        ray.shutdown()
    return {"runners": runners, "startup_s": startup, "env_steps": steps,
            "sampling_s": sample_s, "steps_per_s": steps / sample_s if sample_s else None}


def bench_sb3(total: int, scenario: str) -> dict:
    import torch
    from stable_baselines3 import PPO

    from tether_gym.registration import resolve_env_id
    from tether_gym.training import (
        Args,
        make_env,
        resolve_train_config,
        sb3_kwargs,
        wrap_normalize,
    )

    torch.set_num_threads(1)
    env_id = resolve_env_id(scenario)
    cfg = resolve_train_config(Args(scenario=scenario), env_id)
    venv, _ = make_env(cfg, 0)
    venv = wrap_normalize(venv, cfg)
    model = PPO(cfg["policy"], venv, seed=0, verbose=0, **sb3_kwargs(cfg, n_actions=5))
    t0 = time.perf_counter()
    model.learn(total_timesteps=total)
    wall = time.perf_counter() - t0
    # sampling alone: one more rollout of n_envs x n_steps with the trained policy
    from stable_baselines3.common.callbacks import BaseCallback

    class _Nop(BaseCallback):
        def _on_step(self) -> bool:
            return True

    cb = _Nop()
    cb.init_callback(model)
    t1 = time.perf_counter()
    model.collect_rollouts(model.env, cb, model.rollout_buffer, model.n_steps)
    sampling = time.perf_counter() - t1
    n = model.n_steps * model.env.num_envs
    venv.close()
    return {"env_steps": model.num_timesteps, "wall_s": wall,
            "steps_per_s_learn": model.num_timesteps / wall, "sampling_steps_per_s": n / sampling}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="HaloStationkeeping")
    ap.add_argument("--iterations", type=int, default=2)
    ap.add_argument("--json", metavar="PATH")
    args = ap.parse_args(argv)
    load = os.getloadavg()[0]
    print(f"RLlib vs SB3 sampling on {args.scenario} ({os.cpu_count()} CPUs, load average "
          f"{load:.2f})")
    res = {"scenario": args.scenario, "load_avg_1min": load, "rllib": []}
    for runners in (1, 2):
        r = bench_rllib(runners, args.iterations, args.scenario)
        res["rllib"].append(r)
        print(f"  RLlib, {runners} env runner(s): {r['steps_per_s']:.0f} env-steps/s sampled "
              f"({r['env_steps']} steps in {r['sampling_s']:.1f} s; start-up "
              f"{r['startup_s']:.0f} s)", flush=True)
    s = bench_sb3(res["rllib"][0]["env_steps"], args.scenario)
    res["sb3"] = s
    print(f"  SB3 PPO: {s['sampling_steps_per_s']:.0f} env-steps/s sampled, "
          f"{s['steps_per_s_learn']:.0f} with its updates (time/fps)")
    for r in res["rllib"]:
        print(f"  ratio SB3 sampling / RLlib {r['runners']} runner(s): "
              f"{s['sampling_steps_per_s'] / r['steps_per_s']:.1f}x")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
