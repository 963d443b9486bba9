scenario:
  name: paper_20x20
  size:
  - 20.0
  - 20.0
  start:
  - 0.0
  - 0.0
  goal:
  - 19.0
  - 19.0
  goal_radius: 0.5
  safety_radius: 0.0
  obstacles:
  - rect:
      min:
      - 9.0
      - 8.0
      max:
      - 10.0
      - 10.0
  - rect:
      min:
      - 14.0
      - 15.0
      max:
      - 16.0
      - 16.0
  - rect:
      min:
      - 3.0
      - 2.0
      max:
      - 4.0
      - 4.0
  - rect:
      min:
      - 6.0
      - 8.0
      max:
      - 7.0
      - 9.0
  - rect:
      min:
      - 11.0
      - 13.0
      max:
      - 12.0
      - 14.0
  - rect:
      min:
      - 2.0
      - 2.0
      max:
      - 3.0
      - 3.0
  - rect:
      min:
      - 16.0
      - 15.0
      max:
      - 17.0
      - 16.0
  - rect:
      min:
      - 9.0
      - 10.0
      max:
      - 10.0
      - 11.0
  - rect:
      min:
      - 2.0
      - 3.0
      max:
      - 3.0
      - 4.0
  - rect:
      min:
      - 7.0
      - 5.0
      max:
      - 8.0
      - 6.0
  - rect:
      min:
      - 14.0
      - 12.0
      max:
      - 15.0
      - 13.0
  - rect:
      min:
      - 10.0
      - 13.0
      max:
      - 11.0
      - 14.0
  - rect:
      min:
      - 15.0
      - 3.0
      max:
      - 16.0
      - 4.0
  - rect:
      min:
      - 17.0
      - 0.0
      max:
      - 18.0
      - 1.0
  - rect:
      min:
      - 5.0
      - 8.0
      max:
      - 6.0
      - 9.0
  - rect:
      min:
      - 17.0
      - 10.0
      max:
      - 18.0
      - 11.0
  - rect:
      min:
      - 11.0
      - 5.0
      max:
      - 12.0
      - 6.0
  - rect:
      min:
      - 17.0
      - 7.0
      max:
      - 18.0
      - 8.0
  - rect:
      min:
      - 12.0
      - 9.0
      max:
      - 13.0
      - 10.0
  - rect:
      min:
      - 11.0
      - 0.0
      max:
      - 12.0
      - 1.0
  - rect:
      min:
      - 16.0
      - 19.0
      max:
      - 17.0
      - 20.0
  - rect:
      min:
      - 10.0
      - 16.0
      max:
      - 11.0
      - 17.0
  - rect:
      min:
      - 12.0
      - 0.0
      max:
      - 13.0
      - 1.0
  - rect:
      min:
      - 4.0
      - 12.0
      max:
      - 5.0
      - 13.0
  - rect:
      min:
      - 2.0
      - 9.0
      max:
      - 3.0
      - 10.0
  - rect:
      min:
      - 0.0
      - 17.0
      max:
      - 1.0
      - 18.0
  - rect:
      min:
      - 11.0
      - 19.0
      max:
      - 12.0
      - 20.0
  - rect:
      min:
      - 5.0
      - 12.0
      max:
      - 6.0
      - 13.0
  - rect:
      min:
      - 12.0
      - 19.0
      max:
      - 13.0
      - 20.0
  - rect:
      min:
      - 7.0
      - 16.0
      max:
      - 8.0
      - 17.0
scenario_file: conf/suites/real_waters/vancouver_3.yaml
algo:
  name: improved_ddpg
  label: Improved DDPG
  family: ddpg
  collectors: 2
  critic_hidden:
  - 128
  - 128
  activation: relu
  gamma: 0.99
  tau: 0.005
  batch_size: 256
  buffer_size: 200000
  warmup_frames: 0
  updates_per_frame: 0.5
  max_grad_norm: null
  per:
    alpha: 0.6
    beta: 0.4
    beta_end: 1.0
    eps: 1.0e-06
  actor_hidden:
  - 128
  - 128
  actor_lr: 0.0001
  critic_lr: 0.001
  weight_decay: 0.0
  noise:
    schedule: inverse_step
    scale: 0.5
    floor: 0.1
    decay_steps: 100.0
    ou_theta: 0.15
    ou_sigma: 0.2
  actor_start_updates: 0
  n_steps: 3
  critic_layer_norm: true
  imitation:
    enabled: false
    demo_frames: 4000
    demo_noise: 0.3
    pretrain_updates: 0
    bc_weight: 1.0
    rl_weight: 1.0
    margin: 0.4
    lookahead: 1.5
  td3:
    policy_noise: 0.2
    noise_clip: 0.5
    policy_delay: 2
  residual:
    enabled: false
    scale: 1.0
    penalty: 0.0
    prior: potential_field
    prior_gains: {}
    vo_params: {}
    cache_prior: false
  optimizer_impl: foreach
  compile: false
env:
  dt: 1.0
  min_speed: 0.2
  max_speed: 1.0
  max_acceleration: 0.8
  max_angular_acceleration_deg: 20.0
  max_angular_velocity_deg: 20.0
  max_heading_change_deg: 30.0
  steerage_speed: 0.1
  reward: paper
  goal_reward: 10.0
  collision_penalty: -5.0
  distance_weight: 10.0
  near_obstacle_penalty: -1.0
  near_obstacle_threshold: 0.16666666666666666
  heading_weight: 1.0
  step_cost: -0.3
  shaping_gamma: 0.99
  sparse_goal_reward: 5.0
  sparse_collision_penalty: -2.0
  colregs_port_turn_penalty: 0.0
  vessel_domain_penalty: 0.0
  vessel_domain: 1.0
  max_steps: 1500
  initial_heading: goal
  initial_heading_noise_deg: 0.0
  map_sampling: fixed
  k_nearest: 5
  sensor_range: .inf
  obs_scale: 10.0
  padding_clearance: 30.0
  guidance: none
  guidance_lookahead: 1.5
  guidance_margin: 0.4
  k_vessels: 0
  observe_current: false
  num_envs: 16
  steps_per_batch: 8
eval:
  interval_episodes: 50
  meet_radius: 1.0
  max_steps: null
  suite_maps: 50
  suite_success_target: 0.95
checkpoint:
  interval_episodes: 200
  save_buffer: false
  keep_best: true
curriculum:
  start_fraction: 1.0
  ramp: 0.5
seed: 0
device: cpu
episodes: 100000
frames: 400000
logger: csv
progress: false
threads: 1
resume: null
trust_checkpoint: false
run_dir: null
