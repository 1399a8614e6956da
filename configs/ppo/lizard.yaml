# PPO hyperparameters, one block per env id (RL Zoo convention). Environment knobs go in env_kwargs.
terrainrun/LizardSolid-v0:
  n_timesteps: 1000000
  n_envs: 2
  normalize: {gamma: 0.98}
  policy: MlpPolicy
  policy_kwargs: {log_std_init: -1.0, net_arch: {pi: [128, 128], vf: [128, 128]}}
  ppo: {n_steps: 1024, batch_size: 256, gamma: 0.98, gae_lambda: 0.95, learning_rate: 3.0e-4,
        n_epochs: 10, clip_range: 0.2}
  env_kwargs: {randomize_morphology: true}
  eval_freq: 20000
  n_eval_episodes: 3
  eval_episode_steps: 400
  checkpoint_freq: 50000

terrainrun/LizardGranular-v0:
  n_timesteps: 1000000
  n_envs: 2
  normalize: {gamma: 0.98}
  policy: MlpPolicy
  policy_kwargs: {log_std_init: -1.0, net_arch: {pi: [128, 128], vf: [128, 128]}}
  ppo: {n_steps: 1024, batch_size: 256, gamma: 0.98, gae_lambda: 0.95, learning_rate: 3.0e-4,
        n_epochs: 10, clip_range: 0.2}
  env_kwargs: {randomize_morphology: true}
  eval_freq: 20000
  n_eval_episodes: 3
  eval_episode_steps: 400
  checkpoint_freq: 50000
