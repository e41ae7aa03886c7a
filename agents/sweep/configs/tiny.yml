# The CI sweep: 2 algorithms x 2 seeds, a few hundred steps each (tests/agents/test_sweep.py).
name: tiny
algos: [sac, ppo]
seeds: [0, 1]
timesteps: 256
eval_freq: 128
hyperparams:
  sac: {learning_starts: 64, batch_size: 32, buffer_size: 1000, policy_kwargs: {net_arch: [32, 32]}}
  ppo: {n_envs: 2, n_steps: 64, batch_size: 64, n_epochs: 1, policy_kwargs: {net_arch: [32, 32]}}
cases: [nominal]
controllers: [composite]
bootstrap_samples: 200  # the intervals' resamples: enough for a test
