"""How a trained policy's held-out outcomes move with the integrator's tolerance.

Run as::

    python benchmarks/bench_tolerance_outcomes.py \\
        results/benchmark/runs_v2/HaloRetrieval-v2__ppo__1__20261224-194038 \\
        --out results/benchmark/tolerance_outcomes_retrieval_s1.json

Runs a ``train.py`` run's final model (``model.zip``, not kept in git: on the machine that
trained it, or brought back by ``python -m tether_gym.training.benchmark restore``) on the
100 held-out seeds 10000-10099 of its task at DOP853 tolerances rtol 1e-12, 1e-10, 1e-9 and
1e-8 (atol 1e-3 rtol), and writes per tolerance the success rate and each episode's final
length error and outcome, and the episodes whose outcome differs between tolerances (with
their final length errors).  Written atomically; nothing passes or fails.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import yaml

from tether_gym.agents.runner import evaluate
from tether_gym.io import atomic_write_json

TOLERANCES = (1e-12, 1e-10, 1e-9, 1e-8)
SEED, EPISODES = 10_000, 100


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="a finished train.py run directory")
    ap.add_argument("--out", type=Path, required=True, help="the JSON to write")
    args = ap.parse_args(argv)
    model = args.run / "model.zip"
    if not model.is_file():
        print(f"bench_tolerance_outcomes: error: {model} is missing (git keeps no weights)",
              file=sys.stderr)
        return 2
    import torch

    torch.set_num_threads(1)
    task = yaml.safe_load((args.run / "config.yaml").read_text())["train"]["scenario"]
    rows = {}
    for rtol in TOLERANCES:
        ev = evaluate({"model": str(model)}, task, EPISODES, SEED,
                      physics={"rtol": rtol, "atol": rtol * 1e-3}).policies["model"]
        rows[f"{rtol:g}"] = {
            "success_rate": ev.success_rate,
            "final_length_error_m": [float(e.final_length_error_m) for e in ev.episodes],
            "success": [bool(e.success) for e in ev.episodes]}
        print(f"rtol {rtol:g}: {100 * ev.success_rate:.0f} % success", flush=True)
    ok = np.array([r["success"] for r in rows.values()])
    err = np.array([r["final_length_error_m"] for r in rows.values()])
    flips = np.flatnonzero(ok.min(axis=0) != ok.max(axis=0))
    out = {"run": args.run.as_posix(), "task": task, "seeds": [SEED, SEED + EPISODES - 1],
           "tolerances": rows,
           "episodes_whose_outcome_differs": [int(SEED + i) for i in flips],
           "largest_move_of_their_final_length_error_m":
               float(np.ptp(err[:, flips], axis=0).max()) if flips.size else 0.0}
    print(f"{flips.size} episodes change outcome; their final length error moves by up to "
          f"{out['largest_move_of_their_final_length_error_m']:.2f} m")
    atomic_write_json(args.out, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
