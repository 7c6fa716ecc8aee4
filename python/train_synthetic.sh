#!/bin/bash
# Regenerate the training data and the three evaluation sets, train the default weights, and
# evaluate them. From the repository root:
#     python/train_synthetic.sh
#     DEVICE=cuda STEPS=20000 BATCH=6 CROP="256 256" python/train_synthetic.sh     # on a GPU
# Environment: PY (default ~/.cache/dgor-gpu/venv/bin/python, the venv scripts/test.sh makes),
# DATA (/tmp/dgor), DEVICE (cpu), THREADS (2), STEPS (320, stage 3), BATCH (pairs per batch, 2),
# CROP ("128 128"), LR (3e-4), INIT (weights/dgornet-synthetic.safetensors; "" = from scratch),
# OUT ($DATA/stage3.safetensors).
# The defaults are the fine-tuning experiment of docs/RESULTS.md (three stages from the shipped
# weights, on this 2-core CPU). Its result did not beat the shipped weights on the evaluation
# sets, so it is not the default; OUT=weights/dgornet-synthetic.safetensors would make it so.
# Interrupted? Run it again: data already written is kept and training resumes from its
# checkpoint ($DATA/stage*.pt).
set -euo pipefail
PY=${PY:-${XDG_CACHE_HOME:-$HOME/.cache}/dgor-gpu/venv/bin/python}
DATA=${DATA:-/tmp/dgor}
DEVICE=${DEVICE:-cpu}
THREADS=${THREADS:-2}
STEPS=${STEPS:-320}
BATCH=${BATCH:-2}
CROP=${CROP:-128 128}
LR=${LR:-3e-4}
INIT=${INIT-weights/dgornet-synthetic.safetensors}
OUT=${OUT:-$DATA/stage3.safetensors}
export PYTHONPATH=python OMP_NUM_THREADS=$THREADS
synth() { [ -f "$1/dataset.json" ] || $PY -m dgornet.synthdata --out "$@"; }
synth "$DATA/train320" --seed 11 --sequences 40 --frames 6 --split train
synth "$DATA/train640" --seed 12 --sequences 10 --frames 4 --width 640 --height 512 --split train
synth "$DATA/test320" --seed 21 --sequences 12 --frames 2 --split test
[ -f "$DATA/eval/layered/set.json" ] || $PY -m dgornet.evalsets --out "$DATA/eval" \
    --synthetic "$DATA/test320" --sample-frames 16 --layered-frames 16 --seed 31
# Three stages, each a fine-tune of the one before (the first starts from the first shipped
# weights); each resumes from its own checkpoint if interrupted.
#  1. the paper's fusion loss, GT-based M target, holes in half of the inputs
#  2. + simulated dense stereo-network inputs, mask BCE weight 1
#  3. M trained only by its mask terms (a stereo-correctness classifier, trust class ×2), for
#     no harm where the stereo is right
COMMON=(--data "$DATA/train320" --data "$DATA/train640" --batch-pairs "$BATCH" --crop $CROP
        --lr "$LR" --threads "$THREADS" --device "$DEVICE" --holes-fraction 0.5
        --mask-target gt --no-mask-balance --checkpoint-every 20 --resume)
$PY -m dgornet.train "${COMMON[@]}" ${INIT:+--init "$INIT"} --steps 360 --stop-at 120 \
    --warmup 20 --seed 5 --checkpoint "$DATA/stage1.pt" --log "$DATA/stage1.jsonl" \
    --out "$DATA/stage1.safetensors"
$PY -m dgornet.train "${COMMON[@]}" --init "$DATA/stage1.safetensors" --steps 380 --stop-at 120 \
    --warmup 20 --seed 6 --network-fraction 0.4 --mask-weight 1.0 \
    --checkpoint "$DATA/stage2.pt" --log "$DATA/stage2.jsonl" --out "$DATA/stage2.safetensors"
$PY -m dgornet.train "${COMMON[@]}" --init "$DATA/stage2.safetensors" --steps "$STEPS" \
    --warmup 10 --seed 7 --network-fraction 0.4 --mask-weight 1.0 --mask-from-bce-only \
    --mask-pos-weight 2.0 --checkpoint "$DATA/stage3.pt" --log "$DATA/stage3.jsonl" \
    --out "$OUT"
for set in synthetic samples layered; do
  extra=()
  [ "$OUT" = weights/dgornet-synthetic.safetensors ] && [ "$set" = synthetic ] &&
    extra=(--figure docs/figures/refinement.png --eval-subset tests/data/synthetic_eval)
  $PY -m dgornet.evaluate --data "$DATA/eval/$set" --weights "$OUT" \
      --ablation "shipped=weights/dgornet-synthetic.safetensors" \
      --json "$DATA/results_$set.json" --tables "$DATA/tables_$set.md" "${extra[@]}"
done
