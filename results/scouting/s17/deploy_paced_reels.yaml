# s17 scouting: deploy_paced_project.yaml in the reels-only frame (action_frame: reels, no
# thrust).  Why: deploy_pace_modes.yaml's env-frame agent met the final length (5 m off on
# average, against 10 m) but lost the spacing on every episode (60-89 deg); with its thrust
# zeroed the spacing error fell to a median 16.5 deg and the plane and the spin failed: it
# spun the formation with the thrust, which scissors the pair.  The task needs no thrust (no
# injection error; the classical controller fires none).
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
  action_frame: reels
  reel_frame: modes
  reel_differential_scale: 0.1
  ent_coef: 0.005
  train_reward:
    length_scale_m: 100.0
    quality_budget: 5.0
    length_weight: 1.0
    potential_budget: 1.0
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: -1.0
