# One SAC recipe for the v2 tasks (`python train.py --algo sac --config sac_v2 --scenario
# halo_retrieval_v2`): the `default` block is shared, each task's block sets only
# total_timesteps, the budget of about 30 minutes at SAC's ~200 env-steps/s here.  Nothing
# agent-side (the v2 envs shape their actions themselves) and no observation normalisation
# (the env scales it), so the saved model acts on gym.make(id) as SAC.load returns it.
#
# Sources: "SB3" = the SAC constructor's default in stable-baselines3 2.9; "zoo" =
# rl-baselines3-zoo hyperparams/sac.yml, its tuned pybullet entries; "here" = as in
# configs/train/sac.yaml (episodes of 360-460 steps; the gradient steps are the cost).
default:
  total_timesteps: !!float 3.5e5
  n_envs: 4                 # here: off-policy cost is the gradient steps, not the env
  policy: MlpPolicy
  norm_obs: false           # here: the env scales its observation
  norm_reward: true         # here: the per-step shaping is ~1e-3, so without it the automatic
                            # entropy term swamps the reward
  learning_rate: !!float 7.3e-4  # zoo
  buffer_size: 300000       # zoo
  learning_starts: 10000    # zoo
  batch_size: 256           # zoo, SB3
  tau: 0.02                 # zoo
  gamma: 0.995              # here: 1/(1-gamma) = 200 steps (zoo: 0.98)
  train_freq: 8             # zoo
  gradient_steps: 8         # here: 1 per 4 transitions
  ent_coef: auto            # zoo, SB3
  use_sde: true             # zoo
  policy_kwargs:
    net_arch: [256, 256]    # SB3
    log_std_init: -3.0      # zoo
  checkpoint_freq: 50000
  n_eval_episodes: 100
  val_freq: 50000
  val_episodes: 32
  save_best: true
  residual: none

HaloRetrieval:
  total_timesteps: !!float 3.5e5
HaloStationkeeping:
  total_timesteps: !!float 3.5e5
L2StaticReconfiguration:
  total_timesteps: !!float 3.5e5
HaloDeployment:
  total_timesteps: !!float 3.5e5
