terrainrun/LizardMultiTerrain-v5:
  n_envs: 2
  normalize:
    gamma: 0.995
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.5
    net_arch:
      pi:
      - 256
      - 256
      vf:
      - 256
      - 256
  ppo:
    n_steps: 4096
    batch_size: 512
    gamma: 0.995
    gae_lambda: 0.95
    learning_rate: 5.0e-05
    n_epochs: 10
    clip_range: 0.2
  env_kwargs:
    randomize_morphology: true
    course_weights:
      solid: 1.0
      granular: 1.0
      solid_to_granular: 1.0
      granular_to_solid: 4.0
    morphology_sd_scale: 1.5
    transition_distance_range_m:
    - 0.3
    - 0.6
  eval_freq: 100000
  n_eval_episodes: 8
  eval_episode_steps: 800
  checkpoint_freq: 100000
  vec_env: subproc
  torch_threads: 1
  critic_warmup_timesteps: 50000
  episode_steps: null
  n_timesteps: 400000
seed: 97
