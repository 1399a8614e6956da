# The eighth stage of LizardMultiTerrain-v5: the seventh stage's task (wide individuals, sand to
# board four times as likely, every boundary 0.3-0.6 m ahead) with smaller, steadier updates:
# learning rate 2e-5 and rollouts of 8192 steps per env (minibatches of 1024), from the seventh stage's agent,
# its critic kept (no warm-up):
#   terrainrun train --env terrainrun/LizardMultiTerrain-v5 --config configs/ppo/multiterrain_polish.yaml \
#     --init-from <stage7>/LizardMultiTerrain-v5 --n-envs 2 --seed 99
# What each stage gave, on held-out individuals: docs/training.md.
terrainrun/LizardMultiTerrain-v5:
  n_timesteps: 400000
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
      granular_to_solid: 4.0
    morphology_sd_scale: 1.5
    transition_distance_range_m: [0.3, 0.6]
  n_steps: 8192
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: 2.0e-05
  n_epochs: 10
  clip_range: 0.2
# terrainrun train's own settings (RL Zoo reads only the block above)
terrainrun:
  terrainrun/LizardMultiTerrain-v5:
    eval_freq: 100000
    n_eval_episodes: 8
    eval_episode_steps: 800
    checkpoint_freq: 100000
    critic_warmup_timesteps: 0
