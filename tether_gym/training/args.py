"""The command line of ``python train.py`` (and ``tether-gym train``).

:class:`Args` is the one description of the flags: each field's ``metadata`` holds its help
text (and metavar); :func:`build_parser` generates the argparse parser from the fields, so the
flags, their defaults and ``--help`` cannot drift apart.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import MISSING, dataclass, field, fields

from tether_gym.overrides import parse_assignment
from tether_gym.training.config import ALGOS, RESIDUALS

__all__ = ["Args", "build_parser", "parse_args"]


def _arg(default, help: str, metavar: str | None = None, choices=None):
    meta = {"help": help, "metavar": metavar, "choices": choices}
    if isinstance(default, list):
        return field(default_factory=list, metadata=meta)
    return field(default=default, metadata=meta)


@dataclass
class Args:
    """The flags of one training run (field name = flag name with ``-`` for ``_``)."""

    algo: str = _arg("ppo", "the SB3 algorithm", choices=tuple(sorted(ALGOS)))
    scenario: str = _arg("halo_stationkeeping_v2", "the env: a scenario name "
                         "(halo_retrieval_v2, ...: the v2 tasks), a short name of a v1 task "
                         "(HaloDeployment, HaloRetrieval, HaloStationkeeping, "
                         "L2StaticReconfiguration, Formation) or an id "
                         "(TetherGym/HaloDeployment-v1, TetherGymPreview/HaloDeployment-v2)",
                         metavar="NAME")
    config: str | None = _arg(None, "training YAML keyed by scenario: a path, or the name of a "
                              "shipped one (ppo_residual) (default: the shipped "
                              "configs/train/<algo>_v2.yaml for a v2 task where one exists, "
                              "else <algo>.yaml)", metavar="YAML")
    total_timesteps: int | None = _arg(None, "env steps to train for, over all sub-envs "
                                       "(default: from the training YAML)", metavar="N")
    n_envs: int | None = _arg(None, "number of formations stepped together (default: from the "
                              "training YAML)", metavar="N")
    seed: int = _arg(0, "seed of torch, numpy, the envs and the model")
    out: str = _arg("runs", "parent directory of the run directory", metavar="DIR")
    resume: str | None = _arg(None, "a run directory to continue from its last checkpoint, "
                              "with the settings it was started with (only --total-timesteps "
                              "may change: the run's new total)", metavar="RUN_DIR")
    residual: str | None = _arg(None, "none, or classical: the model's action is a residual, "
                                "scaled by residual_scale, on the classical controller's "
                                "(default: from the training YAML)", choices=RESIDUALS)
    set: list[str] = _arg([], "training-config overrides KEY=VALUE (YAML values; dotted keys "
                          "reach into mappings: policy_kwargs.net_arch=[32,32]); repeatable",
                          metavar="KEY=VALUE")
    env_override: list[str] = _arg([], "scenario-config overrides KEY=VALUE for every env of "
                                   "the run (horizon_days=20); repeatable", metavar="KEY=VALUE")
    progress_bar: bool = _arg(True, "do not show SB3's progress bar (shown by default when "
                              "tqdm and rich are installed)")
    backend: str = _arg("sb3", "sb3 (Stable-Baselines3 on this machine) or rllib (RLlib PPO on "
                        "Ray; pip install -e \".[ray]\"; its settings: "
                        "configs/train/rllib_ppo.yaml)", choices=("sb3", "rllib"))
    address: str | None = _arg(None, "with --backend rllib: the address of a running Ray "
                               "cluster (ray start --head prints it); default: a local Ray",
                               metavar="ADDRESS")


#: flags that --resume accepts (the rest come from the run's config.yaml)
RESUME_FLAGS = ("resume", "total_timesteps", "progress_bar", "address")


def _positive_int(flag: str):
    def parse(text: str) -> int:
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not (value == value and value.is_integer() and value >= 1):
            raise argparse.ArgumentTypeError(f"{flag} = {text!r}: allowed a positive integer")
        return int(value)
    return parse


def _key_value(flag: str):
    def parse(text: str) -> str:
        try:
            parse_assignment(text, flag)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
        return text
    return parse


def build_parser(description: str = "Train a Stable-Baselines3 agent on a tether-gym "
                                    "scenario.") -> argparse.ArgumentParser:
    """argparse from :class:`Args`: every default is None in the parser, so that --resume can
    tell which flags were given; the help shows the dataclass defaults."""
    p = argparse.ArgumentParser(description=description)
    for f in fields(Args):
        flag = "--" + f.name.replace("_", "-")
        meta = f.metadata
        default = f.default if f.default is not MISSING else None
        kind = f.type if isinstance(f.type, str) else str(f.type)
        if kind == "bool":  # a switch that turns a default-on feature off
            p.add_argument(f"--no-{f.name.replace('_', '-')}", dest=f.name,
                           action="store_false", default=None, help=meta["help"])
            continue
        kw = {"dest": f.name, "default": None, "metavar": meta["metavar"]}
        help_text = meta["help"]
        if default not in (None, MISSING) and "default" not in help_text:
            help_text += f" (default {default})"
        if kind.startswith("list"):
            kw.update(action="append", type=_key_value(flag))
        elif kind.startswith("int |"):  # optional counts: positive when given
            kw["type"] = _positive_int(flag)
        elif kind == "int":
            kw["type"] = int
        if meta["choices"] is not None:
            kw["choices"] = meta["choices"]
            kw.pop("metavar")
        p.add_argument(flag, help=help_text, **kw)
    return p


def parse_args(argv: Sequence[str] | None = None) -> Args:
    """:class:`Args` from the command line (``sys.argv[1:]`` when ``argv`` is None)."""
    p = build_parser()
    ns = p.parse_args(argv)
    given = {k: v for k, v in vars(ns).items() if v is not None}
    if ns.resume is not None:
        extra = sorted(k for k in given if k not in RESUME_FLAGS)
        if extra:
            flags = ", ".join("--" + k.replace("_", "-") for k in extra)
            p.error(f"--resume continues RUN_DIR with the settings in RUN_DIR/config.yaml; "
                    f"{flags} cannot be given with it (allowed with --resume: "
                    "--total-timesteps, --no-progress-bar, --address)")
    return Args(**given)
