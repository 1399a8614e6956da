# The fifth stage of the shipped LizardMultiTerrain-v5 agent: PPO on every course, sand to board
# twice as likely as each other course, a lower learning rate and twice the rollout, from the
# agent of the fourth stage (configs/ppo/multiterrain_all.yaml):
#   terrainrun train --env terrainrun/LizardMultiTerrain-v5 --config configs/ppo/multiterrain_speed.yaml \
#     --init-from <the fourth stage's agent> --n-envs 2 --seed 91
#   terrainrun evaluate --ship <run> --which checkpoint_500000 --out <stage5>
# What each stage gave, on held-out individuals: docs/training.md.
terrainrun/LizardMultiTerrain-v5:
  n_timesteps: 800000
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
      solid: 1.0
      granular: 1.0
      solid_to_granular: 1.0
      granular_to_solid: 2.0
  n_steps: 4096
  batch_size: 512
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: 5.0e-05
  n_epochs: 10
  clip_range: 0.2
# terrainrun train's own settings (RL Zoo reads only the block above)
terrainrun:
  terrainrun/LizardMultiTerrain-v5:
    eval_freq: 100000
    n_eval_episodes: 8
    eval_episode_steps: 800
    checkpoint_freq: 100000
    critic_warmup_timesteps: 50000
