# rl-baselines3-zoo layout: one entry per env id.
FlexArm-v0:
  n_timesteps: 10000000
  policy: MlpPolicy
  vec_env: batched
  n_envs: 64
  n_steps: 256
  batch_size: 2048
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_0.0003
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch: [128, 128]
    log_std_init: -1.0
    activation_fn: tanh

FlexArmResidual-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 8
  n_steps: 600
  batch_size: 400
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_0.0003
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch: [128, 128]
    log_std_init: -2.0
    activation_fn: tanh
