"""Does exploration noise alone lose the static round trip's spacing, and do common reels stop
it?  (session 14, s16)

The training env of ``l2_common.yaml`` (project frame, reel_action delta with inward reach 3,
reel modes), and the same with the env's rate commands (reel_action rate), with
reel_differential_scale 1 (one action per tether in effect), 0.1 (s15) and 0 (common reels
only), driven by zero-mean Gaussian actions of the policy's initial std (exp(log_std_init) =
exp(-1) = 0.37) on every component, or on the reels only (zero thrust); 32 episodes each
(seeds 5000-5031, the validation seeds): each episode's worst spacing error and whether it
ended slack.

    python results/scouting/s16/l2_noise_spacing.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tether_gym.training import config as tcfg
from tether_gym.training.args import Args
from tether_gym.training.env import make_env

HERE = Path(__file__).resolve().parent


def run(
    scale: float, thrust: bool = True, reel: str = "delta", n: int = 32,
    sigma: float = float(np.exp(-1.0)),
) -> tuple[np.ndarray, np.ndarray]:
    args = Args(
        scenario="L2StaticReconfiguration",
        config=str(HERE / "l2_common.yaml"),
        set=[f"reel_differential_scale={scale}", f"n_envs={n}", f"reel_action={reel}"],
    )
    cfg = tcfg.resolve_train_config(args, "TetherGym/L2StaticReconfiguration-v1")
    venv, _ = make_env(cfg, 5000)
    rng = np.random.default_rng(0)
    venv.reset()
    worst = np.full(n, np.nan)
    slack = np.zeros(n, bool)
    done_once = np.zeros(n, bool)
    while not done_once.all():
        act = rng.normal(0.0, sigma, size=(n,) + venv.action_space.shape)
        if not thrust:
            act[:, 2:] = 0.0
        _, _, dones, infos = venv.step(np.clip(act, -1, 1).astype(np.float32))
        for i, (d, info) in enumerate(zip(dones, infos, strict=True)):
            if d and not done_once[i]:
                done_once[i] = True
                worst[i] = info["episode_max_spacing_error_deg"]
                slack[i] = info.get("termination_reason") == "slack_tether"
    return worst, slack


def main() -> None:
    print("| reel_action | reel_differential_scale | thrust noise | worst spacing error, "
          "median (deg) | max (deg) | episodes over 20 deg | slack |")
    print("|---|---|---|---|---|---|---|")
    cases = [("delta", 1.0, True), ("delta", 0.1, True), ("delta", 0.0, True),
             ("delta", 1.0, False), ("delta", 0.0, False), ("rate", 1.0, False),
             ("rate", 0.0, False)]
    for reel, s, thrust in cases:
        worst, slack = run(s, thrust, reel)
        print(f"| {reel} | {s:g} | {'yes' if thrust else 'no'} | {np.median(worst):.2f} | "
              f"{worst.max():.2f} | {int((worst > 20).sum())}/32 | {int(slack.sum())}/32 |",
              flush=True)


if __name__ == "__main__":
    main()
