# Foot area x individual on sand with the shipped granular agent (terrainrun sweep --config ...):
# 3 individuals x 3 foot areas = 9 evaluation jobs of 2 s.
kind: evaluate
agent: agents/LizardGranular-v5
terrains: [granular]
individuals: [0, 1, 2]
individual_seed: 0
seeds: [0]
morphology:
  hind_foot_area_m2: [0.5, 1.0, 2.0]
seconds: 2.0
num_cpus_per_job: 1
