# The learned passives: one shared driving policy for every passive of the training roundabout, trained
# in a multi-agent fashion as the paper's passives (Bacchiani et al. 2019): every passive of a roundabout is a
# learner slot with its own frozen copy of the network per trip (D-A3C), the roundabout at the high level's 8
# passives, aggressiveness U[0, 1] and target speeds drawn per passive as the rule-based ones'. Observation,
# actions and reward: hwround/traffic/drivers/learned.py (drivers.learned in the schema). Train it again with
#   hwround train --config studies/learned_passives/configs/passives_train_hard_brake.yaml --out runs
# passives_train with a fourth action, a hard brake of -4 m/s^2 (a deviation from the reference's three actions).
name: passives_train_hard_brake
description: learned passives on train (8 per roundabout), D-A3C, one shared MLP policy, a fourth action braking at -4 m/s^2
agent: passives
algorithm:
  name: da3c
  learners: 2            # two roundabouts of 8 slots each, one per core
  learning_rate: 3.0e-4
  gamma: 0.99            # a trip is 60-150 decisions
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
network:
  heads: [64, 64]        # SB3's default MLP for vector observations
task:
  scenario: train
  drivers:
    learned:
      shield:
        enabled: false   # trained bare: the policy's own actions drive (the shield applies when it drives)
      accelerations: [1.0, 0.0, -2.0, -4.0]
level_mix: [high]
frames: 3000000
seed: 0
checkpoint_every: 100000
evaluation:
  every: 250000
  episodes: 200          # passive trips per level
  levels: [low, medium, high]
