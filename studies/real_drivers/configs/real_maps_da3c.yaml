# D-A3C from scratch (the recipe of hwround/configs/train/scratch_da3c.yaml: feature pre-training, auxiliary
# targets, held exploration, GAE) trained on the geometry of three INTERACTION roundabouts beside the paper's
# training roundabout and procedural ones: the paper's "synthetic reconstruction of a real roundabout". The
# passives are the project's rule drivers at the maps' default levels (hwround/configs/map_defaults.yaml), not
# yet calibrated to the recordings. Needs a copy of the dataset ($HWROUND_INTERACTION); only the maps are read,
# never a track file. Train it with
#   hwround train --config studies/real_drivers/configs/real_maps_da3c.yaml --out out/real_drivers --seed 0
name: real_maps_da3c
description: D-A3C from scratch on train, SR, FT, EP and procedural roundabouts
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
scenario_mix: [interaction:SR, interaction:FT, interaction:EP, random]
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
