# PPO settings for `python train.py --algo ppo` (the default algorithm), one block per scenario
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
  # `python train.py` with no arguments.  Measured here (2 cores, load average < 1, torch with
  # one thread): PPO with these settings and n_envs 16 trained 180,224 steps in 31.1 s,
  # 5,791 env-steps/s (the SB3 fps column: 5,860-5,890).  9.4e6 steps is ~27 minutes of
  # training, plus ~10 s of evaluation and replay; PPO rounds it up to whole rollouts of
  # 16 x 512 (9,404,416 steps).  Checked: a full `python train.py` took 28 min 7 s, of which
  # 1,680 s of training at 5,597 env-steps/s (with other work on the machine).
  total_timesteps: !!float 9.4e6
