# Named levels of perception and path noise (paper, section Perception-noise Injection; hwround.task.noise).
# Each sigma is the std of independent Gaussian noise drawn anew at every observation (perception) or once per
# episode (the path's Bezier anchors, clipped at task.path_noise.max_offset = 0.8 m so the car stays in its lane).
# A curriculum or a robustness sweep multiplies every sigma of one preset by a scale:
#   hwround evaluate --noise camera@0.5 ...    (half the camera level)
# The paper gives no values; these are ours, with their reasons.
evaluation: camera          # the level the noised tables (Table 3) report
presets:
  lidar:
    description: a lidar-based tracker, decimetre errors (the noise the project used before the presets)
    position_sigma: 0.3     # lidar object detectors localize cars to a few dm at 20-50 m
    size_sigma: 0.15        # box fits of partly seen cars: +-15 cm
    heading_sigma: 0.05     # 3 degrees
    path_sigma: 0.5         # a lane-keeping error of a few dm
  camera:
    description: a monocular camera, whose range error grows with distance (the evaluation level)
    position_sigma: 1.5     # monocular depth error of 3-4 % of range at the 40-50 m the view reaches
    size_sigma: 0.4         # a car's length from one view is off by a wheelbase's share
    heading_sigma: 0.15     # 9 degrees: the orientation of a far car from its image box
    path_sigma: 0.5         # the same lane keeping as lidar (the path does not depend on the sensor)
  severe:
    description: twice the camera level, the top of the robustness sweep (a degraded sensor, rain, glare)
    position_sigma: 3.0     # 2 x camera
    size_sigma: 0.8         # 2 x camera
    heading_sigma: 0.3      # 2 x camera
    path_sigma: 1.0         # 2 x camera (clipped at the 0.8 m the lane leaves)
