# The comparison RL users ask for: SAC, TD3 and PPO, from scratch and residual on composite
# control, 5 seeds each (30 runs). SAC and TD3 at the hyperparameter files' budgets (150k steps
# from scratch, 60k residual); PPO capped at 300k (its file says 10M from scratch). From the
# single-seed runs' rates here, about 13 CPU-hours: for a cluster (--address HEAD:6379).
name: seeds
algos: [sac, td3, ppo]
seeds: [0, 1, 2, 3, 4]
env_ids: [FlexArm-v0, FlexArmResidual-v0]
eval_freq: 10000
hyperparams:
  ppo: {n_timesteps: 300000}
cases: [nominal, payload, targets]
controllers: [composite, zvd, time_optimal]
