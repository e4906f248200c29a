# A couple of thousand frames of D-A3C on the training roundabout: what `make test` runs to check
# `hwround train` end to end (far too short to learn anything).
name: smoke
description: smoke test of hwround train
algorithm:
  name: da3c
  learners: 2
frames: 2000
checkpoint_every: 1000
evaluation:
  every: 1000
  episodes: 3
  levels: [low]
