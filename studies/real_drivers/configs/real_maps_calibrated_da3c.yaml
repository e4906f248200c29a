# The recipe of real_maps_da3c.yaml on the same roundabouts, with SR, FT and EP's passives calibrated to their
# development recordings (studies/real_drivers/scenarios/*_calibrated.yaml, written by
# `python -m studies.real_drivers.calibrate`); train and the procedural roundabouts keep the project's drivers.
# Needs a copy of the dataset ($HWROUND_INTERACTION); only the maps are read. Train it with
#   hwround train --config studies/real_drivers/configs/real_maps_calibrated_da3c.yaml --out out/real_drivers --seed 0
name: real_maps_calibrated_da3c
description: D-A3C from scratch on train, procedural roundabouts and SR, FT, EP with passives calibrated to their recordings
algorithm:
  name: da3c
  learners: 2
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
  aux_coef: 1.0
  hold: [1, 8]
network:
  heads: []
task:
  scenario: train
  auxiliary_targets:
    enabled: true
scenario_mix:
  - studies/real_drivers/scenarios/SR_calibrated.yaml
  - studies/real_drivers/scenarios/FT_calibrated.yaml
  - studies/real_drivers/scenarios/EP_calibrated.yaml
  - random
scenario_seeds: 200
pretraining:
  decisions: 24000
  hold: [1, 8]
  steps: 5000
level_mix: [low, medium, high]
frames: 1200000
seed: 0
checkpoint_every: 25000
evaluation:
  every: 100000
  episodes: 50
  levels: [medium]
