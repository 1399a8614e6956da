# terrainrun/LizardMultiTerrain-v5 in stages: the shipped agent is the two specialists distilled on
# this id, then PPO stages, each fine-tuning the model the stage before passes on (docs/training.md,
# Runs, says what each stage gave). Run them all, in order, with
#   terrainrun train --config configs/ppo/multiterrain.yaml --stages [--out DIR] [--dry-run]
# or one with --stage NAME (terrainrun train --help). DIR (default runs/LizardMultiTerrain-v5-stages)
# gets <n>_<name>/ (the stage's run) and <n>_<name>_agent/LizardMultiTerrain-v5/ (the agent made of
# the model it passes on, what the next stage starts from). Run the command again after an
# interruption: a finished stage (its final model and the sha256 its run recorded) is skipped, an
# interrupted one resumes. The shipped weights are not this file's output: the stages up to the
# crossing ran on v4 and were carried to v5 (their agents' training_meta.json); a new run gives
# other weights.
#
# The block is RL Zoo's (its keys and the PPO keywords) with terrainrun train's own settings under
# `terrainrun:`, as in lizard.yaml; it is what the stages share, and what RL Zoo (--conf-file) and
# `terrainrun train --config` without --stages train: PPO on every course (the id's own course
# weights), the stage `all`. Each stage gives only the keys it changes: a PPO keyword, a Zoo key or
# a terrainrun setting replaces the block's value; env_kwargs are set key by key over the block's
# (as --env-kwargs sets them). A stage also has
#   name        a directory name (lower case, digits, _), unique
#   seed        the stage's seed
#   init_from   previous (the agent the stage before passes on), an agent directory, or none: from
#               scratch
#   passes_on   the model of its run that the next stage starts from: final (default), best or
#               checkpoint_<timesteps>
#   distill     instead of PPO, `terrainrun distill`'s options (its config: lizard.yaml's block)
#   optional    true: only --stage NAME runs it (an experiment kept for the record), not --stages
# Every PPO stage runs with 2 environment processes (n_envs 2).
terrainrun/LizardMultiTerrain-v5:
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

# terrainrun train's own settings (RL Zoo reads only the block above), and the stages
terrainrun:
  terrainrun/LizardMultiTerrain-v5:
    eval_freq: 50000
    n_eval_episodes: 8
    eval_episode_steps: 800
    checkpoint_freq: 100000
    critic_warmup_timesteps: 50000
    stages:
      # 1. the specialists (agents/LizardSolid-v5, agents/LizardGranular-v5) distilled by DAgger
      - name: student
        seed: 2
        distill: {iterations: 6, episodes: 32}
      # 2. sand to board only; the critic trains alone for the first 100k steps (the student's
      #    critic was fitted to teacher-led episodes: without it a fine-tune lost half its speed)
      - name: crossing
        seed: 59
        init_from: previous
        n_timesteps: 500000
        env_kwargs: {course_weights: {granular_to_solid: 1.0}}
        eval_freq: 25000
        checkpoint_freq: 50000
        critic_warmup_timesteps: 100000
      # 3. short sand-to-board episodes (the edge 0.3-0.6 m ahead, 240 control steps = 1.2 s: about
      #    a third of the steps at the edge), stopped at 752k steps as the shipped run was; its best
      #    model (the shipped run's: at 300k) goes on
      - name: edge
        seed: 67
        init_from: previous
        passes_on: best
        n_timesteps: 752000
        env_kwargs: {course_weights: {granular_to_solid: 1.0}, transition_distance_range_m: [0.3, 0.6]}
        episode_steps: 240
        checkpoint_freq: 125000
      # 4. every course (the block as it is): wins back the speed the edge stage lost on the surfaces
      - name: all
        seed: 73
        init_from: previous
      # 5. every course, sand to board twice as likely, a lower learning rate and twice the rollout;
      #    its 500k checkpoint goes on
      - name: speed
        seed: 91
        init_from: previous
        passes_on: checkpoint_500000
        n_timesteps: 800000
        n_steps: 4096
        batch_size: 512
        learning_rate: 5.0e-5
        env_kwargs: {course_weights: {solid: 1.0, granular: 1.0, solid_to_granular: 1.0, granular_to_solid: 2.0}}
        eval_freq: 100000
      # 6. the same on individuals of 1.5 times Table 1's spread before the 2-sd clip; its 200k
      #    checkpoint goes on
      - name: wide
        seed: 95
        init_from: previous
        passes_on: checkpoint_200000
        n_timesteps: 600000
        n_steps: 4096
        batch_size: 512
        learning_rate: 5.0e-5
        env_kwargs: {course_weights: {solid: 1.0, granular: 1.0, solid_to_granular: 1.0, granular_to_solid: 2.0},
                     morphology_sd_scale: 1.5}
        eval_freq: 100000
      # 7. sand to board four times as likely, every boundary 0.3-0.6 m ahead (1000-step episodes:
      #    the rest on the second surface); its final model is the agent
      - name: wide_edge
        seed: 97
        init_from: previous
        n_timesteps: 400000
        n_steps: 4096
        batch_size: 512
        learning_rate: 5.0e-5
        env_kwargs: {course_weights: {solid: 1.0, granular: 1.0, solid_to_granular: 1.0, granular_to_solid: 4.0},
                     morphology_sd_scale: 1.5, transition_distance_range_m: [0.3, 0.6]}
        eval_freq: 100000
      # 8. not shipped: stage 7's task with smaller, steadier updates (learning rate 2e-5, rollouts of
      #    8192 steps per env, minibatches of 1024), the critic kept (no warm-up), from the shipped agent
      - name: polish
        optional: true
        seed: 99
        init_from: agents/LizardMultiTerrain-v5
        n_timesteps: 400000
        n_steps: 8192
        batch_size: 1024
        learning_rate: 2.0e-5
        env_kwargs: {course_weights: {solid: 1.0, granular: 1.0, solid_to_granular: 1.0, granular_to_solid: 4.0},
                     morphology_sd_scale: 1.5, transition_distance_range_m: [0.3, 0.6]}
        eval_freq: 100000
        critic_warmup_timesteps: 0
