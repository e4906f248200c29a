# D-A3C on the training roundabout whose warm start reads the active's aggressiveness: the gap:3 warm start
# (models/train_warm_start.zip) imitates gap:4,2, critical-gap acceptance whose critical gap is the active's style
# (4 s at aggressiveness 0, 2 s at 1: gap:2 crashes more often than gap:4, so
# bold actives trade safety for time as the paper's reward asks, crash cost -beta - gamma * alpha), then D-A3C
# refines it anchored to that imitation (KL, as da3c_train_anchored). gap:3 ignores the aggressiveness input, so
# an agent imitating it cannot show the paper's aggressiveness figure. Train it again with
#   hwround train --config studies/imitation_warm_start/configs/da3c_train_styled.yaml --out runs
name: da3c_train_styled
description: D-A3C on train from an aggressiveness-styled gap imitation (gap:4,2), anchored to it (KL), gamma 0.998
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
  scenario: train
level_mix: [low, medium, high]
init_from: models/train_warm_start.zip
imitation:
  teacher: gap:4,2
  decisions: 10000
  dagger_rounds: 3
  dagger_decisions: 10000
  epochs: 3
  seed: 31
frames: 150000
seed: 0
checkpoint_every: 25000
evaluation:
  every: 25000
  episodes: 100
  levels: [medium]
