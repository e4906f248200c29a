# The learned passives trained under their shield: as passives_train_cut_in, but the shield drives
# during training as it does in traffic (the policy chooses, the shield replaces an unsafe choice by the safe one
# of highest acceleration below it: a post-posed shield, Alshiekh et al. 2018). Why: the bare policy learns to
# avoid crashes the shield rules out anyway, and not when to go among the safe actions; with the cut-in cost,
# weighed by timidity, a timid entrant has a reason to wait for larger gaps than the shield's, an aggressive one
# not (the negotiation by aggressiveness the reference describes). Train it with
#   hwround train --config studies/learned_passives/configs/passives_train_shielded.yaml --out runs
name: passives_train_shielded
description: learned passives on train (8 per roundabout), D-A3C, one shared MLP policy, trained under the shield with the cut-in cost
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
      reward:
        cut_in: 0.05
level_mix: [low, medium, high]   # one drawn every 300 simulated s: 4 / 6 / 8 of the 8 slots drive
frames: 3000000
seed: 0
checkpoint_every: 100000
evaluation:
  every: 250000
  episodes: 200          # passive trips per level
  levels: [low, medium, high]
