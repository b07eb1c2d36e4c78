"""Training Stable-Baselines3 agents on the tether-gym envs (``python train.py``,
``tether-gym train``).

- :mod:`~tether_gym.training.args`: the flags (:class:`Args`, the parser generated from it);
- :mod:`~tether_gym.training.config`: the training YAML, validated against SB3's own
  signatures and merged with the flags (:func:`resolve_train_config`);
- :mod:`~tether_gym.training.env`: SB3VecEnv, the optional classical residual, VecNormalize;
- :mod:`~tether_gym.training.callbacks`: atomic checkpoints and the validation curve;
- :mod:`~tether_gym.training.run`: one run, config -> env -> model -> learn -> save ->
  evaluate -> record (:func:`train`, :func:`main`).

It sits above :mod:`tether_gym.agents` (the evaluator, the controller, SB3 policies) and below
the command line.
"""

from tether_gym.training.args import Args, build_parser, parse_args
from tether_gym.training.callbacks import (
    AtomicCheckpointCallback,
    ValidationCallback,
    list_checkpoints,
    read_validation_csv,
)
from tether_gym.training.config import (
    ALGOS,
    CONFIG_DIR,
    RESIDUALS,
    TRAIN_KEYS,
    TrainConfigError,
    load_train_yaml,
    resolve_train_config,
    sb3_defaults,
    sb3_kwargs,
    validate_block,
)
from tether_gym.training.env import make_base_policy, make_env, wrap_normalize
from tether_gym.training.run import evaluate_run, load_trained_policy, main, train

__all__ = ["ALGOS", "CONFIG_DIR", "RESIDUALS", "TRAIN_KEYS", "Args", "AtomicCheckpointCallback",
           "TrainConfigError", "ValidationCallback", "build_parser", "evaluate_run",
           "list_checkpoints", "load_train_yaml", "load_trained_policy", "main",
           "make_base_policy", "make_env", "parse_args", "read_validation_csv",
           "resolve_train_config", "sb3_defaults", "sb3_kwargs", "train", "validate_block",
           "wrap_normalize"]
