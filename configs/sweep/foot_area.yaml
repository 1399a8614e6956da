# Foot area x individual on sand, with the shipped granular agent (terrainrun sweep --config ...).
kind: evaluate
agent: agents/LizardGranular-v0
terrains: [granular, solid]
individuals: [0, 1, 2, 3, 4, 5, 6]
individual_seed: 0
seeds: [0]
morphology:
  hind_foot_area_m2: [0.5, 1.0, 2.0]
seconds: 2.0
num_cpus_per_job: 1
