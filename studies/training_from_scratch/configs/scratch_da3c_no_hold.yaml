# Ablation of scratch_da3c: its recipe without held exploration: each sampled output state is kept for one
# decision only (algorithm.hold [1, 1]), as in the paper.
# Every other option as in scratch_da3c.yaml. A budget of 400,000 frames: every seed of scratch_da3c reached
# a periodic evaluation >= 0.95 at medium by then (studies/training_from_scratch/README.md), so a run that does not
# shows what the option is for. Train it again with
#   hwround train --config studies/training_from_scratch/configs/scratch_da3c_no_hold.yaml --seed 0
name: scratch_da3c_no_hold
description: scratch_da3c without held exploration (ablation, 400,000 frames)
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
  hold: [1, 1]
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
frames: 400000
seed: 0
checkpoint_every: 25000
evaluation:
  every: 100000
  episodes: 50
  levels: [medium]
