# The learned passives with crashes priced above waiting: as passives_train, but a crash costs 5 + 5 (1 - a)
# (1 + (1 - a) there), a time-out 1 + a, and the discount per 0.2 s decision is 0.995 (0.99 there). Why: at 0.99 a
# 5 s wait discounts a trip's return by 22 %, so entering with a crash risk up to ~15 % paid; here a wait costs 10 %
# and the risk that pays falls below ~2 %. Train it with
#   hwround train --config studies/learned_passives/configs/passives_train_safe.yaml --out runs
name: passives_train_safe
description: learned passives on train (8 per roundabout), D-A3C, one shared MLP policy, crashes priced above waiting
agent: passives
algorithm:
  name: da3c
  learners: 2            # two roundabouts of 8 slots each, one per core
  learning_rate: 3.0e-4
  gamma: 0.995           # a trip is 60-150 decisions; a 5 s wait costs 10 % of its return
  ent_coef: 0.001        # 0.01 kept the sampled policy near uniform (entropy 1.0 of 1.1): its bonus rivalled a trip's return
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
      reward:
        crash_base: 5.0
        crash_timid: 5.0
        time_over_base: 1.0
        time_over_aggressive: 1.0
level_mix: [high]
frames: 1500000
seed: 0
checkpoint_every: 100000
evaluation:
  every: 250000
  episodes: 200          # passive trips per level
  levels: [low, medium, high]
