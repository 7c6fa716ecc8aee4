"""Train DGORNet with the paper's semi-supervised loss and export a checkpoint.

    PYTHONPATH=python python -m dgornet.train --data /tmp/dgor/train [--scared ROOT] \
        --steps 500 --batch-pairs 4 --crop 96 96 --lr 1e-3 \
        --out weights/dgornet-synthetic.safetensors [--no-position-map] [--no-ofd]

Optimiser and schedule follow the paper: AdamW (weight decay 1e-4) with cosine annealing.
Two deliberate departures for the small CPU budget, both flags:
- `--lr` defaults to 1e-3 instead of the paper's 1e-4. The paper trains 10 epochs over 17k
  samples at batch 6 (~29k steps); a CPU run here has a few hundred steps, and 1e-4 moves the
  weights too little in that many steps. A short linear warm-up (`--warmup`) precedes the cosine.
- The heads start near "keep the coarse input": the OPM logit bias is +2 (M ≈ 0.88) and the
  DRM head starts at K ≈ 1, B ≈ 0 with small weights (so d̂ ≈ d). Training then only has to
  learn where and how to deviate (`--plain-init` turns this off).

A batch is `--batch-pairs` pairs of consecutive frames cropped at the same place (2× that many
crops); every crop gets the supervised and mask terms, the pairs give OFDLoss. `--crop full`
trains on whole frames (the first `--data` store's size), so the position map sees its range.

Inputs as users give them: `--holes-fraction` feeds the matcher's map with holes (s = 0) for
that share of the pairs. `--mask-target gt` supervises M with whether the stereo input is right
where ground truth exists (M_LRC elsewhere); `--no-mask-balance` drops WBCE's class balancing.
`--opm-bias` sets the initial OPM logit bias (M = σ(bias) before training).

Long runs: `--bf16` runs forward and backward under `torch.autocast(dtype=bfloat16)` (the loss
and the optimiser stay float32; the exported checkpoint is float32). `--checkpoint PATH` saves
model, optimiser, step and random state every `--checkpoint-every` steps (atomically);
`--resume` continues from it bit for bit in the batches drawn. `--init W.safetensors` starts from
exported weights (fine-tuning).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import time
from pathlib import Path

import numpy as np
import torch

from .data import FrameStore, load_synthetic, make_batch
from .export import export
from .losses import WEIGHTS, semi_supervised_loss
from .model import DGORNet


def init_model(n_pos: int, seed: int, plain: bool = False, opm_bias: float = 2.0) -> DGORNet:
    torch.manual_seed(seed)
    model = DGORNet(n_pos)
    if not plain:
        with torch.no_grad():
            model.opm.head.bias.fill_(opm_bias)
            model.drm.head.weight.mul_(0.1)
            model.drm.head.bias.copy_(torch.tensor([1.0, 0.0]))
    return model


def lr_at(step: int, steps: int, lr: float, warmup: int) -> float:
    if step < warmup:
        return lr * (step + 1) / warmup
    p = (step - warmup) / max(steps - warmup, 1)
    return 0.5 * lr * (1 + math.cos(math.pi * p))


def save_checkpoint(path, model, opt, step: int, rng: np.random.Generator, log: list) -> None:
    """Everything needed to resume after `step` steps, written atomically."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(dict(model=model.state_dict(), opt=opt.state_dict(), step=step,
                    rng=rng.bit_generator.state, torch_rng=torch.get_rng_state(), log=log,
                    n_pos=model.position_channels_per_axis), tmp)
    os.replace(tmp, path)


def train(stores: list[FrameStore], steps: int, batch_pairs: int = 4, crop=(96, 96),
          lr: float = 1e-3, warmup: int = 20, weight_decay: float = 1e-4, use_ofd: bool = True,
          n_pos: int = 4, seed: int = 0, log_path=None, plain_init: bool = False,
          log_every: int = 10, model: DGORNet | None = None,
          device: str = "cpu", holes_fraction: float = 0.0, mask_target: str = "lrc",
          mask_balance: bool = True, opm_bias: float = 2.0, bf16: bool = False,
          checkpoint=None, checkpoint_every: int = 50, resume: bool = False,
          stop_at: int | None = None, network_fraction: float = 0.0,
          mask_weight: float | None = None, mask_from_bce_only: bool = False,
          mask_pos_weight: float = 1.0,
          depth_alignment: str | None = None,
          keep_checkpoints: bool = False,
          reset_drm_head: bool = False,
          drm_lr_scale: float = 1.0, opm_lr_scale: float = 1.0) -> tuple[DGORNet, list[dict]]:
    """Run `steps` optimiser steps; returns the model (eval mode, on the CPU) and the per-step
    log. The batches are drawn on the CPU with numpy (deterministic by `seed`) and moved to
    `device`. With `checkpoint` and `resume`, a run continues where its checkpoint ended;
    `stop_at` ends this call after that many steps of the schedule (a time-boxed part of a run,
    checkpointed there). `keep_checkpoints` also keeps the weights of every checkpoint as
    `<checkpoint stem>.step<N>.pt`, to select on a validation set afterwards."""
    model = model if model is not None else init_model(n_pos, seed, plain_init, opm_bias)
    if depth_alignment is not None:
        model.depth_alignment = depth_alignment
    if reset_drm_head and not (resume and checkpoint and Path(checkpoint).exists()):
        # K = 1, B = 0 everywhere: with §2 step 3b, d̂ starts as the globally aligned depth
        with torch.no_grad():
            model.drm.head.weight.zero_()
            model.drm.head.bias.copy_(torch.tensor([1.0, 0.0]))
    model.to(device).train()
    # the DRM may learn more slowly than the OPM (`drm_lr_scale`): its local corrections of
    # the aligned depth are what generalises worst out of the training domain
    # `opm_lr_scale` 0 freezes the OPM (its BatchNorm statistics too: it stays in eval mode)
    # to train the DRM alone around a trained stereo weight
    groups = [dict(params=list(model.opm.parameters()), lr_scale=opm_lr_scale),
              dict(params=list(model.drm.parameters()), lr_scale=drm_lr_scale)]
    if opm_lr_scale == 0.0:
        model.opm.eval()
        for q in model.opm.parameters():
            q.requires_grad_(False)
        groups = groups[1:]
    opt = torch.optim.AdamW(groups, lr=lr, weight_decay=weight_decay)
    rng = np.random.default_rng(seed)
    log, start = [], 0
    if resume and checkpoint and Path(checkpoint).exists():
        ck = torch.load(checkpoint, map_location=device, weights_only=False)
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["opt"])
        rng.bit_generator.state = ck["rng"]
        torch.set_rng_state(ck["torch_rng"])
        start, log = ck["step"], ck["log"]
        print(f"resumed from {checkpoint} at step {start}", flush=True)
    t0 = time.time() - (log[-1]["elapsed_s"] if log else 0.0)
    fh = open(log_path, "a") if log_path else None
    autocast = torch.autocast(device_type=torch.device(device).type, dtype=torch.bfloat16,
                              enabled=bf16)
    try:
        end = steps if stop_at is None else min(stop_at, steps)
        for step in range(start, end):
            for g in opt.param_groups:
                g["lr"] = lr_at(step, steps, lr, warmup) * g.get("lr_scale", 1.0)
            b = {k: v.to(device) for k, v in make_batch(stores, rng, batch_pairs, crop, n_pos,
                                                        holes_fraction, mask_target,
                                                        network_fraction,
                                                        model.depth_alignment).items()}
            with autocast:
                out = model.forward_canvas(b["x"], b["pos"], b["d"], b["s"])
            out = {k: v.float() for k, v in out.items()}
            total, terms = semi_supervised_loss(out, b, use_ofd, mask_balance, mask_weight,
                                                mask_from_bce_only, mask_pos_weight)
            opt.zero_grad(set_to_none=True)
            total.backward()
            opt.step()
            rec = dict(step=step, total=float(total.detach()), lr=opt.param_groups[0]["lr"],
                       elapsed_s=round(time.time() - t0, 2), **terms)
            log.append(rec)
            if fh and (step % log_every == 0 or step == steps - 1):
                fh.write(json.dumps(rec) + "\n")
                fh.flush()
            if checkpoint and ((step + 1) % checkpoint_every == 0 or step + 1 == end):
                save_checkpoint(checkpoint, model, opt, step + 1, rng, log)
                if keep_checkpoints:
                    kept = Path(checkpoint).with_suffix(f".step{step + 1}.pt")
                    torch.save(dict(model=model.state_dict(), step=step + 1,
                                    depth_alignment=model.depth_alignment,
                                    n_pos=model.position_channels_per_axis), kept)
    finally:
        if fh:
            fh.close()
    return model.cpu().eval(), log


def drop_position_map(model: DGORNet) -> DGORNet:
    """`model` without its position map (N = 0): the OPM's first convolution keeps its image,
    d and s input channels and loses the 2N position channels; everything else is copied."""
    n = model.position_channels_per_axis
    out = DGORNet(0, model.depth_alignment)
    state = model.state_dict()
    w = state["opm.blocks.0.conv.weight"]
    state["opm.blocks.0.conv.weight"] = torch.cat([w[:, :3], w[:, 3 + 2 * n:]], dim=1)
    out.load_state_dict(state)
    return out


def summarise(log: list[dict], last: int = 50) -> dict:
    tail = log[-last:]
    keys = ["total"] + list(WEIGHTS)
    return {k: round(float(np.mean([r[k] for r in tail])), 4) for k in keys}


def git_commit() -> str:
    """`git rev-parse HEAD` of the repository holding this file, else of the working
    directory; "+dirty" is appended when the python/ tree has uncommitted changes."""
    for cwd in (Path(__file__).resolve().parent, Path.cwd()):
        try:
            head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                                  check=True, cwd=cwd).stdout.strip()
            dirty = subprocess.run(["git", "status", "--porcelain", "--", "python"],
                                   capture_output=True, text=True, cwd=cwd).stdout.strip()
            return head + ("+dirty (python/ had uncommitted changes)" if dirty else "")
        except Exception:
            continue
    return "unknown"


def main(argv=None) -> None:
    p = argparse.ArgumentParser(prog="python -m dgornet.train", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", action="append", default=[], help="synthdata directory (repeatable)")
    p.add_argument("--scared", action="append", default=[],
                   help="SCARED-style keyframe root (see dgornet.scared; repeatable)")
    p.add_argument("--scared-simulate-mono", action="store_true",
                   help="simulate monocular depth for keyframes without mono.tiff")
    p.add_argument("--steps", type=int, default=500)
    p.add_argument("--batch-pairs", type=int, default=4)
    p.add_argument("--crop", nargs="+", default=["96", "96"], metavar="H W | full",
                   help="crop size (multiples of 4), or `full` for whole frames")
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--warmup", type=int, default=20)
    p.add_argument("--weight-decay", type=float, default=1e-4)
    p.add_argument("--no-position-map", action="store_true", help="N = 0 (ablation w/o PE)")
    p.add_argument("--no-ofd", action="store_true", help="drop OFDLoss (ablation)")
    p.add_argument("--plain-init", action="store_true")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--device", default="cpu", help="torch device, e.g. cuda")
    p.add_argument("--holes-fraction", type=float, default=0.0,
                   help="share of pairs fed the matcher's map with holes (s = 0)")
    p.add_argument("--network-fraction", type=float, default=0.0,
                   help="share of pairs fed a simulated dense stereo-network map instead")
    p.add_argument("--mask-target", choices=("lrc", "gt"), default="lrc")
    p.add_argument("--mask-weight", type=float, default=None,
                   help="weight of the mask BCE term (default 0.25, the paper's)")
    p.add_argument("--mask-from-bce-only", action="store_true",
                   help="M gets no gradient from the disparity terms (a stereo-correctness "
                        "classifier, for no harm where the stereo is right)")
    p.add_argument("--mask-pos-weight", type=float, default=1.0,
                   help="weight of the 'trust the stereo' class in the plain BCE")
    p.add_argument("--no-mask-balance", action="store_true", help="plain BCE for the mask")
    p.add_argument("--opm-bias", type=float, default=2.0, help="initial OPM head logit bias")
    p.add_argument("--bf16", action="store_true", help="bfloat16 autocast for forward/backward")
    p.add_argument("--init", default=None, help="start from these exported weights")
    p.add_argument("--checkpoint", default=None, help="resumable training state (torch.save)")
    p.add_argument("--checkpoint-every", type=int, default=50)
    p.add_argument("--resume", action="store_true", help="continue from --checkpoint")
    p.add_argument("--stop-at", type=int, default=None,
                   help="stop (checkpointed) after this many steps of the schedule")
    p.add_argument("--out", required=True)
    p.add_argument("--log", default=None, help="JSON-lines training log")
    p.add_argument("--description", default=None)
    p.add_argument("--drm-lr-scale", type=float, default=1.0,
                   help="the DRM's learning rate relative to --lr")
    p.add_argument("--opm-lr-scale", type=float, default=1.0,
                   help="the OPM's learning rate × this; 0 freezes it (and its BatchNorm)")
    p.add_argument("--reset-drm-head", action="store_true",
                   help="start the DRM head at K = 1, B = 0 (with --depth-alignment: d̂ starts "
                        "as the aligned depth)")
    p.add_argument("--keep-checkpoints", action="store_true",
                   help="keep each checkpoint's weights as CHECKPOINT-stem.stepN.pt")
    p.add_argument("--depth-alignment", choices=("none", "robust-affine"), default=None,
                   help="MODEL.md §2 step 3b for the trained model (default: --init's, else none)")
    a = p.parse_args(argv)

    torch.set_num_threads(a.threads)
    try:
        import cv2
        cv2.setNumThreads(1)
    except ImportError:
        pass
    stores = [load_synthetic(d) for d in a.data]
    if a.scared:
        from .scared import load_keyframes
        stores += [load_keyframes(r, simulate_mono=a.scared_simulate_mono) for r in a.scared]
    if not stores:
        p.error("give at least one --data or --scared")
    n_pos = 0 if a.no_position_map else 4
    if a.crop == ["full"]:
        crop = None
    elif len(a.crop) == 2 and all(c.isdigit() and int(c) % 4 == 0 and int(c) > 0 for c in a.crop):
        crop = (int(a.crop[0]), int(a.crop[1]))
    else:
        p.error(f"--crop takes H W (positive multiples of 4) or `full`, got {' '.join(a.crop)}")
    resuming = a.resume and a.checkpoint and Path(a.checkpoint).exists()
    if a.log and not resuming:
        Path(a.log).write_text("")
    init = None
    if a.init:
        from .export import load
        init, _ = load(a.init)
        if init.position_channels_per_axis != n_pos and n_pos == 0:
            # the ablation without the position map starts from the same weights minus the
            # first layer's 2N position-map input channels (order [x, P, d, s], MODEL.md §4.1)
            init = drop_position_map(init)
            print(f"--init {a.init}: position-map inputs dropped for --no-position-map")
        if init.position_channels_per_axis != n_pos:
            p.error(f"--init {a.init} has N = {init.position_channels_per_axis}, this run {n_pos}")
    t0 = time.time()
    model, log = train(stores, a.steps, a.batch_pairs, crop, a.lr, a.warmup,
                       a.weight_decay, not a.no_ofd, n_pos, a.seed, a.log, a.plain_init,
                       device=a.device, log_every=1, model=init,
                       holes_fraction=a.holes_fraction, mask_target=a.mask_target,
                       mask_balance=not a.no_mask_balance, opm_bias=a.opm_bias, bf16=a.bf16,
                       checkpoint=a.checkpoint, checkpoint_every=a.checkpoint_every,
                       resume=a.resume, stop_at=a.stop_at,
                       network_fraction=a.network_fraction, mask_weight=a.mask_weight,
                       mask_from_bce_only=a.mask_from_bce_only,
                       mask_pos_weight=a.mask_pos_weight,
                       depth_alignment=a.depth_alignment,
                       keep_checkpoints=a.keep_checkpoints,
                       reset_drm_head=a.reset_drm_head,
                       drm_lr_scale=a.drm_lr_scale, opm_lr_scale=a.opm_lr_scale)
    wall = log[-1]["elapsed_s"] if log else time.time() - t0
    final = summarise(log)
    data_desc = "; ".join(
        [f"synthetic {d} ({json.loads((Path(d) / 'dataset.json').read_text())['sequences'].__len__()} seq)"
         for d in a.data] + [f"SCARED-style keyframes {r}" for r in a.scared])
    try:
        ds = json.loads((Path(a.data[0]) / "dataset.json").read_text()) if a.data else {}
        data_desc += (f"; generated by `python -m dgornet.synthdata --seed {ds.get('seed')} "
                      f"--sequences {len(ds.get('sequences', []))} --frames {ds.get('frames')} "
                      f"--width {ds.get('width')} --height {ds.get('height')}`") if ds else ""
    except Exception:
        pass
    cfg = dict(steps=a.steps, batch_pairs=a.batch_pairs, crop=list(a.crop), lr=a.lr,
               holes_fraction=a.holes_fraction, mask_target=a.mask_target,
               network_fraction=a.network_fraction, mask_weight=a.mask_weight,
               mask_from_bce_only=a.mask_from_bce_only, mask_pos_weight=a.mask_pos_weight,
               mask_balance=not a.no_mask_balance, opm_bias=a.opm_bias, bf16=a.bf16,
               init=a.init, depth_alignment=model.depth_alignment,
               reset_drm_head=a.reset_drm_head, drm_lr_scale=a.drm_lr_scale,
               opm_lr_scale=a.opm_lr_scale,
               warmup=a.warmup, weight_decay=a.weight_decay, ofd=not a.no_ofd,
               position_channels_per_axis=n_pos, seed=a.seed, device=a.device,
               wall_s=round(wall, 1))
    desc = a.description or (
        "DGORNet trained on synthetic stereo-laparoscopy data (dgornet.synthdata) with the "
        "paper's semi-supervised loss" + ("" if not a.no_ofd else " without OFDLoss")
        + ("" if n_pos else ", no position map") + f". Config: {json.dumps(cfg)}")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    meta = export(model.float(), a.out, {
        "placeholder": False,
        "description": desc,
        "training_data": data_desc,
        "commit": git_commit(),
        "final_losses": json.dumps(final),
    })
    print(json.dumps(dict(out=a.out, wall_s=round(wall, 1), final_losses=final, config=cfg)))
    for k, v in meta.items():
        print(f"  {k} = {v}")


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    main()
