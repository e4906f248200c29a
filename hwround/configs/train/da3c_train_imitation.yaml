# D-A3C on the training roundabout after a warm start that imitates critical-gap acceptance (gap:3, which
# reads the simulator): a documented deviation from the paper (hwround/training/imitation.py says why).
# gap:3 rather than gap:5: a vehicle 3 s from the merge point (~25 m) is inside the 50 m view, one 5 s away
# often is not, so gap:5 asks for decisions the observation cannot explain (both rules' figures: the tables in
# studies/rule_comparison/README.md#table1_train).
# The paper's reward, task and network; every traffic level mixed. Train it again with
#   hwround train --config da3c_train_imitation
name: da3c_train_imitation
description: D-A3C on train, warm-started by imitating gap:3
algorithm:
  name: da3c
  learners: 2            # one per core of the 2-core machines this project trains on
  learning_rate: 3.0e-5  # small steps: keep what the warm start reads while the paper's reward refines it
  gamma: 0.99
  ent_coef: 0.001
  vf_coef: 0.5
  max_grad_norm: 0.5
network:
  heads: []              # linear policy and value heads on the shared features (A3C's network)
task:
  scenario: train
level_mix: [low, medium, high]
imitation:
  teacher: gap:3
  decisions: 20000
  dagger_rounds: 3       # cloning alone reached 0.54 at medium (time-overs 0.37): its own mistakes lead
  dagger_decisions: 10000  # to states the teacher never shows; DAgger labels those
  epochs: 2
frames: 600000
seed: 0
checkpoint_every: 25000
evaluation:
  every: 50000
  episodes: 100
  levels: [medium]
