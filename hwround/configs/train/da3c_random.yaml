# D-A3C on procedurally varied roundabouts (3-6 legs, sizes, angles, curves), for the unseen campus roundabout
# of Table 2. Train it again with
#   hwround train --config da3c_random
name: da3c_random
description: D-A3C on 1,000 procedural roundabouts (the generalization model of Table 2)
algorithm:
  name: da3c
  learners: 2
  learning_rate: 1.0e-4
  gamma: 0.99
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
network:
  heads: []
task:
  scenario: random
level_mix: [low, medium, high]
scenario_seeds: 1000
frames: 1000000
seed: 0
checkpoint_every: 25000
evaluation:
  every: 50000
  episodes: 100
  levels: [medium]
