# Version 2 of halo_retrieval: the same task, with actions an exploring agent cannot steer by
# themselves (docs/environments.md, "Actions that exploration cannot steer"): each reel action
# asks for a length relative to the task's schedule (action 0: the scheduled length); the env's
# station-keeping loop holds the halo, and the thrust action is ignored.
base: halo_retrieval
name: halo_retrieval_v2
description: "retrieve 500 m -> 50 m on the schedule of Eq. 27, keeping plane and spacing; v2: reels relative to the schedule, halo held by the env, line thrust"
actuators:
  reel_command: schedule
  reel_target_span: 1.25   # the scheduled length x (1 + 0.25 a): 2 % of the length is 0.08 in action, and the 15-day servo passes ~0.18 of an action's noise to the length; the controller with action noise of std 0.3 still wins 62 % (1.5: 19 % at 0.2)
  reel_target_scale: linear
  reel_target_time_days: 15.0
  thrust_frame: tether_line
  thrust_command: hold               # the env's periodic LQR holds the centre of mass on the reference
  thrust_residual_share: 0.0         # the thrust action is ignored: random thrust of even 10 % loses the deployment's halo
  governor_reel_in_pace: 0.5         # a reel-in speeds up at most at half the tension's pace
physics:
  # the retrieval spins up 100x (30 n -> ~3,000 n at 50 m), so its steps cost the most.  At rtol 1e-8
  # what the success criterion reads stays within 1 % of each tolerance, the spin within 1e-3 relative
  # and the return within 1e-4 of the success bonus of DOP853 at rtol 1e-12, under held, saturated and
  # correlated actions (tests/envs/test_integration_budget.py); the speed: results/benchmark/training_speed_v2.md
  rtol: 1.0e-8
  atol: 1.0e-11
