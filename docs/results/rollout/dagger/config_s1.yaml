scenario:
  name: random
  generator:
    n_maps: 2000
    seed: 0
    size:
    - 20.0
    - 20.0
    n_obstacles:
    - 10
    - 20
    kinds:
    - circle
    - rect
    - triangle
    radius_range:
    - 0.4
    - 1.5
    start: null
    goal: null
    clearance: 1.0
    goal_radius: 0.5
    safety_radius: 0.0
    min_passage: 0.0
    traffic:
      n_vessels:
      - 2
      - 8
    current:
      n_vortices:
      - 1
      - 3
      speed_range:
      - 0.2
      - 0.6
    failure_maps: null
scenario_file: null
algo:
  name: generalist_water
  label: Generalist (route-guided, traffic and currents, VO-over-ground prior)
  family: ddpg
  collectors: 2
  critic_hidden:
  - 256
  - 256
  activation: relu
  gamma: 0.99
  tau: 0.005
  batch_size: 256
  buffer_size: 500000
  warmup_frames: 0
  updates_per_frame: 0.5
  max_grad_norm: null
  per:
    alpha: 0.6
    beta: 0.4
    beta_end: 1.0
    eps: 1.0e-06
  actor_hidden:
  - 256
  - 256
  actor_lr: 5.0e-05
  critic_lr: 0.001
  weight_decay: 0.0
  noise:
    schedule: inverse_step
    scale: 0.2
    floor: 0.05
    decay_steps: 4000.0
    ou_theta: 0.15
    ou_sigma: 0.2
    arrived_scale: 1.0
  actor_start_updates: 2500
  n_steps: 1
  critic_layer_norm: false
  imitation:
    enabled: true
    demo_frames: 0
    demo_split: null
    demo_noise: 0.3
    pretrain_updates: 0
    bc_weight: 1.0
    rl_weight: 0.0
    margin: 0.4
    lookahead: 1.5
    demonstrator: vo_rollout
  td3:
    policy_noise: 0.2
    noise_clip: 0.5
    policy_delay: 2
  residual:
    enabled: true
    scale: 1.0
    penalty: 1.0
    prior: velocity_obstacle
    prior_gains:
      repulsive_gain: 0.2
      influence_distance: 1.0
    vo_params:
      current_aware: true
    cache_prior: true
  optimizer_impl: foreach
  compile: false
  eval_actor: online
  explore_actor: online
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
  goal_reward: 25.0
  collision_penalty: -25.0
  distance_weight: 10.0
  near_obstacle_penalty: -1.0
  near_obstacle_threshold: 0.16666666666666666
  heading_weight: 5.0
  step_cost: -0.1
  shaping_gamma: 0.99
  sparse_goal_reward: 5.0
  sparse_collision_penalty: -2.0
  colregs_port_turn_penalty: 0.0
  vessel_domain_penalty: 0.0
  vessel_domain: 1.0
  max_steps: 150
  initial_heading: goal
  initial_heading_noise_deg: 0.0
  map_sampling: fixed
  k_nearest: 8
  sensor_range: .inf
  obs_scale: 10.0
  padding_clearance: 30.0
  guidance: route
  guidance_lookahead: 1.5
  guidance_margin: 0.4
  k_vessels: 8
  observe_current: true
  num_envs: 32
  steps_per_batch: 8
eval:
  interval_episodes: 1000
  meet_radius: 1.0
  max_steps: null
  suite_maps: 50
  suite_success_target: 0.95
checkpoint:
  interval_episodes: 1000
  save_buffer: false
  keep_best: true
curriculum:
  start_fraction: 1.0
  ramp: 0.5
seed: 1
device: cpu
episodes: 1000000
frames: 100000
logger: csv
progress: true
threads: 1
resume: null
trust_checkpoint: false
run_dir: /work/sweeps/gw_dagger_s1
