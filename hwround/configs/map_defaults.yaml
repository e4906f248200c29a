# A lanelet2 map given as a scenario by its path alone (`hwround evaluate --scenario path/to/map.osm`) gets these
# traffic levels and this time limit; a scenario YAML with `map: path/to/map.osm` sets its own.
# The levels are the paper's (at most 4 / 6 / 8 passives at once) with the demand of the training roundabout, so
# the caps hold the count at its maximum (as on train: studies/rule_comparison/README.md#calibration).
description: a roundabout read from a lanelet2 map, with the paper's traffic levels
# The available time grows with the roundabout: the longest route an active drives (no U-turn) at 5.5 m/s. On
# train that is its calibrated 28 s (156 m; free-flow crossings there take 15-22 s, studies/rule_comparison/README.md#calibration); one
# fixed time would cut the crossings of INTERACTION's larger roundabouts (inscribed diameters of 30-60 m) short.
time_limit_speed: 5.5
# Roads cut at the roundabout's edge: at most 80 m before each yield line and after the ring on each exit (train's
# are 50 m and 52 m). Stubs shorter than train's 50 m approach (a map's edge cuts some roads a few metres before
# the line) are extended straight back to 50 m: an active starts 10-40 m before its line.
map_road_length: 80.0
map_min_road: 50.0
levels:
  low:    {max_vehicles: 4, arrival_rate: 900.0}
  medium: {max_vehicles: 6, arrival_rate: 900.0}
  high:   {max_vehicles: 8, arrival_rate: 900.0}
