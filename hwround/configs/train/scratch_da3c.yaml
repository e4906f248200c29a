# D-A3C from scratch: no imitation, no init_from, no anchor; the paper's reward, observation and
# network. Learner-side options, each a documented deviation reported in studies/training_from_scratch/README.md:
#   pretraining         before RL, the untrained agent drives (random output states, held) and the features,
#                       the auxiliary head and the critic learn by regression (hwround.training.pretraining);
#                       the policy head is not trained: no action is ever a label;
#   algorithm.aux_coef  auxiliary targets: the shared features keep learning to predict the simulator's merge
#                       lag, conflict-zone occupancy and distances (hwround.task.auxiliary);
#   algorithm.hold      exploration consistent in time (a sampled output state is kept for 1-8 decisions);
#   algorithm.gae_lambda  TD(0.95) advantages from the critic instead of whole-episode returns.
# Train it again with
#   hwround train --config scratch_da3c --seed 0
name: scratch_da3c
description: D-A3C from scratch with feature pre-training, auxiliary targets, held exploration and GAE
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
pretraining:
  decisions: 24000
  hold: [1, 8]
  steps: 5000
level_mix: [low, medium, high]
frames: 2000000
seed: 0
checkpoint_every: 25000
evaluation:
  every: 100000
  episodes: 50
  levels: [medium]
