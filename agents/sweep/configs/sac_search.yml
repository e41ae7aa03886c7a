# A hyperparameter search (Ray Tune's OptunaSearch, TPE): 12 SAC configurations, each trained on
# seeds 0 and 1 and scored by the median return over them. About 12 x 2 x 20k steps: 2.2 CPU-hours
# here; run it on a cluster (--address) or let it run overnight.
name: sac_search
algos: [sac]
seeds: [0, 1]
timesteps: 20000
eval_freq: 5000
hyperparams:
  sac:
    learning_rate: {loguniform: [0.0001, 0.001]}
    gamma: {uniform: [0.98, 0.999]}
    batch_size: {choice: [128, 256]}
    learning_starts: 2000
search: {algorithm: optuna, num_samples: 12, metric: return, mode: max, seed: 0}
cases: [nominal, targets]
controllers: [composite, zvd]
