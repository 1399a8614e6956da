# The fourth stage of the shipped LizardMultiTerrain-v5 agent: PPO on every course (the id's own
# course weights: all four equally likely, the boundary 0.3-1.0 m ahead), from the best model of
# the edge stage (configs/ppo/multiterrain_edge.yaml), which had lost speed on the pure surfaces:
#   terrainrun train --env terrainrun/LizardMultiTerrain-v5 --config configs/ppo/multiterrain_all.yaml \
#     --init-from <the edge stage's best model> --n-envs 2 --seed 73
# What each stage gave, on held-out individuals: docs/training.md.
terrainrun/LizardMultiTerrain-v5:
  n_timesteps: 300000
  n_envs: 1
  policy: MlpPolicy
  normalize:
    gamma: 0.995
  policy_kwargs:
    log_std_init: -1.5
    net_arch:
      pi: [256, 256]
      vf: [256, 256]
  env_kwargs:
    randomize_morphology: true
  n_steps: 2048
  batch_size: 256
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: 0.0001
  n_epochs: 10
  clip_range: 0.2
# terrainrun train's own settings (RL Zoo reads only the block above)
terrainrun:
  terrainrun/LizardMultiTerrain-v5:
    eval_freq: 50000
    n_eval_episodes: 8
    eval_episode_steps: 800
    checkpoint_freq: 100000
    critic_warmup_timesteps: 50000
