# Straight running on v6's board (docs/training.md, "Straight running: the heading term"): the v6 arm of
# ablation_v6.yaml (muscles, force-aware cost; the same 500k steps, seeds 11, 12, 13, prior, PPO block)
# with one change, the heading term on (heading_cost_weight 2: -2 (1 - cos yaw) per control step, yaw the
# trunk's heading against the track's +x; 0.03 per step at 10 deg, 0.27 at 30). Run with
#   terrainrun train --config configs/ppo/heading_v6.yaml --stages --out runs/heading-v6
# and compare with ablation_v6.yaml's muscle_force_aware_s1? runs by
#   terrainrun evaluate RUN --course solid --episodes 100 --seconds 4 --seed 100
# Each stage starts from scratch (no init_from).
terrainrun/LizardSolid-v6:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize: {gamma: 0.995}
  policy_kwargs: {log_std_init: -1.5, net_arch: {pi: [256, 256], vf: [256, 256]}}
  env_kwargs: {randomize_morphology: true}
  n_steps: 2048
  batch_size: 256
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  n_epochs: 10
  clip_range: 0.2

terrainrun:
  terrainrun/LizardSolid-v6:
    eval_freq: 25000
    n_eval_episodes: 3
    eval_episode_steps: 400
    checkpoint_freq: 50000
    stages:
      - {name: heading_s11, seed: 11, env_kwargs: {actuation: muscle, muscle_cost: force_aware, heading_cost_weight: 2.0}}
      - {name: heading_s12, seed: 12, env_kwargs: {actuation: muscle, muscle_cost: force_aware, heading_cost_weight: 2.0}}
      - {name: heading_s13, seed: 13, env_kwargs: {actuation: muscle, muscle_cost: force_aware, heading_cost_weight: 2.0}}
