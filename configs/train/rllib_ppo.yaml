# RLlib PPO for `python train.py --backend rllib` (tether_gym/training/rllib.py), one block per
# scenario (short names) on top of `default`; keys: tether_gym.training.rllib.RLLIB_KEYS
# (anything else is an error).  The values mirror configs/train/ppo.yaml's SB3 PPO, so the two
# backends train the same problem: 16 formations per runner, 8192 samples per update (16 x
# 512), minibatches of 256, 10 epochs, lr 3e-4, gamma 0.995, lambda 0.95, clip 0.2,
# [64, 64] networks.  Not tuned for RLlib: a starting point for sweeps.
default:
  total_timesteps: 3000000
  num_env_runners: 1          # a PPO trial reserves 1 + num_env_runners CPUs (2 cores here)
  num_envs_per_env_runner: 16
  train_batch_size_per_learner: 8192
  minibatch_size: 256
  num_epochs: 10
  lr: 0.0003
  gamma: 0.995
  lambda_: 0.95
  clip_param: 0.2
  entropy_coeff: 0.005        # as ppo.yaml's HaloRetrieval block (the floor pathology)
  vf_loss_coeff: 0.5
  grad_clip: 0.5
  fcnet_hiddens: [64, 64]
  checkpoint_every: 10
HaloRetrieval: {}
