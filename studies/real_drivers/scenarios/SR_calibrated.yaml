# DR_USA_Roundabout_SR (a copy of the INTERACTION dataset in $HWROUND_INTERACTION) with passives calibrated to its
# development recordings: written by
#   python -m studies.real_drivers.calibrate --interaction $HWROUND_INTERACTION --maps SR FT EP
description: DR_USA_Roundabout_SR with the rule drivers calibrated to its development
  recordings
time_limit_speed: 5.5
map_road_length: 80.0
map_min_road: 50.0
levels:
  low:
    max_vehicles: 4
    arrival_rate: 900.0
  medium:
    max_vehicles: 6
    arrival_rate: 900.0
  high:
    max_vehicles: 8
    arrival_rate: 900.0
name: SR_calibrated
map: interaction:DR_USA_Roundabout_SR
drivers:
  target_speed:
  - 10.4
  - 18.07
  critical_gap:
  - 8.223
  - 4.784
