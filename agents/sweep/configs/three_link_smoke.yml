# The three-link arm (FlexArm3-v0) through the whole sweep pipeline at a smoke budget: SAC from
# scratch and residual on composite control, one seed each, 3000 steps (three episodes of 1000
# steps), evaluated on the nominal (45, 30, 30) degree move next to the chain controllers. It
# shows the pipeline runs unchanged on the new arm; it trains nothing worth shipping.
name: three_link_smoke
algos: [sac]
seeds: [0]
env_ids: [FlexArm3-v0, FlexArm3Residual-v1]
timesteps: 3000
eval_freq: 1000
hyperparams:
  sac: {learning_starts: 500, batch_size: 128, buffer_size: 10000}
cases: [three_link]
controllers: [three_link_pd, three_link_fl, three_link_composite]
