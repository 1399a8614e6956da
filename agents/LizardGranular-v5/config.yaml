terrainrun/LizardGranular-v5:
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
    n_steps: 2048
    batch_size: 256
    gamma: 0.995
    gae_lambda: 0.95
    learning_rate: 0.0003
    n_epochs: 10
    clip_range: 0.2
  env_kwargs:
    randomize_morphology: true
    morphology_size_correlation: 0.0
  eval_freq: 25000
  n_eval_episodes: 3
  eval_episode_steps: 400
  checkpoint_freq: 50000
  vec_env: subproc
  torch_threads: 1
  n_timesteps: 1000000
seed: 11
