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
    n_steps: 2048
    batch_size: 256
    gamma: 0.995
    gae_lambda: 0.95
    learning_rate: 0.0001
    n_epochs: 10
    clip_range: 0.2
  env_kwargs:
    randomize_morphology: true
  eval_freq: 50000
  n_eval_episodes: 8
  eval_episode_steps: 800
  checkpoint_freq: 100000
  vec_env: subproc
  torch_threads: 1
  critic_warmup_timesteps: 50000
  episode_steps: null
  n_timesteps: 300000
seed: 73
