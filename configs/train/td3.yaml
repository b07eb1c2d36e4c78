# TD3 settings for `python train.py --algo td3`, one block per scenario (short names:
# HaloDeployment, HaloRetrieval, HaloStationkeeping, L2StaticReconfiguration, Formation) on top
# of `default`.  Keys: train.py's own (total_timesteps, n_envs, policy, norm_obs,
# norm_reward, clip_obs, checkpoint_freq, keep_checkpoints, checkpoint_replay_buffer,
# n_eval_episodes, eval_seed, val_freq, val_episodes, val_seed, save_best, residual,
# residual_scale, device, env_overrides, train_reward) and the arguments of SB3's TD3
# constructor (action_noise as {type: normal | ornstein_uhlenbeck, sigma: <number>});
# anything else is an error.  Read with yaml.safe_load: numbers with an exponent need a dot
# or the !!float tag.
#
# Sources: "SB3" = the TD3 constructor's default in stable-baselines3 2.9; "zoo" =
# rl-baselines3-zoo hyperparams/td3.yml, its pybullet entries; "here" = measured or reasoned
# on this project's envs (episodes of 460 one-day steps).
default:
  total_timesteps: !!float 1e6
  n_envs: 4                 # here: off-policy cost is the gradient steps, not the env
  policy: MlpPolicy
  norm_obs: false           # zoo: no normalize for TD3; the observations are of order one
  norm_reward: false        # zoo
  learning_rate: !!float 1e-3    # zoo, SB3
  buffer_size: 1000000      # zoo, SB3
  learning_starts: 10000    # zoo
  batch_size: 100           # zoo
  gamma: 0.995              # here: 1/(1-gamma) = 200 steps, ~half an episode (zoo: 0.99)
  train_freq: 250           # here: 250 steps of each of 4 envs = zoo's 1000 transitions
  gradient_steps: 250       # here: 1 per 4 transitions (zoo: 1000 per 1000); the env is cheap
                            # and the gradient steps are the cost (125 steps/s at 1 per 1)
  action_noise: {type: normal, sigma: 0.1}  # zoo (noise_type normal, noise_std 0.1)
  policy_kwargs:
    net_arch: [400, 300]    # zoo, SB3
  checkpoint_freq: 50000    # here: ~a checkpoint every few minutes
  n_eval_episodes: 20

HaloDeployment:
  # Measured here (2 cores, load average ~2.8 from other work, torch with one thread): these
  # settings trained 12,000 steps (2,000 of them warm-up) in 26.1 s, 459 env-steps/s, so
  # 7.5e5 steps is ~27 minutes, as long as the default PPO run.
  total_timesteps: !!float 7.5e5
