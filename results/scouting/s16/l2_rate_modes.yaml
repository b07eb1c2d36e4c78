# s16 scouting: l2_rate_common.yaml (rate commands, common reels, s13's tracking settings) with
# the differential reels back at a tenth of full scale.  Why: with common reels only, seed 0's
# best validation model met the 50 km waypoint on 26/32 validation episodes and held the
# spacing (worst 8 deg), but its two tethers ended up to 1.8 km apart (the first 7.0-10.1 km,
# the second 8.8-11.1 km, against 10 km +- 200 m): the per-tether limits (tension reach,
# governor) split common commands, and nothing can take the split back.  Through rate commands
# a differential reach of 1 kept the noise-driven spacing error at 6.4 deg at worst
# (l2_noise_spacing.md), so 0.1 is a margin, and 0.1 x 0.02 m/s is far more than the
# ~0.1 mm/s that closes a 1.5 km split over the 150-day return.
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
  reel_differential_scale: 0.1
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
