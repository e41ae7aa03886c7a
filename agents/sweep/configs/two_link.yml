# Issue 14: SAC on the two-link arm (FlexArm2-v0), from scratch and residual on composite control,
# 3 seeds each. The task: from rest at (0, 0) to a target drawn in +-90 deg for both joints
# (FlexArm2Goals-v0's draw, target_range), evaluated on the nominal (90, 45) deg move and six
# fixed goals, next to the classical controllers. The residual agent corrects the composite
# controller by at most 25 % of each torque range and pays for its correction (residual_weight).
# Budget sized to one 2-core session: 30k steps each (about 38 episodes of 800 steps).
name: two_link
algos: [sac]
seeds: [0, 1, 2]
env_ids: [FlexArm2-v0, FlexArm2Residual-v1]
eval_freq: 5000
env_kwargs:
  target_range: [[-1.5707963267948966, 1.5707963267948966], [-1.5707963267948966, 1.5707963267948966]]
hyperparams:
  sac: {n_timesteps: 30000}
cases: [two_link, two_link_goals]
controllers: [two_link_pd, two_link_fl, two_link_composite]
