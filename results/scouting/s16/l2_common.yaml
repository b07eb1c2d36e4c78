# s16 scouting: s15's static modes settings (l2_modes.yaml: reel_frame modes, s13's tracking
# settings) with reel_differential_scale 0, common reels only.  Why: the task needs no
# differential reeling (s14/l2_spacing_anatomy.md: the classical controller keeps the spacing at
# 3.4 deg without its damper), and with reel_action delta even a 0.1 differential reach is a
# random walk of the reels' rate difference, which lost the spacing on 25/32 validation
# episodes on seed 1 (s15).  With s = 0 the reels differ only through the env's per-tether limits.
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
  reel_action: delta
  reel_delta_inward: 3.0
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
