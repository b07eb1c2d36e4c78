# SAC settings for `python train.py --algo sac`, one block per scenario (short names:
# HaloDeployment, HaloRetrieval, HaloStationkeeping, L2StaticReconfiguration, Formation) on top
# of `default`.  Keys: train.py's own (total_timesteps, n_envs, policy, norm_obs,
# norm_reward, clip_obs, checkpoint_freq, keep_checkpoints, checkpoint_replay_buffer,
# n_eval_episodes, eval_seed, val_freq, val_episodes, val_seed, save_best, residual,
# residual_scale, device, env_overrides, train_reward) and the arguments of SB3's SAC
# constructor; anything else is an error.  Read with yaml.safe_load: numbers with an exponent
# need a dot or the !!float tag.
#
# Sources: "SB3" = the SAC constructor's default in stable-baselines3 2.9; "zoo" =
# rl-baselines3-zoo hyperparams/sac.yml, its tuned pybullet entries (HalfCheetahBulletEnv-v0
# and the envs that inherit from it); "here" = measured or reasoned on this project's envs
# (episodes of 460 one-day steps).
default:
  total_timesteps: !!float 1e6
  n_envs: 4                 # here: off-policy cost is the gradient steps, not the env
  policy: MlpPolicy
  norm_obs: true            # here (zoo: none): the halo and mode components are ~0.03 before
                            # normalisation, the same as for PPO
  norm_reward: true         # here (zoo: none): the per-step shaping is ~1e-3, so without it
                            # the automatic entropy term swamps the reward
  learning_rate: !!float 7.3e-4  # zoo
  buffer_size: 300000       # zoo
  learning_starts: 10000    # zoo
  batch_size: 256           # zoo, SB3
  tau: 0.02                 # zoo
  gamma: 0.995              # here: 1/(1-gamma) = 200 steps, ~half an episode (zoo: 0.98)
  train_freq: 8             # zoo: every 8 steps of each env, so 32 transitions with 4 envs
  gradient_steps: 8         # here: 1 per 4 transitions (zoo: 1 per 1); the env is cheap and the
                            # gradient steps are the cost (59 steps/s at 1 per 1)
  ent_coef: auto            # zoo, SB3
  use_sde: true             # zoo
  policy_kwargs:
    net_arch: [256, 256]    # SB3 (zoo: [400, 300])
    log_std_init: -3.0      # zoo
  checkpoint_freq: 50000    # here: ~a checkpoint every few minutes
  n_eval_episodes: 100      # the held-out evaluation after training
  val_freq: 50000           # the learning curve (32 validation episodes per point)
  val_episodes: 32
  save_best: true           # zoo's best_model: the model of the best validation point (seeds
                            # 5000-5031) is kept and evaluated on the held-out seeds beside the
                            # final one (the validation curves swing by 10-30 points between
                            # points, results/benchmark/runs/*/logs/validation.csv)
  residual: none

HaloStationkeeping:
  # One scouting run from scratch in the env's frame (seed 0, validation seeds 5000-5031): 0 %
  # at 1.5e5 steps after 13 min (~200 env-steps/s with two other jobs on the machine), the
  # orbit not yet held (31/32 episodes beyond 1000 km); stopped for the PPO runs.
  total_timesteps: !!float 5e5
  # The benchmark's SAC runs (results/benchmark/runs/) took PPO's agent-side maps
  # (action_frame: project, reel_action: delta): 0 % held-out on every seed (the scouting
  # run, results/scouting/s14/: every episode slack at ~58 days).  The maps were removed; this
  # block is that recipe without them, not trained since.  The task's v2 recipe is
  # configs/train/sac_v2.yaml.
  train_reward:
    potential_budget: 1.0   # here: 10x the task's shaping, in training only

HaloRetrieval:
  # The benchmark's runs (results/benchmark/runs/): seed 0, 4e5 steps in 39 min (172
  # env-steps/s, with one or two PPO trainings on the machine), 0 % held-out: like PPO with
  # ent_coef 0 it parks one tether at the 45 m floor (final length error 5.0 m, 1 m
  # tolerance); the orbit is held (validation return 0.42-0.44 from 3.5e5 steps).  Seed 1:
  # 2 % held-out, 40 min; seed 2: 0 %, 38 min with one other SAC run (final length 6.6 m off).
  total_timesteps: !!float 4e5

HaloDeployment:
  # Measured here (2 cores, load average ~2.8 from other work, torch with one thread): these
  # settings trained 12,000 steps (2,000 of them warm-up) in 43.3 s, 277 env-steps/s, so
  # 4.5e5 steps is ~27 minutes, as long as the default PPO run.  The benchmark's three runs
  # took 42-60 min with two or three jobs on the 2 cores (0 % on each).
  total_timesteps: !!float 4.5e5

L2StaticReconfiguration:
  # here: the same ~30-minute budget as HaloDeployment (the static task's env step costs about
  # the same; SAC's cost is the gradient steps, 8 per 32 transitions).  The benchmark's three
  # runs took 39-54 min with two or three jobs on the 2 cores (0 % on each).
  total_timesteps: !!float 4.5e5
