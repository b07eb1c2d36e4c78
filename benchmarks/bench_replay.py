"""Cost of recording an episode with :class:`tether_gym.replay.RecordEpisodes`.

Run as::

    python benchmarks/bench_replay.py            # one 360-day HaloStationkeeping episode
    python benchmarks/bench_replay.py --quick    # a 60-day episode

One episode of ``TetherGym/HaloStationkeeping-v1`` (``horizon_days`` 360, or 60 with
``--quick``), zero actions, ``reset(seed=0)`` inside the timing, is timed three ways, best of
``--repeats`` (default 3) with :func:`time.perf_counter`:

1. ``bare``: the env from ``gymnasium.make``;
2. ``off``: the same wrapped in ``RecordEpisodes`` with a trigger that is always false;
3. ``on``: ``RecordEpisodes`` recording the episode; the ``.rrd`` file (written to a temporary
   directory, removed afterwards) is inside the timing.

Then the same for an episode driven by a policy (the classical controller on
HaloDeployment, 460 days).  Everything runs once first, outside the timings (numba kernels,
the rerun import).  The goal is ``on / bare <= 2``; it is printed as PASS / MISS and the exit
code is 0 either way (timings on a shared machine are noisy).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import tether_gym  # noqa: F401  (registers the ids)
from tether_gym.replay import RecordEpisodes

ENV_ID = "TetherGym/HaloStationkeeping-v1"
GOAL = 2.0


def run_episode(env: gym.Env, policy=None) -> int:
    obs, _ = env.reset(seed=0)
    action = np.zeros(env.action_space.shape, np.float32)
    steps = 0
    while True:
        if policy is not None:
            action, _ = policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, _ = env.step(action)
        steps += 1
        if terminated or truncated:
            return steps


def best_time(env: gym.Env, repeats: int, policy=None) -> tuple[float, int]:
    best, steps = float("inf"), 0
    for _ in range(repeats):
        t0 = time.perf_counter()
        steps = run_episode(env, policy)
        best = min(best, time.perf_counter() - t0)
    return best, steps


def policy_episode(horizon: float, repeats: int) -> None:
    """The same comparison for an episode driven by a policy: the classical controller on
    HaloDeployment (what a replay of a controller or agent costs)."""
    from tether_gym.agents.classical import ClassicalController

    env_id = "TetherGym/HaloDeployment-v1"
    with tempfile.TemporaryDirectory() as folder:
        bare = gym.make(env_id, horizon_days=horizon)
        on = RecordEpisodes(gym.make(env_id, horizon_days=horizon), folder)
        policy = ClassicalController(bare.unwrapped.config)
        for env in (bare, on):
            run_episode(env, policy)
        t_bare, steps = best_time(bare, repeats, policy)
        t_on, _ = best_time(on, repeats, policy)
        for env in (bare, on):
            env.close()
    ratio = t_on / t_bare
    print(f"{env_id}, horizon {horizon:g} d, classical controller: {steps} steps")
    print(f"  bare env            {t_bare * 1e3:9.2f} ms")
    print(f"  recording on        {t_on * 1e3:9.2f} ms   x{ratio:.2f}")
    print(f"recording on / bare env (policy-driven): {ratio:.2f} (goal <= {GOAL:g}): "
          f"{'PASS' if ratio <= GOAL else 'MISS'}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a 60-day episode")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    horizon = 60.0 if args.quick else 360.0

    with tempfile.TemporaryDirectory() as folder:
        bare = gym.make(ENV_ID, horizon_days=horizon)
        off = RecordEpisodes(gym.make(ENV_ID, horizon_days=horizon), folder,
                             episode_trigger=lambda k: False)
        on = RecordEpisodes(gym.make(ENV_ID, horizon_days=horizon), folder)
        t0 = time.perf_counter()
        for env in (bare, off, on):  # warm-up
            run_episode(env)
        warmup = time.perf_counter() - t0
        t_bare, steps = best_time(bare, args.repeats)
        t_off, _ = best_time(off, args.repeats)
        t_on, _ = best_time(on, args.repeats)
        size = max((p.stat().st_size for p in Path(folder).glob("*.rrd")), default=0)
        for env in (bare, off, on):
            env.close()

    print(f"{ENV_ID}, horizon {horizon:g} d, zero actions: {steps} steps per episode "
          f"(warm-up {warmup:.1f} s, best of {args.repeats})")
    print(f"  bare env            {t_bare * 1e3:9.2f} ms")
    print(f"  recording off       {t_off * 1e3:9.2f} ms   x{t_off / t_bare:.2f}")
    print(f"  recording on        {t_on * 1e3:9.2f} ms   x{t_on / t_bare:.2f}   "
          f"({size / 1024:.0f} KiB .rrd)")
    ratio = t_on / t_bare
    verdict = "PASS" if ratio <= GOAL else "MISS"
    print(f"recording on / bare env: {ratio:.2f} (goal <= {GOAL:g}): {verdict}")
    policy_episode(60.0 if args.quick else 460.0, args.repeats)


if __name__ == "__main__":
    main()
