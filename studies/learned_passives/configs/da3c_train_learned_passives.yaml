# D-A3C against learned passives (the cross table of docs/learned_passives.md): the shipped agent's recipe
# (da3c_train_anchored: from the gap:3 imitation warm start, anchored to it, gamma 0.998) with every passive
# driven by the shared learned policy passives_learned (made by passives_train). Train it with
#   hwround train --config studies/learned_passives/configs/da3c_train_learned_passives.yaml --out runs
name: da3c_train_learned_passives
description: D-A3C on train against learned passives (passives_learned), from the gap:3 imitation, anchored
algorithm:
  name: da3c
  learners: 2            # one per core of the 2-core machines this project trains on
  learning_rate: 3.0e-5
  gamma: 0.998           # a 3 s wait costs 3 % of a reach (14 % at 0.99): going early is not worth a crash
  ent_coef: 0.001
  vf_coef: 0.5
  max_grad_norm: 0.5
  anchor_coef: 1.0
network:
  heads: []              # linear policy and value heads on the shared features (A3C's network)
task:
  scenario: train
  drivers:
    policy: learned
    learned:
      model: passives_learned
level_mix: [low, medium, high]
init_from: models/train_warm_start.zip
frames: 150000
seed: 0
checkpoint_every: 25000
evaluation:
  every: 25000
  episodes: 100
  levels: [medium]
