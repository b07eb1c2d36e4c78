# s15 scouting: s14's L2StaticReconfiguration modes run (L2StaticReconfiguration__ppo__0__20261217-040115,
# 0 %: the spacing held, but it stayed timid, reaching 11-12.5 km at the 50 km waypoint) on other
# training seeds, to tell the modes' effect from the seed's (s13's waypoint run, without modes,
# reached 48-51 km and lost the spacing on every episode).  Keys as in that run's config.yaml.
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
