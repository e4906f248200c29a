# Noised D-A3C (paper, section Perception-noise Injection): the shipped D-A3C agent (models/train_da3c_anchored.zip)
# trained on through a curriculum whose noise grows from a third of the evaluation level (the camera preset of
# configs/noise.yaml) to all of it (hwround.training.curriculum). Each stage starts from the last stage's network,
# imitates gap:3 (the teacher of the D-A3C agent's warm start) under the stage's noise: the teacher decides from the
# true state, the network from the noised view, so it learns what the noise hides (5,000 decisions and a DAgger
# round of 5,000); then 15,000 frames of anchored D-A3C at that noise. A stage whose evaluation (medium traffic,
# 100 episodes, at its own noise) reaches < 0.9 is repeated once. Train it again with
#   hwround train --config studies/noise_curriculum/configs/noised_da3c_train.yaml --out runs       # or: python -m studies.noise_curriculum.run
name: noised_da3c_train
description: noise curriculum from the D-A3C agent to the camera noise (DAgger of gap:3 + anchored D-A3C per stage)
algorithm:
  name: da3c
  learners: 2            # one per core of the 2-core machines this project trains on
  learning_rate: 3.0e-5  # the D-A3C agent's own settings (da3c_train_anchored)
  gamma: 0.998
  ent_coef: 0.001
  vf_coef: 0.5
  max_grad_norm: 0.5
  anchor_coef: 1.0       # KL to the stage's start: each stage refines the last instead of replacing it
network:
  heads: []
task:
  scenario: train
level_mix: [low, medium, high]
init_from: models/train_da3c_anchored.zip
imitation:
  teacher: gap:3
  decisions: 5000
  dagger_rounds: 1
  dagger_decisions: 5000
  epochs: 3
  seed: 21
frames: 15000            # each stage's budget is curriculum.stage_frames
seed: 0
checkpoint_every: 5000
evaluation:
  every: 15000           # at a stage's start and end
  episodes: 100
  levels: [medium]
curriculum:
  noise: camera
  scales: [0.333, 0.667, 1.0]
  stage_frames: 15000
  advance_reach: 0.9
  max_repeats: 1
