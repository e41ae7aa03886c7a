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

# The two-link arm (issue 14): 800-step episodes (8 s at 10 ms); from scratch and residual on composite control.
FlexArm2-v0:
  n_timesteps: 100000
  policy: MlpPolicy
  learning_rate: 0.0003
  buffer_size: 200000
  batch_size: 256
  gamma: 0.995
  tau: 0.005
  learning_starts: 5000
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs:
    net_arch: [256, 256]

FlexArm2Residual-v1:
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
  ent_coef: auto_0.01
  policy_kwargs:
    net_arch: [256, 256]

# The three-link arm: 1000-step episodes (10 s at 10 ms); the two-link arm's settings (not tuned).
FlexArm3-v0:
  n_timesteps: 100000
  policy: MlpPolicy
  learning_rate: 0.0003
  buffer_size: 200000
  batch_size: 256
  gamma: 0.995
  tau: 0.005
  learning_starts: 5000
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs:
    net_arch: [256, 256]

FlexArm3Residual-v1:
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
  ent_coef: auto_0.01
  policy_kwargs:
    net_arch: [256, 256]
