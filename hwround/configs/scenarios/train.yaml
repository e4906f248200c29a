# The training roundabout: a synthetic reconstruction of a 3-leg, single-lane urban roundabout of the kind in
# the paper's Figure 1 (an Italian urban roundabout near Parma). The paper publishes no dimensions, so these
# are representative values, each inside the ranges of the design standards named beside it:
#   - Italian D.M. 19/04/2006 ("Norme funzionali e geometriche per la costruzione delle intersezioni
#     stradali"): compact roundabouts have an outer diameter of 25-40 m, a circulatory roadway of 6-9 m
#     and entry lanes of 3.5 m;
#   - FHWA/NCHRP Report 672 (2010), chapter 6: single-lane urban roundabouts have an inscribed circle of
#     27-55 m, entry radii of 15-30 m and exit radii at least as large as entry radii.
# Legs meet at irregular angles (a "T" with one skewed leg), as at most real 3-leg junctions.
name: train
description: >-
  3-leg single-lane urban roundabout, inscribed diameter 36 m, circulatory roadway 7 m, entry lanes 3.5 m,
  legs at 0 / 105 / 220 degrees; dimensions from D.M. 19/04/2006 and NCHRP 672 ranges (see file header).
lane_width: 3.5          # D.M. 19/04/2006: 3.5 m entry lanes
splitter_width: 2.0      # NCHRP 672: raised splitter islands are >= 1.8 m wide at the yield line
stop_line_setback: 1.0   # yield line marked just outside the circulatory roadway
ring:
  shape: circle
  inscribed_diameter: 36.0   # D.M. 19/04/2006 compact: 25-40 m; NCHRP 672 single-lane urban: 27-55 m
  circulatory_width: 7.0     # D.M. 19/04/2006: 6-9 m for compact roundabouts
entries:
  - {angle_deg: 0.0,   approach_length: 45.0, exit_length: 35.0, entry_radius: 15.0, exit_radius: 20.0}
  - {angle_deg: 105.0, approach_length: 45.0, exit_length: 35.0, entry_radius: 15.0, exit_radius: 20.0,
     bend_deg: 15.0, bend_radius: 60.0, bend_start: 25.0}
  - {angle_deg: 220.0, approach_length: 45.0, exit_length: 35.0, entry_radius: 15.0, exit_radius: 20.0}
# The active's available time (calibrated, see studies/rule_comparison/README.md#calibration): the paper's rule of 25 m times out
# 54 % of its episodes. Free-flow crossings take 15-22 s here (always Permitted: median 17 s, 90th percentile
# 21.6 s), so 28 s leaves a driver that reads the traffic time to wait for a gap, but not for a roundabout
# with nobody within 25 m (rule 25 m: 0.51 reach, 0.48 time-over; 40 s gave 0.79 / 0.20).
time_limit: 28.0
# Paper, Experiments: low / medium / high traffic = at most 4 / 6 / 8 passives at once ("populating the
# roundabout simultaneously"). Demand (arrivals per entry) exceeds what the caps admit, so the count is held at
# its maximum: 3.99 / 5.96 / 7.91 passives present on average while an active drives (studies/rule_comparison/README.md#calibration).
levels:
  low:    {max_vehicles: 4, arrival_rate: 900.0}
  medium: {max_vehicles: 6, arrival_rate: 900.0}
  high:   {max_vehicles: 8, arrival_rate: 900.0}
