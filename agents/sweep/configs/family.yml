# Issue 13, first sweep: residual agents on the task family, 5 seeds per algorithm.
# Training env: FlexArmResidual-v0 on the ZVD-shaped slew (the best classical base that is
# cheap for any target: time_optimal solves a plan per slew), slews of 15-180 deg either way
# from a start anywhere in +-180 deg, payload 0-0.3 kg, four modes simulated and two
# observed (domain randomisation over the payload and unmodelled modes), the agent's own
# step-to-step change penalised (action_rate_weight). Budgets sized to one 2-core session
# (about 80 min): SAC and TD3 50k steps, PPO 100k.
# Rule fixed before the sweep: each family ships the run whose nominal-step return is the
# median over its seeds (the typical seed, not the best); evaluated: the final model.
name: family
algos: [sac, td3, ppo]
seeds: [0, 1, 2, 3, 4]
env_ids: [FlexArmResidual-v0]
eval_freq: 5000
env_kwargs:
  base: zvd
  action_rate_weight: 0.02
  step_range: [0.2617993877991494, 3.141592653589793]
  step_sign: either
  initial_angle_range: [-3.141592653589793, 3.141592653589793]
  payload_mass_range: [0.0, 0.3]
  n_modes: 4
  observed_modes: 2
hyperparams:
  sac: {n_timesteps: 50000}
  td3: {n_timesteps: 50000}
  ppo: {n_timesteps: 100000}
cases: [nominal, payload, targets, unmodelled]
controllers: [composite, zvd, time_optimal]
