# The bar's sweep: 2 algorithms x 3 seeds at a small budget, from scratch on FlexArm-v0.
# About 6 min on 2 cores (make sweep): the table shows the spread over seeds, not good agents.
name: smoke
algos: [sac, td3]
seeds: [0, 1, 2]
env_ids: [FlexArm-v0]
timesteps: 3000
eval_freq: 500
hyperparams:
  sac: {learning_starts: 500, batch_size: 128, buffer_size: 10000}
  td3: {learning_starts: 500, batch_size: 128, buffer_size: 10000}
cases: [nominal, targets]
controllers: [composite, zvd]
