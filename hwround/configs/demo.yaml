# What `make demo` runs: a few minutes of traffic on the training roundabout at every level, its figures,
# a short entry-capacity curve, and a picture of the high level.
scenario: train
level: high
seed: 0
duration: 240.0     # measured seconds per level and per point of the capacity curve, after a 60 s warm-up
