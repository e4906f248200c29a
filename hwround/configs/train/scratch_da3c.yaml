# D-A3C from scratch (issue 26): no imitation, no init_from, no anchor; the paper's reward, observation and
# network. Two learner-side options, each a documented deviation measured with and without it in
# results/training_from_scratch.md:
#   algorithm.hold      exploration consistent in time (a sampled output state is kept for 1-8 decisions);
#   algorithm.aux_coef  auxiliary targets: the shared features also learn to predict the simulator's merge lag,
#                       conflict-zone occupancy and distances (hwround.task.auxiliary), never the action.
# Train it again with
#   hwround train --config scratch_da3c --seed 0
name: scratch_da3c
description: D-A3C from scratch with held exploration and auxiliary feature targets
algorithm:
  name: da3c
  learners: 2
  learning_rate: 3.0e-4
  gamma: 0.99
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
level_mix: [low, medium, high]
frames: 2000000
seed: 0
checkpoint_every: 25000
evaluation:
  every: 50000
  episodes: 50
  levels: [medium]
