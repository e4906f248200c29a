# The warm start of the anchored D-A3C agent (models/train_warm_start.zip): models/train_dagger_gap3.zip (the
# da3c_train_imitation run's frame-0 network: gap:3 cloned, 3 DAgger rounds) imitates gap:3 further: 10,000 more
# decisions of gap:3 and 3 more DAgger rounds of 10,000, 3 epochs each, with value targets at gamma 0.998 (the
# discount of the RL stage that follows). The 2,000 frames of D-A3C at a learning rate of 1e-6 only close the run;
# its best.zip is the frame-0 network. train_dagger_gap3 is retired from models/ (its card: models/retired/), so
# train it first, then this:
#   hwround train --config da3c_train_imitation --out runs
#   hwround ship --run runs/da3c_train_imitation --to models/train_dagger_gap3.zip
#   hwround train --config studies/imitation_warm_start/configs/gap3_imitation_more.yaml --out runs     # then: cp runs/gap3_imitation_more/best.zip models/train_warm_start.zip
name: gap3_imitation_more
description: more DAgger of gap:3 from the shipped imitation (gamma 0.998 value targets)
algorithm:
  name: da3c
  learners: 2
  learning_rate: 1.0e-6
  gamma: 0.998
  ent_coef: 0.001
network:
  heads: []
task:
  scenario: train
level_mix: [low, medium, high]
init_from: models/train_dagger_gap3.zip
imitation:
  teacher: gap:3
  decisions: 10000
  dagger_rounds: 3
  dagger_decisions: 10000
  epochs: 3
  seed: 11
frames: 2000
seed: 0
checkpoint_every: 25000
evaluation:
  every: 50000
  episodes: 200
  levels: [medium]
