# Issue 13: agents from scratch on the task family, 5 seeds: PPO on the batched env (64 arms
# in one numba kernel, thousands of steps per second on one core), 1M steps each.
# Task: FlexArmTargetsUnmodelled-v0's (slews of 15-180 deg either way from a start in +-180
# deg, payload 0-0.3 kg, 4 modes simulated and 2 observed). SAC and TD3 from scratch need
# 150k steps to settle even the single nominal step (the README's single-seed runs): five
# seeds of each on the family do not fit a 2-core session and are not run here.
# Rule fixed before the sweep (flexarm ship): each family ships the seed whose nominal-step
# return is the median over its seeds; evaluated: the final model.
name: family_scratch
algos: [ppo]
seeds: [0, 1, 2, 3, 4]
env_ids: [FlexArm-v0]
eval_freq: 100000
env_kwargs:
  step_range: [0.2617993877991494, 3.141592653589793]
  step_sign: either
  initial_angle_range: [-3.141592653589793, 3.141592653589793]
  payload_mass_range: [0.0, 0.3]
  n_modes: 4
  observed_modes: 2
hyperparams:
  ppo: {n_timesteps: 1000000}
cases: [nominal, payload, targets, unmodelled]
controllers: [composite, zvd, time_optimal]
