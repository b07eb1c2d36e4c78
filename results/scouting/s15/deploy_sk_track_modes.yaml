# s15 scouting: s14's deploy_sk_track.yaml (HaloStationkeeping's committed block: project frame,
# gSDE, rate-change reels, target_kl 0.03, 10x shaping; the retrieval's per-step tracking in
# training) with the reels in modes (reel_frame: modes, differential reach 0.1): s14's run lost
# the spacing on 32/32 validation episodes at 3e6 steps, and the deployment's pumping is a
# common-mode modulation (for a collinear pair both tethers see the same 2 theta phase).
default:
  total_timesteps: 10000000.0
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
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: -1.0
  checkpoint_freq: 1000000
  n_eval_episodes: 100
  val_freq: 250000
  val_episodes: 32
  save_best: true
  residual: none
HaloDeployment:
  reel_action: delta
  target_kl: 0.03
  train_reward:
    potential_budget: 1.0
    quality_budget: 5.0
    length_weight: 1.0
  action_frame: project
  use_sde: true
  sde_sample_freq: 4
  policy_kwargs:
    net_arch:
    - 64
    - 64
    log_std_init: -2.0
    ortho_init: false
  total_timesteps: 7000000.0
  reel_frame: modes
  reel_differential_scale: 0.1
