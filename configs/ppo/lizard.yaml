# PPO hyperparameters in RL Zoo's format, one block per env id:
#   python -m rl_zoo3.train --algo ppo --env terrainrun/LizardSolid-v5 --gym-packages terrainrun \
#     --conf-file configs/ppo/lizard.yaml
# trains a block as `terrainrun train --env terrainrun/LizardSolid-v5` does (README, "RL Zoo"). In
# each block n_timesteps, n_envs, policy, normalize, policy_kwargs and env_kwargs are Zoo's own keys
# and every other key is a stable_baselines3.PPO keyword; terrainrun train's own settings
# (evaluation, checkpoints) are under `terrainrun:` at the end, which Zoo does not read.
# The task (gait prior, reward, transition track) is the registered id's:
# terrainrun.envs.registration.TASK_KWARGS, which gym.make(id) uses too. env_kwargs here only
# override it for training: randomize_morphology draws a new individual from Table 1 at each reset.
# Control is 200 Hz, so gamma 0.995 is a 1 s horizon (about 8 strides). Every terrain uses the same
# hyperparameters (as it uses the same prior and reward). Why these settings, and what the
# alternatives gave: docs/training.md.
# n_envs 1 in the v5 blocks, as the shipped v5 agents were trained (two runs side by side, one core each).
terrainrun/LizardSolid-v5:
  n_timesteps: 1000000
  n_envs: 1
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

terrainrun/LizardGranular-v5:
  n_timesteps: 1000000
  n_envs: 1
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

# v6 (muscles and the force-aware cost, envs.registration.MUSCLE_KWARGS): v5's settings with 2 envs,
# which step in this process (training/runtime.py: 1.2-1.4x one env's steps/s on the 2 cores, docs/performance.md).
terrainrun/LizardSolid-v6:
  n_timesteps: 1000000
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

terrainrun/LizardGranular-v6:
  n_timesteps: 1000000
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

# Solid -> granular at 0.5 m (the lizard starts at x = 0 and crosses after ~0.6 s). The shipped agent
# is the two specialists distilled on this track (terrainrun distill --env terrainrun/LizardTransition-v5,
# its README); this block is its student policy and what `train --init-from` continues it with.
terrainrun/LizardTransition-v5:
  n_timesteps: 300000
  n_envs: 1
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

# Every episode draws solid, granular or a transition either way (TASK_KWARGS). The shipped agent is
# the two specialists distilled (terrainrun distill), then PPO on the sand-to-board course
# (configs/ppo/multiterrain_crossing.yaml, its README); PPO fine-tunes from a specialist
# (train --init-from) stayed below the bar (docs/training.md).
terrainrun/LizardMultiTerrain-v5:
  n_timesteps: 1000000
  n_envs: 1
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

# terrainrun train's own settings, by env id. Under RL Zoo the evaluation and checkpoints are its
# command-line options (--eval-freq, --eval-episodes, --save-freq).

# v6 of the transition and multi-terrain ids: the same settings as v5's.
terrainrun/LizardTransition-v6:
  n_timesteps: 300000
  n_envs: 1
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

terrainrun/LizardMultiTerrain-v6:
  n_timesteps: 1000000
  n_envs: 1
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
  terrainrun/LizardSolid-v5:
    eval_freq: 25000
    n_eval_episodes: 3
    eval_episode_steps: 400
    checkpoint_freq: 50000
  terrainrun/LizardGranular-v5:
    eval_freq: 25000
    n_eval_episodes: 3
    eval_episode_steps: 400
    checkpoint_freq: 50000
  terrainrun/LizardSolid-v6:
    eval_freq: 25000
    n_eval_episodes: 3
    eval_episode_steps: 400
    checkpoint_freq: 50000
  terrainrun/LizardGranular-v6:
    eval_freq: 25000
    n_eval_episodes: 3
    eval_episode_steps: 400
    checkpoint_freq: 50000
  terrainrun/LizardTransition-v5:
    eval_freq: 25000
    n_eval_episodes: 3
    eval_episode_steps: 400
    checkpoint_freq: 50000
  terrainrun/LizardMultiTerrain-v5:
    eval_freq: 25000
    n_eval_episodes: 4
    eval_episode_steps: 400
    checkpoint_freq: 50000
  terrainrun/LizardTransition-v6:
    eval_freq: 25000
    n_eval_episodes: 3
    eval_episode_steps: 400
    checkpoint_freq: 50000
  terrainrun/LizardMultiTerrain-v6:
    eval_freq: 25000
    n_eval_episodes: 4
    eval_episode_steps: 400
    checkpoint_freq: 50000
