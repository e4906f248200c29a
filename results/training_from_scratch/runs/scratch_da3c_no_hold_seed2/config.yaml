name: scratch_da3c_no_hold_seed2
description: scratch_da3c without held exploration (ablation, 400,000 frames)
agent: active
algorithm:
  name: da3c
  learners: 2
  learning_rate: 0.0003
  linear_decay: false
  gamma: 0.99
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
  n_steps: null
  gae_lambda: 0.95
  batch_size: 64
  n_epochs: 4
  clip_range: 0.2
  anchor_coef: 0.0
  aux_coef: 1.0
  hold:
  - 1
  - 1
  policy_warmup: 0
network:
  features_dim: 256
  cnn_features: 256
  heads: []
task:
  scenario: train
  scenario_seed: 0
  level: high
  actives: 1
  policy_frequency: 5.0
  time_limit: null
  start:
    distance:
    - 10.0
    - 40.0
    speed_fraction:
    - 0.0
    - 1.0
    margin: 2.0
    follower_reaction_time: 1.0
    follower_braking: 3.0
    attempts: 20
    max_wait: 300.0
  target_speed:
  - 7.0
  - 12.0
  aggressiveness:
  - 0.0
  - 1.0
  warmup: 20.0
  continuous_traffic: true
  length: 4.5
  width: 1.8
  observation:
    layers:
    - navigable
    - path
    - obstacles
    - stop_line
    size: 84
    extent: 50.0
    frames: 4
    path_width: 2.0
    stop_line_width: 1.0
    raster_resolution: 0.25
    speed_scale: 15.0
  action:
    max_acceleration: 2.0
    max_deceleration: 3.5
    hysteresis: 0.5
    lateral_acceleration: 2.0
    stop_behind_leader: true
    leader_margin: 2.0
  reward:
    w_safety_distance: 0.002
    w_cut_in: 0.005
    safety_time: 1.0
    cut_in_time: 3.0
    reach: 1.0
    crash_base: 0.2
    crash_alpha: 1.8
    time_over: -1.0
    permitted_to_caution: -0.05
    permitted_to_not_permitted: -0.15
    speed: 0.0045
  perception_noise:
    enabled: false
    position_sigma: 0.3
    size_sigma: 0.15
    heading_sigma: 0.05
  path_noise:
    enabled: false
    control_sigma: 0.5
    max_offset: 0.8
  noise_scale:
  - 1.0
  - 1.0
  drivers:
    policy: rule
    learned:
      model: passives_learned
      accelerations:
      - 1.0
      - 0.0
      - -2.0
      deterministic: true
      horizon: 50.0
      speed_scale: 15.0
      time_scale: 10.0
      time_budget_factor: 2.0
      time_budget_slack: 10.0
      reward:
        progress: 1.0
        reach: 1.0
        crash_base: 1.0
        crash_timid: 1.0
        time_over_base: 0.5
        time_over_aggressive: 0.5
        overspeed: 0.02
        safety: 0.01
        safety_time: 1.0
        cut_in: 0.0
        cut_in_time: 3.0
      shield:
        enabled: true
        gap: 4.5
        aggressive_gap: null
        yield_to_entrants: false
        margin: 1.0
    aggressiveness:
    - 0.0
    - 1.0
    target_speed:
    - 8.0
    - 13.9
    target_speed_style_weight: 0.5
    length:
    - 4.0
    - 4.8
    width:
    - 1.7
    - 1.9
    time_headway:
    - 1.8
    - 0.9
    min_gap:
    - 2.5
    - 1.5
    max_acceleration:
    - 1.2
    - 2.0
    comfort_deceleration:
    - 1.5
    - 2.5
    lateral_acceleration:
    - 2.0
    - 3.5
    critical_gap:
    - 5.5
    - 3.2
    creep_distance:
    - 0.0
    - 1.0
    courtesy_probability:
    - 0.8
    - 0.0
    idm_delta: 4.0
    max_braking: 8.0
    decision_distance: 25.0
    courtesy_distance:
    - 6.0
    - 40.0
    courtesy_trigger: 3.0
    creep_speed: 3.0
    max_yield_time: 6.0
    intruder_reaction_time: 1.0
    merge_clearance: 1.0
    moving_leader_speed: 3.0
  simulation:
    frequency: 15.0
    sample_spacing: 0.5
    decision_frequency: 5.0
    leader_horizon: 80.0
    merge_lookahead: 25.0
    diverge_separation: 2.6
    diverge_clearance: 1.5
    commit_distance: 1.5
    curvature_lookahead: 20.0
    max_lifetime: 300.0
  auxiliary_targets:
    enabled: true
    lag_horizon: 10.0
    distance_scale: 50.0
level_mix:
- low
- medium
- high
scenario_seeds: 1
init_from: null
imitation:
  teacher: null
  decisions: 30000
  other_share: 0.1
  dagger_rounds: 0
  dagger_decisions: 10000
  epochs: 3
  learning_rate: 0.0003
  batch_size: 64
  seed: 0
pretraining:
  decisions: 24000
  hold:
  - 1
  - 8
  steps: 5000
  batch_size: 64
  learning_rate: 0.001
  seed: 0
frames: 400000
extrapolated_aggressiveness: false
seed: 2
checkpoint_every: 25000
evaluation:
  every: 100000
  episodes: 50
  levels:
  - medium
  seed: 1000003
curriculum:
  noise: null
  scales: []
  stage_frames: 20000
  advance_reach: 0.9
  max_repeats: 1
  episode_floor: null
