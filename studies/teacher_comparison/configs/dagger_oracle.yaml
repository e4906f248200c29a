# The oracle's student (a stronger teacher): the imitation of train_dagger_gap3 (retired; card in models/retired/) with the oracle
# (hwround.baselines.oracle: perfect foresight on env snapshots, privileged and non-causal) as the teacher instead
# of gap:3, on the same budget: 20,000 decisions of the oracle cloned, then 3 DAgger rounds of 10,000 decisions
# the network drives and the oracle labels, 2 epochs each, the same seeds. The student sees only the bird's-eye
# view; the oracle's labels say whether entering now leads to a reach, so the student learns what in the view
# predicts that. The 2,000 frames of D-A3C at a learning rate of 1e-6 only close the run; its best.zip is the
# frame-0 network (the evaluation after imitation). Train it again with
#   hwround train --config studies/teacher_comparison/configs/dagger_oracle.yaml --out runs     # the model is runs/dagger_oracle/best.zip
name: dagger_oracle
description: behaviour cloning and DAgger of the oracle (the gap:3 student's budget)
algorithm:
  name: da3c
  learners: 2
  learning_rate: 1.0e-6
  gamma: 0.99
  ent_coef: 0.001
  vf_coef: 0.5
  max_grad_norm: 0.5
network:
  heads: []
task:
  scenario: train
level_mix: [low, medium, high]
imitation:
  teacher: oracle
  decisions: 20000
  dagger_rounds: 3
  dagger_decisions: 10000
  epochs: 2
frames: 2000
seed: 0
checkpoint_every: 25000
evaluation:
  every: 50000
  episodes: 100
  levels: [medium]
