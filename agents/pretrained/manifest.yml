# Shipped agents: how each was produced. Reproduce with the command, then take the named
# checkpoint from the run folder and export it (agents.policies.export_for_shipping, which
# drops the optimizers' moment estimates). Selected with `flexarm select <run folder>`.
# Not shipped: TD3 (residual): it settles the step, but its torque alternates about +-10 N m
# every step to the end (torque_chatter 20 N m), a limit cycle no actuator should run.
- name: sac-residual
  algo: sac
  env_id: FlexArmResidual-v0
  file: sac_residual.zip
  command: flexarm train --algo sac --residual --seed 2 --timesteps 80000 --env-kwargs tip_weight=1.5 --name sac_residual_tip1.5_s2
  seed: 2
  timesteps: 80000
  checkpoint: model.zip (final, 80000 steps)
  train_wall_time_s: 1385.8
  note: trained with the tip-deflection weight 1.5 (default 0.5); evaluated on the default env
- name: sac
  algo: sac
  env_id: FlexArm-v0
  file: sac.zip
  command: flexarm train --algo sac --seed 1
  seed: 1
  timesteps: 150000
  checkpoint: best_model.zip (periodic evaluation at 140000 steps)
  train_wall_time_s: 2335.7
  note: from scratch on the default env
- name: ppo-residual
  algo: ppo
  env_id: FlexArmResidual-v0
  file: ppo_residual.zip
  command: flexarm train --algo ppo --residual --seed 1 --env-kwargs tip_weight=1.5 --name ppo_residual_tip1.5_s1
  seed: 1
  timesteps: 1000000
  checkpoint: best_model.zip (periodic evaluation at 60000 steps; later evaluations declined steadily)
  train_wall_time_s: 456.0
  note: trained with the tip-deflection weight 1.5 (default 0.5)
