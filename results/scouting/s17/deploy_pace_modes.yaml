# s17 scouting: HaloDeployment with the static task's recipe.  Rate commands with a reel-in
# pace of 0.5 (here through env_overrides, so the validation and held-out envs are paced too:
# a probe of the hypothesis that the committed block's agents sit on the 10 m floor because
# zero-mean noise on rate commands ratchets the tethers in, as on the static task before its
# pace); reels in modes (differential reach 0.1); ent_coef 0.005; per-step tracking in
# training with a 100 m length scale (10x the task's 10 m, as 2 km is on the static task).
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
  env_overrides:
    governor_reel_in_pace: 0.5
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
