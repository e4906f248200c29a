# The unseen roundabout (paper, "Performances on Unknown Roundabouts"): a different, larger roundabout with a
# different shape and more legs than the training one. We model an oval ("stadium") roundabout, common at
# campus and suburban junctions: two half circles of 50 m inscribed diameter joined by 24 m straights, with 5
# legs: three on the east half circle, two on the west. Dimensions inside NCHRP 672 ranges for single-lane
# roundabouts (inscribed circle 27-55 m); tighter entry curves (12 m) than the training roundabout's so that
# three legs fit on one half circle. The paper publishes no dimensions for its campus roundabout.
name: campus
description: >-
  5-leg single-lane oval (stadium) roundabout: half circles of 50 m inscribed diameter joined by 24 m
  straights, circulatory roadway 7 m; legs at -45 / 20 / 78 (east) and 155 / 235 (west) degrees.
lane_width: 3.5
splitter_width: 2.0
stop_line_setback: 1.0
ring:
  shape: stadium
  inscribed_diameter: 50.0
  circulatory_width: 7.0
  straight_length: 24.0
  orientation_deg: 15.0
entries:
  - {angle_deg: -45.0, arc: 0, approach_length: 55.0, exit_length: 45.0, entry_radius: 12.0, exit_radius: 15.0}
  - {angle_deg: 20.0,  arc: 0, approach_length: 55.0, exit_length: 45.0, entry_radius: 12.0, exit_radius: 15.0,
     bend_deg: -20.0, bend_radius: 50.0, bend_start: 20.0}
  - {angle_deg: 78.0,  arc: 0, approach_length: 55.0, exit_length: 45.0, entry_radius: 12.0, exit_radius: 15.0}
  - {angle_deg: 155.0, arc: 1, approach_length: 55.0, exit_length: 45.0, entry_radius: 12.0, exit_radius: 15.0,
     bend_deg: 25.0, bend_radius: 60.0, bend_start: 30.0}
  - {angle_deg: 235.0, arc: 1, approach_length: 55.0, exit_length: 45.0, entry_radius: 12.0, exit_radius: 15.0}
# The active's available time (calibrated, see studies/rule_comparison/README.md#calibration): the paper's random policy times out
# 4.6 % of its episodes here. Ours (a uniform draw every 0.2 s) needs about 3x always-Permitted's time (median
# 68 s against 25 s on these longer routes), so the limit is long: 130 s gives 5.5 % time-overs.
time_limit: 130.0
# Paper, Table 2: low / medium / high traffic = at most 10 / 15 / 20 passives at once. Demand (calibrated) is
# 200 veh/h per entry, below what the caps admit at medium and high: at 900 veh/h (the cap held at its maximum)
# entering blindly crashed 60 % of the time against the paper's 32 % (always Permitted). 200 veh/h per entry,
# 1000 veh/h in all, is a busy single-lane roundabout (HCM 2010: ~1100 veh/h entry capacity at no conflict).
levels:
  low:    {max_vehicles: 10, arrival_rate: 200.0}
  medium: {max_vehicles: 15, arrival_rate: 200.0}
  high:   {max_vehicles: 20, arrival_rate: 200.0}
