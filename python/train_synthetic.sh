#!/bin/bash
# Regenerate the training data and the three evaluation sets, train the default weights, and
# evaluate them. From the repository root:
#     python/train_synthetic.sh
#     DEVICE=cuda STEPS=20000 BATCH=6 CROP="256 256" python/train_synthetic.sh     # on a GPU
# Environment: PY (default ~/.cache/dgor-gpu/venv/bin/python, the venv scripts/test.sh makes),
# DATA (/tmp/dgor), DEVICE (cpu), THREADS (2), STEPS (360), BATCH (pairs per batch, 2),
# CROP ("128 128"), LR (3e-4), INIT (weights/dgornet-synthetic-v1.safetensors; "" = from scratch).
# The defaults are what produced weights/dgornet-synthetic.safetensors (weights/README.md):
# a fine-tune of the first weights on the wider data, on this 2-core CPU.
# Interrupted? Run it again: data already written is kept and training resumes from its
# checkpoint ($DATA/main.pt).
set -euo pipefail
PY=${PY:-${XDG_CACHE_HOME:-$HOME/.cache}/dgor-gpu/venv/bin/python}
DATA=${DATA:-/tmp/dgor}
DEVICE=${DEVICE:-cpu}
THREADS=${THREADS:-2}
STEPS=${STEPS:-360}
BATCH=${BATCH:-2}
CROP=${CROP:-128 128}
LR=${LR:-3e-4}
INIT=${INIT-weights/dgornet-synthetic-v1.safetensors}
export PYTHONPATH=python OMP_NUM_THREADS=$THREADS
synth() { [ -f "$1/dataset.json" ] || $PY -m dgornet.synthdata --out "$@"; }
synth "$DATA/train320" --seed 11 --sequences 40 --frames 6 --split train
synth "$DATA/train640" --seed 12 --sequences 10 --frames 4 --width 640 --height 512 --split train
synth "$DATA/test320" --seed 21 --sequences 12 --frames 2 --split test
[ -f "$DATA/eval/layered/set.json" ] || $PY -m dgornet.evalsets --out "$DATA/eval" \
    --synthetic "$DATA/test320" --sample-frames 16 --layered-frames 16 --seed 31
$PY -m dgornet.train --data "$DATA/train320" --data "$DATA/train640" ${INIT:+--init "$INIT"} \
    --steps "$STEPS" --batch-pairs "$BATCH" --crop $CROP --lr "$LR" --warmup 20 --seed 5 \
    --threads "$THREADS" --device "$DEVICE" --holes-fraction 0.5 --mask-target gt \
    --no-mask-balance --checkpoint "$DATA/main.pt" --checkpoint-every 20 --resume \
    --log "$DATA/main.jsonl" --out weights/dgornet-synthetic.safetensors
for set in synthetic samples layered; do
  extra=()
  [ "$set" = synthetic ] && extra=(--figure docs/figures/refinement.png --eval-subset tests/data/synthetic_eval)
  $PY -m dgornet.evaluate --data "$DATA/eval/$set" --weights weights/dgornet-synthetic.safetensors \
      --json "docs/results_$set.json" --tables "$DATA/tables_$set.md" "${extra[@]}"
done
