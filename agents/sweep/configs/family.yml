# Issue 13: residual agents on the task family, 5 seeds per algorithm (SAC, TD3, PPO).
# Base: the best classical controller, the tracked minimum-time slew (time_optimal: 0.56 s on
# the nominal step, every target and payload within 0.8 s). It solves a plan per slew, so the
# family's slews are a grid, 15 to 180 deg by 15 (both signs: 24 slews), from a start anywhere
# in +-180 deg, payload 0-0.3 kg, four modes simulated and two observed (domain randomisation
# over the payload and unmodelled dynamics). The agent corrects by at most 10 % of the torque
# range (residual_bound 0.1: +-2 N m), sees the base's torque and the time (observe_base),
# pays for its own correction (residual_weight) and for changing it (action_rate_weight); SAC
# starts its entropy coefficient at 0.01, not 1 (the rewards are about 0.05 a step). Pilots
# without these degraded the base within 15k steps (docs/family_agents.md).
# Budgets sized to one 2-core session (about 60 min): SAC and TD3 40k steps, PPO 100k.
# Rule fixed before the sweep (flexarm ship): each family ships the seed whose nominal-step
# return is the median over its seeds (the typical seed, not the best); evaluated: the final model.
name: family
algos: [sac, td3, ppo]
seeds: [0, 1, 2, 3, 4]
env_ids: [FlexArmResidual-v0]
eval_freq: 5000
env_kwargs:
  base: time_optimal
  residual_bound: 0.1
  observe_base: true
  residual_weight: 0.02
  action_rate_weight: 0.02
  step_values: [0.2617993877991494, 0.5235987755982988, 0.7853981633974483, 1.0471975511965976, 1.3089969389957472, 1.5707963267948966, 1.8325957145940461, 2.0943951023931953, 2.356194490192345, 2.6179938779914944,
    2.8797932657906435, 3.141592653589793]
  step_sign: either
  initial_angle_range: [-3.141592653589793, 3.141592653589793]
  payload_mass_range: [0.0, 0.3]
  n_modes: 4
  observed_modes: 2
hyperparams:
  sac: {n_timesteps: 40000, ent_coef: auto_0.01}
  td3: {n_timesteps: 40000}
  ppo: {n_timesteps: 100000}
cases: [nominal, payload, targets, unmodelled]
controllers: [composite, zvd, time_optimal]
