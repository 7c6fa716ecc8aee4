#!/bin/bash
# Regenerate the training data, the validation sets and the three evaluation sets, train the
# default weights, and evaluate them. From the repository root of a git clone:
#     python/train_synthetic.sh
#     DEVICE=cuda THREADS=8 python/train_synthetic.sh          # on a GPU (same recipe)
# Environment: PY (default ~/.cache/dgor-gpu/venv/bin/python, the venv scripts/test.sh makes),
# DATA (/tmp/dgor), DEVICE (cpu), THREADS (1: the shipped weights were made with one thread,
# which makes the run bit-reproducible), OUT ($DATA/dgornet-synthetic.safetensors;
# OUT=weights/dgornet-synthetic.safetensors replaces the default weights and refreshes the
# figure and the committed evaluation subset).
# The recipe of the default weights (weights/README.md, docs/RESULTS.md):
#  0. start from the first weights (commit c018fee, read from git history);
#  1. depth alignment on (MODEL.md §2 step 3b), the DRM head set to K = 1, B = 0 and frozen
#     (--drm-lr-scale 0: d̂ is the robustly aligned depth), M trained by its mask terms only
#     (a stereo-correctness classifier, trust class ×2): 200 steps of a 600-step schedule;
#  2. M trained by the fusion L1 as well, 350 steps;
#  3. the OPM head bias shifted by +0.5, the value chosen on the validation sets (never on
#     the evaluation sets);
#  4. format version 3: MODEL.md §4.4's fill alignment (`export --fill-alignment
#     trusted-dense`, same tensors), chosen on the validation sets by
#     python/tools/fill_study.py --round dense.
# RECIPE=seeds trains the shipped recipe with four more seed pairs and scores all five (below).
# RECIPE=budget trains the larger-budget candidate instead (weights issue, item 3: at least 20×
# the first weights' 18 M pixel-steps, crops of 256 px and a whole-frame phase): stage 1 as
# above (seed 20), then 740 steps at 256² crops (seed 21), then 120 steps on whole 320×256
# frames at lr 1e-4 (seed 22) — 369.7 M pixel-steps. It exports the OPM bias shifts 0 … 2.0
# and evaluates them on the validation sets only, to choose among them; ~2.5 h at two threads
# here, minutes on a GPU (DEVICE=cuda). Run to the end on 2026-12-18, it did not beat the
# default out of family and is not shipped (docs/RESULTS.md "The budget run").
# Interrupted? Run it again: data already written is kept and each stage resumes from its
# checkpoint ($DATA/stage*.pt, $DATA/budget/*.pt).
set -euo pipefail
PY=${PY:-${XDG_CACHE_HOME:-$HOME/.cache}/dgor-gpu/venv/bin/python}
DATA=${DATA:-/tmp/dgor}
DEVICE=${DEVICE:-cpu}
THREADS=${THREADS:-1}
OUT=${OUT:-$DATA/dgornet-synthetic.safetensors}
export PYTHONPATH=python OMP_NUM_THREADS=$THREADS
mkdir -p "$DATA"
synth() { [ -f "$1/dataset.json" ] || $PY -m dgornet.synthdata --out "$@"; }
synth "$DATA/train320" --seed 11 --sequences 40 --frames 6 --split train
synth "$DATA/train640" --seed 12 --sequences 10 --frames 4 --width 640 --height 512 --split train
synth "$DATA/test320" --seed 21 --sequences 12 --frames 2 --split test
synth "$DATA/val320" --seed 13 --sequences 6 --frames 2 --split train
# the evaluation sets (reported) and the validation sets (to select on: training photographs,
# other seeds)
[ -f "$DATA/eval/layered/set.json" ] || $PY -m dgornet.evalsets --out "$DATA/eval" \
    --synthetic "$DATA/test320" --sample-frames 16 --layered-frames 16 --seed 31
[ -f "$DATA/val/layered/set.json" ] || $PY -m dgornet.evalsets --validation --out "$DATA/val" \
    --synthetic "$DATA/val320" --sample-frames 12 --layered-frames 12 --seed 41
FIRST="$DATA/first-weights.safetensors"
[ -f "$FIRST" ] || git show c018fee:weights/dgornet-synthetic.safetensors > "$FIRST"
TRAIN=(--data "$DATA/train320" --data "$DATA/train640")
COMMON=(--batch-pairs 3 --crop 128 128
        --lr 3e-4 --warmup 20 --threads "$THREADS" --device "$DEVICE" --holes-fraction 0.5
        --network-fraction 0.4 --mask-target gt --no-mask-balance --mask-weight 1.0
        --mask-pos-weight 2.0 --drm-lr-scale 0.0 --checkpoint-every 50 --resume)
if [ "${RECIPE:-default}" = seeds ]; then
  # The shipped recipe again with other seed pairs (the weights issue, item 4: mean ± sd over
  # five seeds with the shipped 10/11), each into $DATA/seeds/ (resumable), then every
  # evaluation set scored with all of them in one `dgornet.baselines` run:
  # $DATA/seeds/baselines_<set>.json (python/tools/seed_summary.py gives mean ± sd).
  S="$DATA/seeds"
  mkdir -p "$S"
  for pair in ${SEEDS:-20:21 30:31 40:41 50:51}; do
    a=${pair%%:*} b=${pair##*:}
    [ -f "$S/s${a}_$b.safetensors" ] && continue
    $PY -m dgornet.train "${TRAIN[@]}" "${COMMON[@]}" --init "$FIRST" --depth-alignment robust-affine \
        --reset-drm-head --mask-from-bce-only --steps 600 --stop-at 200 --seed "$a" \
        --checkpoint "$S/s${a}_stage1.pt" --log "$S/s${a}_stage1.jsonl" --out "$S/s${a}_stage1.safetensors"
    $PY -m dgornet.train "${TRAIN[@]}" "${COMMON[@]}" --init "$S/s${a}_stage1.safetensors" --steps 350 \
        --seed "$b" --checkpoint "$S/s${b}_stage2.pt" --log "$S/s${b}_stage2.jsonl" \
        --out "$S/s${b}_stage2.safetensors"
    $PY -m dgornet.export --shift-opm-bias 0.5 "$S/s${b}_stage2.safetensors" "$S/s${a}_$b.safetensors"
  done
  [ -f "$DATA/eval/independent/set.json" ] || $PY -m dgornet.independent --out "$DATA/eval/independent"
  # scored as the shipped weights are: format version 3 (step 4), copies in $S/v3/
  mkdir -p "$S/v3"
  weights=(--weights weights/dgornet-synthetic.safetensors)
  for f in "$S"/s*_*.safetensors; do
    case $f in *stage*) continue ;; esac
    $PY -m dgornet.export --fill-alignment trusted-dense "$f" "$S/v3/${f##*/}" > /dev/null
    weights+=(--weights "$S/v3/${f##*/}")
  done
  for set in synthetic samples layered independent; do
    $PY -m dgornet.baselines --data "$DATA/eval/$set" "${weights[@]}" --threads "$THREADS" \
        --json "$S/baselines_$set.json" > "$S/baselines_$set.md"
  done
  exit 0
fi
if [ "${RECIPE:-default}" = budget ]; then
  B="$DATA/budget"
  mkdir -p "$B"
  $PY -m dgornet.train "${TRAIN[@]}" "${COMMON[@]}" --init "$FIRST" --depth-alignment robust-affine \
      --reset-drm-head --mask-from-bce-only --steps 600 --stop-at 200 --seed 20 \
      --checkpoint "$B/stage1.pt" --log "$B/stage1.jsonl" --out "$B/stage1.safetensors"
  $PY -m dgornet.train "${TRAIN[@]}" "${COMMON[@]}" --crop 256 256 --checkpoint-every 20 \
      --init "$B/stage1.safetensors" --steps 740 --seed 21 \
      --checkpoint "$B/stage2.pt" --log "$B/stage2.jsonl" --out "$B/stage2.safetensors"
  $PY -m dgornet.train --data "$DATA/train320" "${COMMON[@]}" --crop full --lr 1e-4 \
      --warmup 10 --checkpoint-every 10 --init "$B/stage2.safetensors" --steps 120 --seed 22 \
      --checkpoint "$B/stage3.pt" --log "$B/stage3.jsonl" --out "$B/stage3.safetensors"
  for bias in 0.0 0.5 1.0 1.5 2.0; do
    $PY -m dgornet.export --shift-opm-bias "$bias" "$B/stage3.safetensors" "$B/final_b$bias.safetensors"
    for set in synthetic samples layered; do
      $PY -m dgornet.evaluate --data "$DATA/val/$set" --weights "$B/final_b$bias.safetensors" \
          --json "$B/val_b${bias}_$set.json" --tables "$B/val_b${bias}_$set.md"
    done
  done
  exit 0
fi
$PY -m dgornet.train "${TRAIN[@]}" "${COMMON[@]}" --init "$FIRST" --depth-alignment robust-affine \
    --reset-drm-head --mask-from-bce-only --steps 600 --stop-at 200 --seed 10 \
    --checkpoint "$DATA/stage1.pt" --log "$DATA/stage1.jsonl" --out "$DATA/stage1.safetensors"
$PY -m dgornet.train "${TRAIN[@]}" "${COMMON[@]}" --init "$DATA/stage1.safetensors" --steps 350 --seed 11 \
    --checkpoint "$DATA/stage2.pt" --log "$DATA/stage2.jsonl" --out "$DATA/stage2.safetensors"
$PY -m dgornet.export --shift-opm-bias 0.5 "$DATA/stage2.safetensors" "$DATA/shifted.safetensors"
$PY -m dgornet.export --fill-alignment trusted-dense "$DATA/shifted.safetensors" "$OUT"
for set in synthetic samples layered; do
  extra=()
  [ "$OUT" = weights/dgornet-synthetic.safetensors ] && [ "$set" = synthetic ] &&
    extra=(--figure docs/figures/refinement.png --eval-subset tests/data/synthetic_eval)
  $PY -m dgornet.evaluate --data "$DATA/eval/$set" --weights "$OUT" \
      --ablation "first weights (2026-12-12)=$FIRST" \
      --json "$DATA/results_$set.json" --tables "$DATA/tables_$set.md" "${extra[@]}"
done
