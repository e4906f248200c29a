# Noised D-A3C by reinforcement learning (paper, section Perception-noise Injection: "Starting from the D-A3C
# model, we used Curriculum Learning to train the system in the noisy environment"): the from-scratch D-A3C agent
# (models/train_da3c_scratch.zip, recipe scratch_da3c) trains on with its own recipe (aux targets, held
# exploration, GAE) through rising camera noise (configs/noise.yaml), no imitation and no teacher. The noise is
# drawn per episode: a stage of scale s draws each episode's factor on every perception and path sigma from
# U[0, s] (curriculum.episode_floor 0), so clean and lightly noised episodes stay in every stage and the clean
# skill is kept; the last stage reaches twice the camera level (the top of the robustness sweep). Each stage
# is evaluated at its top scale (medium traffic, 100 episodes). Train it again with
#   hwround train --config noised_da3c_scratch --out runs
name: noised_da3c_scratch
description: noise curriculum by RL alone from the from-scratch D-A3C agent (noise drawn per episode up to 2 x camera)
algorithm:
  name: da3c
  learners: 2
  learning_rate: 1.0e-4  # a third of the recipe's: the agent already drives; the noise refines it
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
  aux_coef: 1.0          # the auxiliary targets come from the true state: the features learn what the noise hides
  hold: [1, 8]
network:
  heads: []
task:
  scenario: train
  auxiliary_targets:
    enabled: true
level_mix: [low, medium, high]
init_from: models/train_da3c_scratch.zip
frames: 100000           # each stage's budget is curriculum.stage_frames
seed: 0
checkpoint_every: 25000
evaluation:
  every: 50000
  episodes: 100
  levels: [medium]
curriculum:
  noise: camera
  scales: [0.5, 1.0, 2.0]
  stage_frames: 100000
  episode_floor: 0.0
  advance_reach: 0.9
  max_repeats: 0
