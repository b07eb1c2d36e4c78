# One PPO recipe for the v2 tasks (`python train.py --config ppo_v2 --scenario
# halo_retrieval_v2`): the `default` block is shared, each task's block sets only
# total_timesteps.  The same settings as hyperparams/ppo.yml (RL Baselines3 Zoo's format), in
# train.py's keys.  Nothing agent-side: the v2 envs shape their actions themselves, and the
# observation is not normalised (the env scales it), so the saved model acts on gym.make(id)
# as PPO.load returns it.
#
# Sources: "SB3" = the PPO constructor's default in stable-baselines3 2.9; "zoo" =
# rl-baselines3-zoo hyperparams/ppo.yml, its continuous-control (pybullet/MuJoCo) entries;
# "here" = reasoned on this project's envs (episodes of 360-460 control steps).
default:
  total_timesteps: !!float 2e6
  n_envs: 16                # zoo (pybullet: 16)
  policy: MlpPolicy
  norm_obs: false           # here: the env scales its observation; a model then needs no
                            # VecNormalize file
  norm_reward: true         # zoo
  learning_rate: !!float 3e-4   # SB3
  n_steps: 512              # zoo (pybullet: 512); 16 x 512 = 8192 samples a rollout
  batch_size: 256           # zoo's range (64..256)
  n_epochs: 10              # SB3
  gamma: 0.995              # here: 1/(1-gamma) = 200 steps, about half an episode (SB3: 0.99)
  gae_lambda: 0.95          # SB3
  clip_range: 0.2           # SB3
  ent_coef: 0.0             # SB3, zoo
  vf_coef: 0.5              # SB3, zoo
  max_grad_norm: 0.5        # SB3, zoo
  policy_kwargs:
    net_arch: [64, 64]      # SB3
    log_std_init: -1.0      # here: std 0.37 (SB3's 0, std 1, saturates half the actions; zoo
                            # uses -2 on pybullet)
  checkpoint_freq: 500000
  n_eval_episodes: 100      # the held-out evaluation after training (seeds 10000-10099)
  val_freq: 250000          # the learning curve: 32 validation episodes (seeds 5000-5031)
  val_episodes: 32
  save_best: true
  residual: none

HaloRetrieval:
  total_timesteps: !!float 2e6
HaloStationkeeping:
  total_timesteps: !!float 1e6
L2StaticReconfiguration:
  total_timesteps: !!float 2e6
HaloDeployment:
  total_timesteps: !!float 4e6   # here: seed 0 went from 3 % of its validation episodes at
                                 # 7.5e5 steps to 50 % at 1e6
HaloReconfigurationFlat:
  total_timesteps: !!float 8e6   # here: the goal-conditioned task, flat observation, at ~3,900
                                 # env steps/s alone on this machine (~35 min; the goal's budget
                                 # is 60): at 3e6 seed 0 ended at 17 % held out (best model 31 %),
                                 # its final lengths 1.5-3x the tolerance off
