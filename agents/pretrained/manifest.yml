# Shipped agents: how each was produced. Reproduce with the command, then take the named
# checkpoint from the run folder and export it (agents.policies.export_for_shipping, which
# drops the optimizers' moment estimates). Selected with `flexarm select <run folder>`.
# Not shipped: TD3 (residual): it settles the step, but its torque alternates about +-10 N m
# every step to the end (torque_chatter 20 N m), a limit cycle no actuator should run.
# The *-family agents come from the task-family sweeps (flexarm sweep agents/sweep/configs/
# family.yml, family_scratch.yml): one per family, the seed with the median nominal-step return
# over 5 seeds (flexarm ship), each with its model card.
- name: sac-residual
  algo: sac
  env_id: FlexArmResidual-v0
  file: sac_residual.zip
  command: flexarm train --algo sac --residual --seed 2 --timesteps 80000 --env-kwargs
    tip_weight=1.5 --name sac_residual_tip1.5_s2
  seed: 2
  timesteps: 80000
  checkpoint: model.zip (final, 80000 steps)
  train_wall_time_s: 1385.8
  note: trained with the tip-deflection weight 1.5 (default 0.5); evaluated on the
    default env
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
  command: flexarm train --algo ppo --residual --seed 1 --env-kwargs tip_weight=1.5
    --name ppo_residual_tip1.5_s1
  seed: 1
  timesteps: 1000000
  checkpoint: best_model.zip (periodic evaluation at 60000 steps; later evaluations
    declined steadily)
  train_wall_time_s: 456.0
  note: trained with the tip-deflection weight 1.5 (default 0.5)
- name: ppo-residual-family
  algo: ppo
  env_id: FlexArmResidual-v0
  file: ppo_residual_family.zip
  card: ppo_residual_family.md
  command: flexarm sweep agents/sweep/configs/family.yml (run ppo_residual_7598fd59_s1)
  seed: 1
  timesteps: 100800
  checkpoint: model.zip (final)
  train_wall_time_s: 70.9
  selected_by: median-return over seeds [0, 1, 2, 3, 4]
  nominal:
    settling_time: 0.58
    peak_tip_deflection: 0.04961968439360064
    return: -30.324726012097436
  note: trained on FlexArmResidual-v0 with the sweep's env kwargs (its card)
- name: sac-residual-family
  algo: sac
  env_id: FlexArmResidual-v0
  file: sac_residual_family.zip
  card: sac_residual_family.md
  command: flexarm sweep agents/sweep/configs/family.yml (run sac_residual_91a378a9_s2)
  seed: 2
  timesteps: 40000
  checkpoint: model.zip (final)
  train_wall_time_s: 492.9
  selected_by: median-return over seeds [0, 1, 2, 3, 4]
  nominal:
    settling_time: 0.995
    peak_tip_deflection: 0.06462983992018374
    return: -32.410625269410204
  note: trained on FlexArmResidual-v0 with the sweep's env kwargs (its card)
- name: td3-residual-family
  algo: td3
  env_id: FlexArmResidual-v0
  file: td3_residual_family.zip
  card: td3_residual_family.md
  command: flexarm sweep agents/sweep/configs/family.yml (run td3_residual_9bce900d_s2)
  seed: 2
  timesteps: 40000
  checkpoint: model.zip (final)
  train_wall_time_s: 302.4
  selected_by: median-return over seeds [0, 1, 2, 3, 4]
  nominal:
    settling_time: 1.12
    peak_tip_deflection: 0.054720931563655074
    return: -36.21626522246214
  note: trained on FlexArmResidual-v0 with the sweep's env kwargs (its card)
- name: ppo-scratch-family
  algo: ppo
  env_id: FlexArm-v0
  file: ppo_scratch_family.zip
  card: ppo_scratch_family.md
  command: flexarm sweep agents/sweep/configs/family_scratch.yml (run ppo_scratch_e8adcd11_s2)
  seed: 2
  timesteps: 1015808
  checkpoint: model.zip (final)
  train_wall_time_s: 141.0
  selected_by: median-return over seeds [0, 1, 2, 3, 4]
  nominal:
    settling_time: .inf
    peak_tip_deflection: 0.005968849822386957
    return: -146.37492692407136
  note: trained on FlexArm-v0 with the sweep's env kwargs (its card)
