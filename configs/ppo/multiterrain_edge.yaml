# The third stage of the shipped LizardMultiTerrain-v5 agent: PPO on short sand-to-board episodes
# (the edge 0.3-0.6 m ahead, episodes of 240 control steps = 1.2 s, so about a third of the steps
# are at the edge; the v4 stages' episodes of 1000 steps put one edge in 5 s of running), from the
# v5 agent that the v4 stages made (`terrainrun migrate`):
#   terrainrun train --env terrainrun/LizardMultiTerrain-v5 --config configs/ppo/multiterrain_edge.yaml \
#     --init-from <that agent> --n-envs 2 --seed 67
# What it gave, and which model was shipped: docs/training.md.
terrainrun/LizardMultiTerrain-v5:
  n_timesteps: 1000000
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
    course_weights:
      granular_to_solid: 1.0
    transition_distance_range_m: [0.3, 0.6]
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
    episode_steps: 240
    eval_freq: 50000
    n_eval_episodes: 8
    eval_episode_steps: 800
    checkpoint_freq: 125000
    critic_warmup_timesteps: 50000
