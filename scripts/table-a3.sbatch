#!/bin/bash
#SBATCH --job-name=table-a3-submit
#SBATCH --cpus-per-task=1
#SBATCH --time=00:10:00
# Table A.3 (or any grid of scripts/silo.in) on Slurm: one array task per run
# of the sweep's plan. Submitted (or run with bash), this script plans the
# sweep and submits two arrays of itself: the settle runs, then the cells,
# which wait for them (--dependency=afterok). Each task runs
# `lmpgran sweep run --task N`; 120 s before its time limit, or when Slurm
# preempts or requeues it, the run checkpoints, and the requeued task
# resumes from the checkpoint. Finished cells are skipped when resubmitted.
#
#   sbatch scripts/table-a3.sbatch [GRID [DIR]]
#       GRID default golden/thesis/table_a3.csv, DIR default table-a3
# Environment (passed on to the tasks):
#   LMPGRAN     the binary (default: lmpgran on PATH)
#   SCRIPT      the script (default scripts/silo.in)
#   SWEEP_VARS  more sweep arguments for every task, e.g. "-var drain 3000000"
#   SWEEP_TIME  time limit of each task (default 2-00:00:00)
#   SWEEP_CPUS  threads per task (default 1)
#   SWEEP_WAIT  1: wait until every cell task has ended (sbatch --wait)
# Afterwards: lmpgran sweep collect DIR
set -uo pipefail
GRID=${1:-golden/thesis/table_a3.csv}
OUT=${2:-table-a3}
LMPGRAN=${LMPGRAN:-lmpgran}
SCRIPT=${SCRIPT:-scripts/silo.in}
SWEEP_VARS=${SWEEP_VARS:-}
SWEEP_CPUS=${SWEEP_CPUS:-1}

if [ "${SWEEP_ROLE:-}" = task ]; then
    # The runner in the background: the batch shell, which alone gets the
    # time-limit warning (B:TERM), hands it on. (A requeue or cancel
    # signals every process; a repeat within a second is one request.)
    # shellcheck disable=SC2086
    "$LMPGRAN" sweep run "$GRID" --script "$SCRIPT" --out "$OUT" \
        --task "$SLURM_ARRAY_TASK_ID" --threads "$SWEEP_CPUS" $SWEEP_VARS &
    pid=$!
    warned=0
    trap 'warned=1; kill -TERM $pid 2>/dev/null' TERM
    wait $pid
    rc=$?
    while kill -0 $pid 2>/dev/null; do
        wait $pid
        rc=$?
    done
    if [ "$warned" = 1 ] && [ "$rc" -ge 128 ]; then
        # Checkpointed on the time-limit warning: back in the queue to go
        # on (a requeue by Slurm itself has already put it there).
        state=$(squeue -h -j "$SLURM_JOB_ID" -o %T 2>/dev/null)
        if [ "$state" = RUNNING ]; then
            scontrol requeue "$SLURM_JOB_ID" || true
        fi
    fi
    exit $rc
fi

# Submitter: plan, then the two arrays.
set -e
# shellcheck disable=SC2086
"$LMPGRAN" sweep plan "$GRID" --script "$SCRIPT" --out "$OUT" $SWEEP_VARS
# shellcheck disable=SC1091
. "$OUT/tasks.env"
self=$(readlink -f "${BASH_SOURCE[0]}")
# Under sbatch this is Slurm's copy of the script; the tasks get a copy of it.
common=(--parsable --requeue --signal=B:TERM@120 --open-mode=append
    --cpus-per-task="$SWEEP_CPUS" --time="${SWEEP_TIME:-2-00:00:00}"
    --export=ALL,SWEEP_ROLE=task,LMPGRAN="$LMPGRAN",SCRIPT="$SCRIPT",SWEEP_CPUS="$SWEEP_CPUS"
    --output="$OUT/slurm-%A_%a.out")
dep=()
if [ -n "$SWEEP_SETTLE_TASKS" ]; then
    settle=$(sbatch "${common[@]}" --job-name=lmpgran-settle --array="$SWEEP_SETTLE_TASKS" "$self" "$GRID" "$OUT")
    settle=${settle%%;*}
    echo "table-a3: settle runs: job $settle (tasks $SWEEP_SETTLE_TASKS)"
    dep=(--dependency=afterok:"$settle")
fi
wait=()
if [ "${SWEEP_WAIT:-0}" = 1 ]; then
    wait=(--wait)
fi
echo "table-a3: cells: tasks $SWEEP_CELL_TASKS${dep:+ after job $settle}"
sbatch "${common[@]}" "${dep[@]}" "${wait[@]}" --job-name=lmpgran-cells \
    --array="$SWEEP_CELL_TASKS" "$self" "$GRID" "$OUT"
