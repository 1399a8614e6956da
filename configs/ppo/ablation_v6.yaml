# The foot-use ablation of v6 on the board (docs/training.md, "Does the cost pay for the spring?"):
# every arm trained from scratch with the same budget (500k steps), the same seeds (11, 12, 13), the same
# prior, reward form and PPO settings (lizard.yaml's terrainrun/LizardSolid-v6 block), changing one
# thing at a time: actuation (servo: v5's ideal position servos; muscle: v6's muscles) x muscle cost
# (metabolic: Margaria's work only; force_aware: plus the activation-maintenance heat); and an
# imitation of the hind feet's markers alone
# (weight 0.1, fore limbs free) on the v6 arm. Run with
#   terrainrun train --config configs/ppo/ablation_v6.yaml --stages --out runs/ablation-v6
# and measure with
#   python -m terrainrun.experiments.ablation runs/ablation-v6/*_s1? --individuals 5 --seconds 3 --seed 100
# The stage order is the order the runs of docs/training.md were made in.
# (one directory per stage: <n>_<name>/). Each stage starts from scratch (no init_from).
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
      - {name: muscle_force_aware_s11, seed: 11, env_kwargs: {actuation: muscle, muscle_cost: force_aware}}
      - {name: servo_metabolic_s11, seed: 11, env_kwargs: {actuation: servo, muscle_cost: metabolic}}
      - {name: servo_force_aware_s11, seed: 11, env_kwargs: {actuation: servo, muscle_cost: force_aware}}
      - {name: muscle_metabolic_s11, seed: 11, env_kwargs: {actuation: muscle, muscle_cost: metabolic}}
      - {name: muscle_force_aware_s12, seed: 12, env_kwargs: {actuation: muscle, muscle_cost: force_aware}}
      - {name: servo_metabolic_s12, seed: 12, env_kwargs: {actuation: servo, muscle_cost: metabolic}}
      - {name: servo_force_aware_s12, seed: 12, env_kwargs: {actuation: servo, muscle_cost: force_aware}}
      - {name: muscle_metabolic_s12, seed: 12, env_kwargs: {actuation: muscle, muscle_cost: metabolic}}
      - {name: muscle_force_aware_s13, seed: 13, env_kwargs: {actuation: muscle, muscle_cost: force_aware}}
      - {name: imitation_hindfoot_s11, seed: 11, env_kwargs: {actuation: muscle, muscle_cost: force_aware, imitation_weight: 0.1, imitation_markers: hind_foot}}
      - {name: imitation_hindfoot_s12, seed: 12, env_kwargs: {actuation: muscle, muscle_cost: force_aware, imitation_weight: 0.1, imitation_markers: hind_foot}}
      - {name: servo_metabolic_s13, seed: 13, env_kwargs: {actuation: servo, muscle_cost: metabolic}}
      - {name: servo_force_aware_s13, seed: 13, env_kwargs: {actuation: servo, muscle_cost: force_aware}}
      - {name: muscle_metabolic_s13, seed: 13, env_kwargs: {actuation: muscle, muscle_cost: metabolic}}
