#!/bin/bash
# Regenerate the synthetic data, train the default weights, train the ablations (full, w/o PE,
# w/o OFDLoss) at an equal reduced budget, and evaluate everything. From the repository root:
#     python/train_synthetic.sh
#     DEVICE=cuda STEPS=20000 ABL_STEPS=5000 BATCH=6 CROP="256 320" python/train_synthetic.sh  # GPU
# Environment: PY (default /opt/dgorpy/bin/python), DATA (/tmp/dgor), DEVICE (cpu),
# STEPS (500, shipped weights), ABL_STEPS (200, each ablation run), BATCH (pairs per batch, 4),
# CROP ("96 96"), LR (1e-3). The CPU defaults are what produced weights/dgornet-synthetic.safetensors
# and docs/RESULTS.md (there the three ablation runs ran concurrently, one thread each).
set -euo pipefail
PY=${PY:-/opt/dgorpy/bin/python}
DATA=${DATA:-/tmp/dgor}
DEVICE=${DEVICE:-cpu}
STEPS=${STEPS:-500}
ABL_STEPS=${ABL_STEPS:-200}
BATCH=${BATCH:-4}
CROP=${CROP:-96 96}
LR=${LR:-1e-3}
export PYTHONPATH=python OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
[ -f "$DATA/train/dataset.json" ] || $PY -m dgornet.synthdata --out "$DATA/train" --seed 1 --sequences 16 --frames 16 --split train
[ -f "$DATA/test/dataset.json" ] || $PY -m dgornet.synthdata --out "$DATA/test" --seed 2 --sequences 8 --frames 4 --split test
COMMON="--data $DATA/train --batch-pairs $BATCH --crop $CROP --lr $LR --warmup 20 --seed 0 --threads 1 --device $DEVICE"
$PY -m dgornet.train $COMMON --steps "$STEPS" --out weights/dgornet-synthetic.safetensors --log "$DATA/log_full.jsonl"
$PY -m dgornet.train $COMMON --steps "$ABL_STEPS" --out "$DATA/short_full.safetensors" --log "$DATA/log_short_full.jsonl"
$PY -m dgornet.train $COMMON --steps "$ABL_STEPS" --no-position-map --out "$DATA/short_nope.safetensors" --log "$DATA/log_short_nope.jsonl"
$PY -m dgornet.train $COMMON --steps "$ABL_STEPS" --no-ofd --out "$DATA/short_noofd.safetensors" --log "$DATA/log_short_noofd.jsonl"
$PY -m dgornet.evaluate --data "$DATA/test" --weights weights/dgornet-synthetic.safetensors \
    --json docs/results.json --tables "$DATA/tables_main.md" \
    --figure docs/figures/refinement.png --eval-subset tests/data/synthetic_eval
$PY -m dgornet.evaluate --data "$DATA/test" --weights "$DATA/short_full.safetensors" \
    --name "full ($ABL_STEPS steps)" \
    --ablation "w/o PE=$DATA/short_nope.safetensors" \
    --ablation "w/o OFDLoss=$DATA/short_noofd.safetensors" \
    --json docs/results_ablation.json --tables "$DATA/tables_ablation.md"
