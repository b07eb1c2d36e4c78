# PPO residual agents on the classical controller: `python train.py --config
# configs/train/ppo_residual.yaml --scenario HaloDeployment` (or HaloRetrieval).  The shipped
# agents/pretrained/halo_{deployment,retrieval}_ppo_residual.zip were trained with these
# blocks on the v0 tasks (commit 0351ffe; they read the v1 observation through agents/sb3_policy.py's v0
# path); run on v1, the same command trains a v1 residual, not those weights.  The
# from-scratch agents are configs/train/ppo.yaml and sac.yaml.
#
# PPO settings, one block per scenario
# (short names: HaloDeployment, HaloRetrieval, HaloStationkeeping, L2StaticReconfiguration,
# Formation) on top of `default`.  Keys: train.py's own (total_timesteps, n_envs, policy,
# norm_obs, norm_reward, clip_obs, checkpoint_freq, keep_checkpoints, n_eval_episodes,
# eval_seed, residual, residual_scale, device, env_overrides) and the arguments of SB3's PPO
# constructor; anything else is an error.  Read with yaml.safe_load: numbers with an exponent
# need a dot or the !!float tag (YAML 1.1 reads a bare 3e-4 as a string).
#
# Sources: "SB3" = the PPO constructor's default in stable-baselines3 2.9; "zoo" =
# rl-baselines3-zoo hyperparams/ppo.yml, its continuous-control (pybullet/MuJoCo) entries;
# "here" = measured or reasoned on this project's envs (episodes of 460 one-day steps).
default:
  total_timesteps: !!float 1e6
  n_envs: 16                # zoo (pybullet: 16); SB3VecEnv steps all 16 in one compiled call
  policy: MlpPolicy
  norm_obs: true            # zoo: normalize: true for every continuous-control entry
  norm_reward: true         # zoo, as above
  learning_rate: !!float 3e-4   # SB3
  n_steps: 512              # zoo (pybullet: 512); 512 > 460, a whole episode per env and rollout
  batch_size: 256           # here: 16 x 512 = 8192 samples in 32 minibatches (zoo: 64..256)
  n_epochs: 10              # SB3
  gamma: 0.995              # here: 1/(1-gamma) = 200 steps, ~half an episode of 460 (SB3: 0.99)
  gae_lambda: 0.95          # SB3
  clip_range: 0.2           # SB3
  ent_coef: 0.0             # SB3, zoo
  vf_coef: 0.5              # SB3, zoo
  max_grad_norm: 0.5        # SB3, zoo
  policy_kwargs:
    net_arch: [64, 64]      # SB3 (pi and vf each [64, 64])
    log_std_init: -1.0      # here: std 0.37; SB3's 0 (std 1) saturates the [-1, 1] actions;
                            # zoo uses -2 on pybullet
  checkpoint_freq: 500000   # here: a checkpoint every ~90 s at the measured 5,800 steps/s
  n_eval_episodes: 20

HaloDeployment:
  # agents/pretrained/halo_deployment_ppo_residual.zip (trained on v0 with this block)
  # (1.5e7 steps in 34 min of training here, with other jobs on the machine; a rerun took
  # 33 min and gave the same weights bit for bit; about 9,000 steps/s, 28 min, when alone).  A residual agent on the classical controller (agents/classical.py): its actions
  # are added, x residual_scale, to the controller's, which succeeds on 100 % of the held-out
  # seeds.  Measured here with this controller, return on 100 validation seeds (5000-5099;
  # the controller's: 295.70), success 100 % for all:
  #   residual 0.1, lr 3e-5, log_std -5, target_kl 0.01, 1e6 steps: 291.84;
  #   as above with lr 1e-5: 293.64; with lr 1e-5 and 3e6 steps: 292.73;
  #   residual 0.03, lr 3e-5, log_std -4, target_kl 0.01, 1e6 steps: 295.62;
  #   the same, 1.5e7 steps (these settings): 294.86, 295.15, 295.29 and 295.84 at 2, 4, 6
  #   and 8e6 steps, 296.49 at the end.
  # Plain PPO (no residual, the default block's settings alone: a --config file holding only
  # `default`, --residual none), 9.4e6 steps in 28 min: 0 % (it goes slack).
  # On the earlier controller (67 %), five residual recipes got 0-60 %.
  # Why exploration must be tiny: Gaussian noise of std 0.01 on the reel actions cuts the
  # controller's success from 100 % to 12 % (agents/classical.py); here the std is
  # 0.018 x 0.03 = 5.5e-4 in action units (1 = full scale).
  residual: classical
  residual_scale: 0.03
  learning_rate: !!float 3e-5
  target_kl: 0.01           # here: stops each update early, so the policy moves little
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -4.0      # here: std 0.018 (see above)
  total_timesteps: !!float 1.5e7
  checkpoint_freq: 2000000  # here: a checkpoint every 3-6 min
  n_eval_episodes: 100

HaloRetrieval:
  # the shipped agents/pretrained/halo_retrieval_ppo_residual.zip: 100 % of the held-out seeds, like
  # the paper's law and the controller, with a return of 441.7 against the controller's
  # 441.8 (README).  Retrieval is slower to simulate (the spin reaches ~3000 n: ~10x the
  # integrator steps per day): 1.5e6 steps took about 16 min with a deployment training on
  # the other core.
  residual: classical
  residual_scale: 0.15
  learning_rate: !!float 1e-4
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -2.0
  total_timesteps: !!float 1.5e6
  n_eval_episodes: 100
