# terrainrun/LizardMultiTerrain-v6 in stages, a first v6 multi-terrain lizard (not shipped): v6's two
# specialists (docs/training.md, "The v6 specialists": made by `terrainrun train --env
# terrainrun/Lizard{Solid,Granular}-v6 --seed 1` and `terrainrun evaluate --ship RUN --which best --out
# runs/v6-agents`) distilled on this id by DAgger, then PPO on every course: configs/ppo/multiterrain.yaml's
# stages 1 and 4, with its block. (v5's crossing and edge stages and every course again after them, this
# file at git cf67642, made the agent slower and fall more: docs/training.md.) Run with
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
