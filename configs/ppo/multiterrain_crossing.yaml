# The second stage of the LizardMultiTerrain agent: PPO on the sand-to-board course only, from the
# distilled student (`terrainrun distill --iterations 6 --episodes 32 --seed 2`). It ran on v4 (this
# block under terrainrun/LizardMultiTerrain-v4, the v4 student), and `terrainrun migrate` carried the
# result to v5; on v5 the same block is
#   terrainrun train --env terrainrun/LizardMultiTerrain-v5 --config configs/ppo/multiterrain_crossing.yaml \
#     --init-from <a distilled student> --n-envs 2 --seed 59
# The critic trains alone for the first 100k steps (critic_warmup_timesteps): the student's critic
# was fitted to teacher-led episodes, and without it a fine-tune of a distilled student lost half
# its speed within 75k steps. What each stage gave, on 100 held-out individuals: docs/training.md.
terrainrun/LizardMultiTerrain-v5:
  n_timesteps: 500000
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
    eval_freq: 25000
    n_eval_episodes: 8
    eval_episode_steps: 800
    checkpoint_freq: 50000
    critic_warmup_timesteps: 100000
