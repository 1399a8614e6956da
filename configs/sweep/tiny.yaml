# Two tiny jobs (what the tests run): one individual on each terrain, 0.3 s each.
kind: evaluate
agent: agents/LizardGranular-v5
terrains: [solid, granular]
individuals: [0]
seeds: [0]
seconds: 0.3
