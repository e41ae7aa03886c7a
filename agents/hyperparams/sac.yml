# rl-baselines3-zoo layout: one entry per env id (rl_zoo3 accepts policy_kwargs as a mapping).
FlexArm-v0:
  n_timesteps: 150000
  policy: MlpPolicy
  learning_rate: 0.0003
  buffer_size: 300000
  batch_size: 256
  gamma: 0.995
  tau: 0.005
  learning_starts: 5000
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs:
    net_arch: [256, 256]

FlexArmResidual-v0:
  n_timesteps: 60000
  policy: MlpPolicy
  learning_rate: 0.0003
  buffer_size: 200000
  batch_size: 256
  gamma: 0.995
  tau: 0.005
  learning_starts: 2000
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs:
    net_arch: [256, 256]
