# D-A3C on the training roundabout from the imitation warm start (models/train_warm_start.zip, made by
# gap3_imitation_more), anchored to it: the loss gains anchor_coef * KL(pi_0 || pi) on the visited states
# (sb3_dA3C/common/losses.py). Without the anchor, D-A3C with the paper's reward took the warm start apart within
# 100,000 frames (studies/imitation_warm_start/README.md#training_warm_start): sampled output states that leave Permitted pay r_indecision at
# every flip, so the gradient pushes towards always-Permitted. The paper's reward, task and network; every
# traffic level mixed. Train it again (one folder per seed) with
#   hwround train --config studies/imitation_warm_start/configs/da3c_train_anchored.yaml --seed 0 --out runs
name: da3c_train_anchored
description: D-A3C on train from the gap:3 imitation, anchored to it (KL), gamma 0.998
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
level_mix: [low, medium, high]
init_from: models/train_warm_start.zip
frames: 200000
seed: 0
checkpoint_every: 25000
evaluation:
  every: 25000
  episodes: 100
  levels: [medium]
