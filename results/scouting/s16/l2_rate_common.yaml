# s16 scouting: l2_common.yaml (s15's static modes settings with reel_differential_scale 0,
# common reels only) with the env's rate commands instead of reel_action delta.  Why:
# l2_noise_spacing.md: zero-mean exploration noise of the initial std through the delta map
# loses the spacing (beyond 20 deg) on 7-27 of 32 validation episodes whatever the
# differential reach, because the rate changes integrate into a random walk of the reel
# rates; through the rate commands (with the task's reel-in pace) on none (worst 3.8 deg with
# common reels, 6.4 deg with one reel per tether).  Without the delta map the inward reach
# setting has no use.
default:
  n_envs: 16
  policy: MlpPolicy
  norm_obs: true
  norm_reward: true
  learning_rate: 0.0003
  n_steps: 512
  batch_size: 256
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  vf_coef: 0.5
  max_grad_norm: 0.5
  checkpoint_freq: 1000000
  n_eval_episodes: 100
  val_freq: 250000
  val_episodes: 32
  save_best: true
  residual: none
L2StaticReconfiguration:
  total_timesteps: 6000000.0
  action_frame: project
  reel_frame: modes
  reel_differential_scale: 0.0
  ent_coef: 0.005
  train_reward:
    length_scale_m: 20000.0
    quality_budget: 5.0
    length_weight: 1.0
    potential_budget: 1.0
    waypoint_budget: 3.0
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -1.0
