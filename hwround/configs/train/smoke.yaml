# A few thousand frames of D-A3C on the training roundabout: what `make test` runs to check `hwround train`.
name: smoke
description: smoke test of hwround train (too short to learn anything)
algorithm:
  name: da3c
  learners: 2
frames: 3000
checkpoint_every: 1000
evaluation:
  every: 1500
  episodes: 4
  levels: [low]
