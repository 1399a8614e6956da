#!/usr/bin/env bash
# Trains terrainrun/LizardMultiTerrain-v5 in the seven stages that made the shipped agent, each
# from the model the stage before passes on (docs/training.md, Runs; what each stage gave there):
#   1. the two specialists (agents/LizardSolid-v5, agents/LizardGranular-v5) distilled on this id
#      (terrainrun distill, 6 iterations of 32 episodes, seed 2): its final student
#   2. configs/ppo/multiterrain_crossing.yaml (sand to board only), seed 59: its final model
#   3. configs/ppo/multiterrain_edge.yaml (short episodes at the edge), seed 67, stopped at 752k steps
#      as the shipped run was (--n-timesteps 752000): its best model (the shipped run's: at 300k)
#   4. configs/ppo/multiterrain_all.yaml (every course), seed 73: its final model
#   5. configs/ppo/multiterrain_speed.yaml, seed 91: its checkpoint at 500k steps
#   6. configs/ppo/multiterrain_wide.yaml (individuals of 1.5 times Table 1's spread), seed 95:
#      its checkpoint at 200k steps
#   7. configs/ppo/multiterrain_wide_edge.yaml (every boundary 0.3-0.6 m ahead), seed 97: its final
#      model, the agent
# Every PPO stage runs with --n-envs 2. The shipped weights are not this file's output: stages 1-2
# ran on terrainrun/LizardMultiTerrain-v4 (with the v4 specialists) and were carried to v5 by
# `terrainrun migrate`; here every stage runs on the current id. A new run gives other weights.
#
# Usage (from anywhere; paths are relative to the repository root):
#   bash configs/stages/LizardMultiTerrain-v5.sh [--dry-run] [WORK_DIR]
# WORK_DIR (default runs/LizardMultiTerrain-v5-stages) gets one directory per stage: the run
# (<n>_<stage>/) and the agent `terrainrun evaluate --ship` makes of its chosen model
# (<n>_<stage>_agent/LizardMultiTerrain-v5/, evaluated on the way). Run again after an
# interruption: finished stages are skipped and an interrupted training resumes (train --resume).
# --dry-run prints the commands and runs none. TERRAINRUN names the program (default: terrainrun
# on PATH, else .venv/bin/terrainrun). Ship the result as the repository's agent with:
#   terrainrun evaluate --ship WORK_DIR/7_wide_edge/ppo/LizardMultiTerrain-v5_1 --which final \
#     --out agents --seconds 4 --write-readme
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/../.."
DRY=0
if [[ "${1:-}" == "--dry-run" ]]; then DRY=1; shift; fi
WORK="${1:-runs/LizardMultiTerrain-v5-stages}"
ENV_ID=terrainrun/LizardMultiTerrain-v5
NAME=LizardMultiTerrain-v5
if [[ -z "${TERRAINRUN:-}" ]]; then
    if command -v terrainrun >/dev/null; then TERRAINRUN=terrainrun; else TERRAINRUN=.venv/bin/terrainrun; fi
fi

step() {            # print the command; run it unless --dry-run
    echo "terrainrun $*"
    if [[ $DRY == 0 ]]; then "$TERRAINRUN" "$@"; fi
}

ship() {            # ship RUN WHICH STAGE: the agent <WORK>/<STAGE>_agent/<NAME> (skipped if it exists)
    local out="$WORK/$3_agent"
    if [[ $DRY == 0 && -f "$out/$NAME/model.zip" ]]; then echo "# $3: $out/$NAME exists"; return; fi
    step evaluate --ship "$1" --which "$2" --out "$out"
}

train_stage() {     # train_stage STAGE INIT_AGENT CONFIG SEED [more train options]
    local stage=$1 init=$2 config=$3 seed=$4
    shift 4
    local run="$WORK/$stage/ppo/${NAME}_1"
    if [[ $DRY == 0 && -d "$run" ]]; then
        step train --resume "$run"          # finished: says so and returns
    else
        step train --env "$ENV_ID" --config "$config" --init-from "$init" --n-envs 2 --seed "$seed" \
            --out "$WORK/$stage" "$@"
    fi
}

# 1. the student
student="$WORK/1_student/distill/${NAME}_1"
if [[ $DRY == 0 && -f "$student/distill.json" ]]; then
    echo "# 1_student: $student exists"
elif [[ $DRY == 0 && -d "$student" ]]; then
    echo "$student is incomplete (no distill.json): remove it and run again" >&2
    exit 2
else
    step distill --env "$ENV_ID" --solid agents/LizardSolid-v5 --granular agents/LizardGranular-v5 \
        --iterations 6 --episodes 32 --seed 2 --out "$WORK/1_student"
fi
ship "$student" final 1_student

# 2-7. PPO, each stage from the agent the one before passed on
train_stage 2_crossing "$WORK/1_student_agent/$NAME" configs/ppo/multiterrain_crossing.yaml 59
ship "$WORK/2_crossing/ppo/${NAME}_1" final 2_crossing
train_stage 3_edge "$WORK/2_crossing_agent/$NAME" configs/ppo/multiterrain_edge.yaml 67 --n-timesteps 752000
ship "$WORK/3_edge/ppo/${NAME}_1" best 3_edge
train_stage 4_all "$WORK/3_edge_agent/$NAME" configs/ppo/multiterrain_all.yaml 73
ship "$WORK/4_all/ppo/${NAME}_1" final 4_all
train_stage 5_speed "$WORK/4_all_agent/$NAME" configs/ppo/multiterrain_speed.yaml 91
ship "$WORK/5_speed/ppo/${NAME}_1" checkpoint_500000 5_speed
train_stage 6_wide "$WORK/5_speed_agent/$NAME" configs/ppo/multiterrain_wide.yaml 95
ship "$WORK/6_wide/ppo/${NAME}_1" checkpoint_200000 6_wide
train_stage 7_wide_edge "$WORK/6_wide_agent/$NAME" configs/ppo/multiterrain_wide_edge.yaml 97
ship "$WORK/7_wide_edge/ppo/${NAME}_1" final 7_wide_edge
echo "# the agent: $WORK/7_wide_edge_agent/$NAME"
