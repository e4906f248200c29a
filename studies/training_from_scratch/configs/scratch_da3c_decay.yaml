# D-A3C from scratch, the recipe of scratch_da3c with one change: the learning rate decays linearly from
# 3e-4 to 0 over the frame budget (algorithm.linear_decay). It tests whether late updates of full size are
# what makes the evaluations fall after their best (studies/training_from_scratch/README.md, 'fall') and what
# keeps crashes at high traffic; periodic evaluations of 100 episodes (not 50) so that a fall of 0.05
# stands out of their noise. Every other option as in scratch_da3c.yaml:
#   pretraining, algorithm.aux_coef, algorithm.hold, algorithm.gae_lambda (see there).
# Train it again with
#   hwround train --config studies/training_from_scratch/configs/scratch_da3c_decay.yaml --seed 0
name: scratch_da3c_decay
description: scratch_da3c with the learning rate decaying linearly to 0 over the budget
algorithm:
  name: da3c
  learners: 2
  learning_rate: 3.0e-4
  linear_decay: true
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
  episodes: 100
  levels: [medium]
