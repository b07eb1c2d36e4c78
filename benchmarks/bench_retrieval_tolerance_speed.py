"""HaloRetrieval-v2's training speed at two integrator tolerances, beside CartPole-v1, one run.

Run as::

    python benchmarks/bench_retrieval_tolerance_speed.py \
        --out results/benchmark/training_speed_v2_rtol.json

SB3 PPO from an untrained policy with :mod:`bench_training_speed`'s settings (16 envs,
n_steps 128, VecNormalize, seed 0, torch 1 thread, 100,000 env-steps each), in one process:
CartPole-v1, HaloRetrieval-v2 at rtol 1e-10 / atol 1e-13 (the default), at rtol 1e-8 /
atol 1e-11 (the task's own), CartPole-v1 again.  Prints and writes env-steps per second and
each one's ratio to CartPole's mean; the output is written atomically.  Nothing passes or
fails: the numbers are printed.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_training_speed as b  # noqa: E402  (this folder's benchmark: its settings)

from tether_gym.io import atomic_write_json  # noqa: E402

STEPS = 100_000
RETRIEVAL_ID = "TetherGymPreview/HaloRetrieval-v2"


def retrieval_speed(rtol: float, atol: float) -> float:
    return b.time_learn(RETRIEVAL_ID, 16, STEPS, 0, True,
                        physics={"rtol": rtol, "atol": atol})["steps_per_s"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="write the numbers as JSON here")
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    b.warm_up_torch(0)
    speed = {"cartpole_before": b.time_learn(b.CARTPOLE_ID, 16, STEPS, 0, True)["steps_per_s"],
             "retrieval_rtol_1e-10": retrieval_speed(1e-10, 1e-13),
             "retrieval_rtol_1e-8": retrieval_speed(1e-8, 1e-11),
             "cartpole_after": b.time_learn(b.CARTPOLE_ID, 16, STEPS, 0, True)["steps_per_s"]}
    ref = 0.5 * (speed["cartpole_before"] + speed["cartpole_after"])
    out = {"date": dt.date.today().isoformat(), "load_avg_end": list(os.getloadavg()),
           "env_steps_per_s": speed,
           "ratio_to_cartpole": {k: round(v / ref, 3) for k, v in speed.items()}}
    for k, v in speed.items():
        print(f"{k:22s} {v:8,.0f} env-steps/s  {v / ref:.2f}x CartPole")
    if args.out is not None:
        atomic_write_json(args.out, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
