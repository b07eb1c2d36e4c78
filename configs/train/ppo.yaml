# PPO from scratch (no controller underneath) for `python train.py --algo ppo` (the default
# algorithm), one block per scenario (short names: HaloDeployment, HaloRetrieval,
# HaloStationkeeping, L2StaticReconfiguration, Formation) on top of `default`.  Keys:
# train.py's own (total_timesteps, n_envs, policy, norm_obs, norm_reward, clip_obs,
# checkpoint_freq, keep_checkpoints, n_eval_episodes, eval_seed, val_freq, val_episodes,
# val_seed, save_best, residual, residual_scale, device, env_overrides, train_reward) and
# the arguments of SB3's PPO constructor; anything else is an error.  Read with yaml.safe_load: numbers with an exponent need a dot or the !!float
# tag (YAML 1.1 reads a bare 3e-4 as a string).  The residual agents on the classical controller are
# configs/train/ppo_residual.yaml.
#
# Sources: "SB3" = the PPO constructor's default in stable-baselines3 2.9; "zoo" =
# rl-baselines3-zoo hyperparams/ppo.yml, its continuous-control (pybullet/MuJoCo) entries;
# "here" = measured or reasoned on this project's envs (episodes of 360-460 control steps).
# Tuning used the validation seeds 5000-5031 only (val_seed); the README's numbers are on the
# held-out 10000-10099.  What was tried is under each block.
#
# The v1 recipes of HaloStationkeeping, L2StaticReconfiguration and HaloDeployment trained
# through agent-side action maps (training keys action_frame, reel_action, reel_frame and
# their parameters), which were removed: the v2 tasks shape their actions in the env.  Those
# blocks keep their other settings but no longer reproduce their agents or the benchmark's
# runs (results/benchmark/runs/); the tasks' v2 recipe is configs/train/ppo_v2.yaml.
default:
  total_timesteps: !!float 1e7
  n_envs: 16                # zoo (pybullet: 16); SB3VecEnv steps all 16 in one compiled call
  policy: MlpPolicy
  norm_obs: true            # zoo: normalize: true for every continuous-control entry; here
                            # the halo and mode components are ~0.03 before normalisation
  norm_reward: true         # zoo, as above; here the per-step shaping is ~1e-3
  learning_rate: !!float 3e-4   # SB3
  n_steps: 512              # zoo (pybullet: 512); 512 > 460, a whole episode per env and rollout
  batch_size: 256           # here: 16 x 512 = 8192 samples in 32 minibatches (zoo: 64..256)
  n_epochs: 10              # SB3
  gamma: 0.995              # here: 1/(1-gamma) = 200 steps, ~half an episode (SB3: 0.99); the
                            # halo's unstable mode e-folds in 24.5 steps, the schedule in ~100
  gae_lambda: 0.95          # SB3
  clip_range: 0.2           # SB3
  ent_coef: 0.0             # SB3, zoo
  vf_coef: 0.5              # SB3, zoo
  max_grad_norm: 0.5        # SB3, zoo
  policy_kwargs:
    net_arch: [64, 64]      # SB3 (pi and vf each [64, 64])
    log_std_init: -1.0      # here: std 0.37; SB3's 0 (std 1) saturates the [-1, 1] actions;
                            # zoo uses -2 on pybullet
  checkpoint_freq: 1000000  # here: a checkpoint every 3-8 min
  n_eval_episodes: 100      # the held-out evaluation after training (seeds 10000-10099)
  val_freq: 250000          # here: the learning curve, 32 validation episodes per point (~2 %
                            # of the training time)
  val_episodes: 32
  save_best: true           # zoo's best_model: the model of the best validation point (seeds
                            # 5000-5031) is kept and evaluated on the held-out seeds beside the
                            # final one (the validation curves swing by 10-30 points between
                            # points, results/benchmark/runs/*/logs/validation.csv)
  residual: none

HaloRetrieval:
  # (`python train.py` trained this task until the project frame made station-keeping the
  # task where learning from scratch goes furthest.)
  # Retrieval steps are the dearest (the spin reaches ~3000 n): 1,300-2,500 env-steps/s here
  # with another training on the other core, so 4e6 steps is ~28-50 minutes (2,381 env-steps/s
  # measured with one other training, ~28 min plus validation; 45 min with two others).
  total_timesteps: !!float 4e6  # here: with the tracking below, seed 0 had 76 % held-out at
                                # 3e6 and 93 % at 4e6 (its validation rate 84 % -> 94-100 %)
  ent_coef: 0.005           # here: with 0 (SB3, zoo) the reel std collapsed to 0.05-0.08 by
                            # 2e6 steps and one tether stayed at the 45 m floor, 5 m short of
                            # the 50 m target, in every validation episode (0 % success in 3.2e6
                            # steps, and 0 % with gamma 0.999 in 2.6e6): at the floor any reel-in
                            # command does the same, so nothing told the policy to reel out.  A
                            # small entropy bonus keeps the std up: first validation successes at
                            # 1.25e6 steps (results/scouting/s6/).
  train_reward:
    quality_budget: 5.0     # here: the per-step terms worth half the success bonus, in
    length_weight: 1.0      # training only, with the schedule error weighted 5x the other
                            # badnesses (~40 % of them): the agents of the block before parked a
                            # tether on the 45 m floor ~20 days early and missed the 1 m final
                            # tolerance by 1-4 m, which the per-step terms at the task's 0.5
                            # hardly priced.  Seeds 0 and 1: 28 % and 0 % held-out with the block
                            # before, 76 % and 9 % (best validation model 24 %) with this at
                            # 3e6 steps (results/scouting/s14/)
HaloStationkeeping:
  # `python train.py --scenario HaloStationkeeping`.  The v1 recipe with the agent-side maps
  # (action_frame: project, reel_action: delta: 95 +- 8 % held-out over three seeds,
  # results/benchmark/runs/) was removed with the maps; this block is that recipe without
  # them, not trained since.  The task's v2 recipe is configs/train/ppo_v2.yaml.  The numbers
  # below are the recipe's with the maps.
  total_timesteps: !!float 1e7  # here: ~8,000 env-steps/s with another run on the other
                                # core, so about 21 minutes; the benchmark's three runs took
                                # 27-33 min with three or four trainings on the 2 cores (the
                                # issue's ~30-minute budget); seed 1's validation rate was
                                # still rising at 7e6 (s12/)
  target_kl: 0.03           # here: late updates reached approx. KL 0.1-0.35 without it (s11/)
  train_reward:
    potential_budget: 1.0   # here: 10x the task's shaping, in training only (validation and
                            # held-out use the task's reward): seed 1 went from 0 % (7e6
                            # steps, the committed block before) to 32 % held-out with
                            # target_kl and the rate-change reels (s12/)
  use_sde: true             # zoo (pybullet PPO): state-dependent exploration; here it learned
  sde_sample_freq: 4        # the station-keeping where plain Gaussian noise did not (s8/)
  policy_kwargs:
    net_arch: [64, 64]      # SB3
    log_std_init: -2.0      # zoo (pybullet PPO with gSDE)
    ortho_init: false       # zoo (pybullet PPO with gSDE)
  # tried on top (seed 0, s11/, stopped at 3.75e6 steps): learning_rate lin_3e-4, with and
  # without train_reward {potential_budget: 2, final_length_budget: 3}: no validation
  # success by 3.75e6 steps in either, where the constant rate had 44-66 % from 3.5e6

L2StaticReconfiguration:
  # The v1 recipe with the agent-side maps (action_frame: project, reel_frame: modes with
  # reel_differential_scale: 0.1) was removed with the maps; this block is that recipe
  # without them, not trained since.  The task's v2 recipe is configs/train/ppo_v2.yaml.
  # The numbers below are the recipe's with the maps.
  # here (results/scouting/s16/): seed 0 of this block, 89 % held-out for its best validation
  # model (4.5e6 steps), 53 % for the final one; every earlier block had 0-4 %.  Three
  # changes made it: the env's own rate
  # commands (the rate-change map's random walk lost the spacing even with common reels,
  # s16/l2_noise_spacing.md), reels in modes, and a 2 km length scale in training.
  total_timesteps: !!float 6e6  # here: the benchmark's runs 22-24 min with two or three jobs
                                # on the 2 cores; the lin_3e-4 runs (s18/) 42-53 min with one
                                # to four other jobs
  # tried (s18/): learning_rate lin_3e-4 (the zoo's linear decay to 0). Seed 0: validation
  # 91-100 % from 4.75e6 to 5.5e6 steps, best validation model 98 % held-out (the agent
  # shipped until the maps were removed); seeds 1 and 2: 0 %, the 50 km waypoint
  # missed on 32/32 at every point (the decay freezes a policy that has not found it by
  # ~4e6 steps). Kept the constant rate: 83 +- 5 % over three seeds against 33 +- 57 %.
  ent_coef: 0.005           # here: as on HaloRetrieval, keeps the reel std from collapsing
  train_reward:             # in training only; validation and held-out use the task's reward
    length_scale_m: 2000.0  # here: 10x the task's 200 m; 20 km (needed through the rate-change
                            # map to reach 50 km) left the final 10 km missed by a median
                            # 0.84 km; 2 km, once timid through that map (s12), is not here
    quality_budget: 5.0     # here: per-step schedule tracking worth half the success bonus,
    length_weight: 1.0      # the schedule error weighted 5x (HaloRetrieval's block, s13/)
    potential_budget: 1.0   # here: 10x the task's shaping (as on HaloStationkeeping)
    waypoint_budget: 3.0    # here: the closeness to the 50 km waypoint, paid on the step the
                            # criterion checks it (s13/: it moved the waypoint to 48-51 km)
  policy_kwargs:
    net_arch: [64, 64]      # SB3
    log_std_init: -1.0      # the default block's

HaloDeployment:
  # The v1 recipe with the agent-side maps (action_frame: reels, reel_action: paced with
  # reel_in_pace: 0.5, reel_frame: modes with reel_differential_scale: 0.1) was removed with
  # the maps; this block is that recipe without them, not trained since.  The task's v2
  # recipe is configs/train/ppo_v2.yaml.  The numbers below are the recipe's with the maps.
  # here (results/scouting/s17/): the block before (rate commands, the env's frame) ended on
  # the 10 m floor, 0 % over three seeds (results/scouting/benchmark_deploy_before_reels/).
  # Seed 0 of this block's settings (deploy_paced_reels.yaml, stopped and resumed): 2 %
  # held-out at 7e6 steps, validation 12-31 % from 1e7.  The benchmark's seed 0 of this
  # block: 57 % held-out at 1.2e7 (results/benchmark/runs/).
  total_timesteps: !!float 1.2e7  # here: ~4,800 env-steps/s with one other training, so
                                  # ~42 min; the benchmark's runs took 54, 54 and 98 min with
                                  # two to four jobs on the 2 cores (over the issue's ~30-minute
                                  # budget; at 7e6 steps the scouting run had 2 %)
  ent_coef: 0.005           # here: as on HaloRetrieval and L2StaticReconfiguration
  train_reward:             # in training only; validation and held-out use the task's reward
    length_scale_m: 100.0   # here: 10x the task's 10 m, as 2 km is on the static task
    quality_budget: 5.0     # here: per-step schedule tracking worth half the success bonus,
    length_weight: 1.0      # the schedule error weighted 5x (HaloRetrieval's block)
    potential_budget: 1.0   # here: 10x the task's shaping (as on HaloStationkeeping)
  policy_kwargs:
    net_arch: [64, 64]      # SB3
    log_std_init: -1.0      # the default block's
