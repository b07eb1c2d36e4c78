"""Train a Stable-Baselines3 agent on a tether-gym scenario.

    python train.py                        # PPO from scratch on HaloStationkeeping-v2 (ppo_v2.yaml)
    python train.py --algo sac --scenario HaloRetrieval --seed 3
    python train.py --total-timesteps 4096 --set n_steps=128 --env-override horizon_days=20
    python train.py --config configs/train/ppo_residual.yaml --scenario HaloDeployment
    python train.py --resume runs/HaloRetrieval__ppo__0__20250101-120000

The same as ``tether-gym train``: a thin entry point over :mod:`tether_gym.training`, where the
flags (:mod:`tether_gym.training.args`), the training config, the env assembly, the
checkpoints and the run are.

A run writes ``<out>/<scenario>__<algo>__<seed>__<YYYYmmdd-HHMMSS>/``:

- ``config.yaml``: the resolved training config (``train``) and scenario config (``scenario``);
- ``model.zip``, ``model.vecnormalize.pkl`` (when VecNormalize is used), ``model.json``;
- ``logs/``: SB3's csv log, ``validation.csv`` (the learning curve on validation seeds) and
  tensorboard events when tensorboard is installed;
- ``checkpoints/``: the last few checkpoints (model, VecNormalize statistics, a json);
- ``evaluation.md``, ``evaluation.csv``: the trained model against the baselines on the
  held-out seeds;
- ``episode.rrd``: a rerun recording of one evaluation episode of the trained model.

Every file is written to a temporary name and renamed, so an interrupted run keeps all it saved;
``--resume RUN_DIR`` continues it from its last checkpoint.
"""

from __future__ import annotations

import sys

from tether_gym.training import main

if __name__ == "__main__":
    sys.exit(main())
