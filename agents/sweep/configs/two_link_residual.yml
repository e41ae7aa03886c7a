# Issue 14, second sweep: the residual agent as the task-family sweep found it works best
# (docs/family_agents.md): a correction of at most 10 % of each torque range that pays for itself
# (residual_weight 0.02), twice the budget of two_link.yml (60k steps), 3 seeds. The first sweep
# (two_link.yml: 25 %, no cost, 30k steps) degraded composite control on every seed.
name: two_link_residual
algos: [sac]
seeds: [0, 1, 2]
env_ids: [FlexArm2Residual-v1]
eval_freq: 10000
env_kwargs:
  target_range: [[-1.5707963267948966, 1.5707963267948966], [-1.5707963267948966, 1.5707963267948966]]
  residual_bound: 0.1
  residual_weight: 0.02
hyperparams:
  sac: {n_timesteps: 60000}
cases: [two_link, two_link_goals]
controllers: [two_link_pd, two_link_fl, two_link_composite]
