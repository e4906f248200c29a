# Procedural single-lane roundabouts for training diversity: every seed draws a circle with 3-6 legs, its
# size, leg angles, curve radii and approach bends from the ranges below (NCHRP 672 single-lane ranges).
name: random
description: seeded procedural single-lane roundabouts with 3 to 6 legs
lane_width: 3.5
splitter_width: 2.0
stop_line_setback: 1.0
generator:
  entries: [3, 6]
  inscribed_diameter: [30.0, 55.0]
  circulatory_width: [5.5, 7.5]
  min_separation_deg: 55.0
  entry_radius: [10.0, 20.0]
  exit_radius: [12.0, 25.0]
  approach_length: [50.0, 90.0]
  bend_deg: 35.0
  bend_radius: [35.0, 80.0]
levels:
  low:    {max_vehicles: 6, arrival_rate: 900.0}
  medium: {max_vehicles: 9, arrival_rate: 900.0}
  high:   {max_vehicles: 12, arrival_rate: 900.0}
