# The generalization model's warm start: the train warm start (models/train_warm_start.zip) imitates gap:3 on
# 1,000 procedural roundabouts (3-6 legs, sizes, angles, curves): 10,000 decisions of gap:3, then 2 DAgger rounds
# of 10,000, 2 epochs each. The 2,000 frames of D-A3C at a learning rate of 1e-6 only close the run; its best.zip
# is the frame-0 network. Train it again with
#   hwround train --config gap3_imitation_random --out runs
name: gap3_imitation_random
description: imitation of gap:3 on procedural roundabouts, from the train warm start
algorithm:
  name: da3c
  learners: 2
  learning_rate: 1.0e-6
  gamma: 0.998
  ent_coef: 0.001
network:
  heads: []
task:
  scenario: random
level_mix: [low, medium, high]
scenario_seeds: 1000
init_from: models/train_warm_start.zip
imitation:
  teacher: gap:3
  decisions: 10000
  dagger_rounds: 2
  dagger_decisions: 10000
  epochs: 2
  seed: 21
frames: 2000
seed: 0
checkpoint_every: 25000
evaluation:
  every: 50000
  episodes: 100
  levels: [medium]
