# The generalization model of Table 2 (models/random_da3c_anchored.zip): the training roundabout's warm start
# (models/train_warm_start.zip) imitates gap:3 on 1,000 procedural roundabouts (3-6 legs, radii, angles, bends),
# behaviour cloning then DAgger, and D-A3C refines it there, anchored to that imitation (KL, as
# da3c_train_anchored). Evaluated during training on procedural roundabouts only; campus stays unseen until
# Table 2. Train it again with
#   hwround train --config studies/imitation_warm_start/configs/da3c_random_anchored.yaml --out runs
name: da3c_random_anchored
description: D-A3C on 1,000 procedural roundabouts from a gap:3 imitation there, anchored to it (KL), gamma 0.998
algorithm:
  name: da3c
  learners: 2            # one per core of the 2-core machines this project trains on
  learning_rate: 3.0e-5
  gamma: 0.998           # as da3c_train_anchored
  ent_coef: 0.001
  vf_coef: 0.5
  max_grad_norm: 0.5
  anchor_coef: 1.0
network:
  heads: []              # linear policy and value heads on the shared features (A3C's network)
task:
  scenario: random
level_mix: [low, medium, high]
scenario_seeds: 1000
init_from: models/train_warm_start.zip
imitation:
  teacher: gap:3
  decisions: 10000
  dagger_rounds: 2       # the train warm start already reads the traffic: two rounds label its new mistakes
  dagger_decisions: 10000
  epochs: 3
  seed: 21
frames: 100000
seed: 0
checkpoint_every: 25000
evaluation:
  every: 25000
  episodes: 100
  levels: [medium]
