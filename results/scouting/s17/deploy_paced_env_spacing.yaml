# s17 scouting: deploy_paced_env.yaml with the spacing priced in training: config_weight 1
# (the task's 0.2; length_weight is 1 here) and spacing_scale_deg 45 (the task's 10: the
# term is min(1, (e/scale)^2), flat beyond 10 deg, where deploy_pace_modes.yaml's agent lost
# the spacing to 60-89 deg with no gradient back).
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
HaloDeployment:
  total_timesteps: 7000000.0
  reel_action: paced
  reel_in_pace: 0.5
  action_frame: env
  reel_frame: modes
  reel_differential_scale: 0.1
  ent_coef: 0.005
  train_reward:
    length_scale_m: 100.0
    quality_budget: 5.0
    length_weight: 1.0
    potential_budget: 1.0
    config_weight: 1.0
    spacing_scale_deg: 45.0
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: -1.0
