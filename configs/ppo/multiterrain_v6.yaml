# terrainrun/LizardMultiTerrain-v6 in stages, a first v6 multi-terrain lizard (not shipped): v6's two
# specialists (docs/training.md, "The v6 specialists": made by `terrainrun train --env
# terrainrun/Lizard{Solid,Granular}-v6 --seed 1` and `terrainrun evaluate --ship RUN --which best --out
# runs/v6-agents`) distilled on this id by DAgger, then PPO on every course, then v5's crossing and
# edge stages and every course again (configs/ppo/multiterrain.yaml's stages 1, 4, 2, 3, 4, with its
# block). Run with
#   terrainrun train --config configs/ppo/multiterrain_v6.yaml --stages --out runs/multiterrain-v6
# The teachers are v6 agents (a v6 student cannot learn from v5's: another observation, servos).
terrainrun/LizardMultiTerrain-v6:
  n_timesteps: 300000
  n_envs: 2
  policy: MlpPolicy
  normalize: {gamma: 0.995}
  policy_kwargs: {log_std_init: -1.5, net_arch: {pi: [256, 256], vf: [256, 256]}}
  env_kwargs: {randomize_morphology: true}
  n_steps: 2048
  batch_size: 256
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: 1.0e-4
  n_epochs: 10
  clip_range: 0.2

terrainrun:
  terrainrun/LizardMultiTerrain-v6:
    eval_freq: 50000
    n_eval_episodes: 8
    eval_episode_steps: 800
    checkpoint_freq: 100000
    critic_warmup_timesteps: 50000
    stages:
      # 1. the v6 specialists distilled by DAgger
      - name: student
        seed: 2
        distill: {iterations: 6, episodes: 32, solid: runs/v6-agents/LizardSolid-v6,
                  granular: runs/v6-agents/LizardGranular-v6}
      # 2. every course (the block as it is), the critic alone for its first 50k steps
      - name: all
        seed: 73
        init_from: previous
      # 3. sand to board only; the critic alone for its first 100k steps
      - name: crossing
        seed: 59
        init_from: previous
        n_timesteps: 500000
        env_kwargs: {course_weights: {granular_to_solid: 1.0}}
        eval_freq: 25000
        checkpoint_freq: 50000
        critic_warmup_timesteps: 100000
      # 4. short sand-to-board episodes (the edge 0.3-0.6 m ahead, 240 control steps); its best model goes on
      - name: edge
        seed: 67
        init_from: previous
        passes_on: best
        n_timesteps: 752000
        env_kwargs: {course_weights: {granular_to_solid: 1.0}, transition_distance_range_m: [0.3, 0.6]}
        episode_steps: 240
        checkpoint_freq: 125000
      # 5. every course again (the block as it is)
      - name: all_again
        seed: 79
        init_from: previous
