#!/usr/bin/env python3
"""Refine a folder of frames across a Ray cluster: one dgor_gpu.Refiner per worker actor.

    python examples/python/ray_sequences.py --left-dir L --disp-dir D --depth-dir Z --out-dir O
    python examples/python/ray_sequences.py ... --address auto --gpus-per-worker 1   # a cluster

Frames are paired by file stem as in `dgor-gpu refine --left-dir …` and written as
`<stem>.refined.exr` (and `<stem>.occlusion.exr` with --occlusion) into the output folder,
each through a temporary file renamed into place. A rerun skips frames whose output exists, as
the CLI's `--continue` does, so an interrupted job is finished by running it again.

The frame list is split into one shard per worker, round robin; each worker is a Ray actor that
creates its Refiner once (kernels compile once per worker) and refines its shard in order. On a
cluster the folders must be on storage every node sees. Without GPUs each worker runs on Mesa's
lavapipe; give it `--cpus-per-worker` cores. Needs `pip install ray ./bindings/python`.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import ray

LEFT_EXTENSIONS = {".png", ".jpg", ".jpeg", ".tif", ".tiff"}
MAP_EXTENSIONS = {".exr", ".pfm", ".png", ".tif", ".tiff", ".npy"}


def files_by_stem(folder: Path, extensions: set[str]) -> dict[str, Path]:
    found: dict[str, Path] = {}
    for path in sorted(folder.iterdir()):
        if not path.is_file() or path.suffix.lower() not in extensions:
            continue
        if path.stem.endswith((".refined", ".occlusion")):
            continue
        if path.stem in found:
            raise SystemExit(f"error: {folder}: two files have the stem {path.stem!r} "
                             f"({found[path.stem].name} and {path.name}); keep one")
        found[path.stem] = path
    return found


def pair_frames(left_dir: Path, disp_dir: Path, depth_dir: Path) -> list[tuple[str, str, str, str]]:
    """(stem, left, disparity, depth) for every stem present in all three folders."""
    for folder in (left_dir, disp_dir, depth_dir):
        if not folder.is_dir():
            raise SystemExit(f"error: {folder}: not a folder")
    lefts = files_by_stem(left_dir, LEFT_EXTENSIONS)
    disps = files_by_stem(disp_dir, MAP_EXTENSIONS)
    depths = files_by_stem(depth_dir, MAP_EXTENSIONS)
    frames = [(stem, str(lefts[stem]), str(disp), str(depths[stem]))
              for stem, disp in disps.items() if stem in lefts and stem in depths]
    unpaired = len(disps) - len(frames)
    if unpaired:
        print(f"warning: {unpaired} disparity files have no left image or depth with the same "
              "stem and are skipped", file=sys.stderr)
    if not frames:
        raise SystemExit(f"error: no stem has a left image, a disparity and a depth in "
                         f"{left_dir}, {disp_dir} and {depth_dir}")
    return frames


def refined_path(out_dir: Path, stem: str) -> Path:
    return out_dir / f"{stem}.refined.exr"


@ray.remote
class RefineWorker:
    """One Refiner (one device, compiled kernels, a plan per frame size) for a shard of frames."""

    def __init__(self, weights: str | None, adapter: str | None, depth_kind: str,
                 png_scale: float | None, occlusion: bool):
        import dgor_gpu

        self.dgor_gpu = dgor_gpu
        self.refiner = dgor_gpu.Refiner(weights=weights, adapter=adapter)
        self.depth_kind = depth_kind
        self.png_scale = png_scale
        self.occlusion = occlusion

    def adapter(self) -> str:
        return self.refiner.adapter

    def refine_shard(self, frames: list[tuple[str, str, str, str]], out_dir: str) -> dict:
        """Refines each frame whose output does not exist yet; returns counts and seconds."""
        dg = self.dgor_gpu
        out = Path(out_dir)
        done, skipped, started = 0, 0, time.monotonic()
        for stem, left, disp, depth in frames:
            target = refined_path(out, stem)
            if target.exists():
                skipped += 1
                continue
            refined = self.refiner.refine(
                dg.read_left(left),
                dg.read_map(disp, png_scale=self.png_scale),
                dg.read_map(depth, png_scale=self.png_scale),
                depth_kind=self.depth_kind,
            )
            if self.occlusion:
                dg.write_map(out / f"{stem}.occlusion.exr", refined.occlusion)
            # The refined map last: its presence is what marks the frame as finished.
            dg.write_map(target, refined.disparity)
            done += 1
        return {"adapter": self.refiner.adapter, "refined": done, "skipped": skipped,
                "seconds": time.monotonic() - started}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--left-dir", type=Path, required=True)
    p.add_argument("--disp-dir", type=Path, required=True)
    p.add_argument("--depth-dir", type=Path, required=True)
    p.add_argument("--out-dir", type=Path, required=True)
    p.add_argument("--depth-kind", choices=["depth", "inverse"], default="depth")
    p.add_argument("--png-scale", type=float, help="PNG maps store value × this (KITTI: 256)")
    p.add_argument("--weights", help="a DGORNet checkpoint (default: the built-in weights)")
    p.add_argument("--adapter", help="adapter name substring or index, on every worker")
    p.add_argument("--occlusion", action="store_true", help="also write <stem>.occlusion.exr")
    p.add_argument("--workers", type=int, default=2, help="Refiner actors (default 2)")
    p.add_argument("--gpus-per-worker", type=float, default=0.0,
                   help="GPUs Ray reserves per worker (0: lavapipe or a GPU Ray does not manage)")
    p.add_argument("--cpus-per-worker", type=float, default=1.0)
    p.add_argument("--address", help="an existing Ray cluster ('auto'); default: start a local one")
    p.add_argument("--num-cpus", type=int, help="CPUs of the local Ray instance")
    args = p.parse_args(argv)
    if args.workers < 1:
        p.error("--workers must be at least 1")
    if args.png_scale is not None and not args.png_scale > 0:
        p.error("--png-scale must be a positive number")

    frames = pair_frames(args.left_dir, args.disp_dir, args.depth_dir)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    todo = [f for f in frames if not refined_path(args.out_dir, f[0]).exists()]
    if not todo:
        print(f"all {len(frames)} frames are already refined in {args.out_dir}", file=sys.stderr)
        return 0

    if args.address:
        ray.init(address=args.address)
    else:
        ray.init(num_cpus=args.num_cpus, include_dashboard=False, log_to_driver=True)
    workers = min(args.workers, len(todo))
    actor = RefineWorker.options(num_cpus=args.cpus_per_worker, num_gpus=args.gpus_per_worker)
    pool = [actor.remote(args.weights, args.adapter, args.depth_kind, args.png_scale,
                         args.occlusion) for _ in range(workers)]
    shards = [todo[i::workers] for i in range(workers)]
    started = time.monotonic()
    try:
        results = ray.get([w.refine_shard.remote(s, str(args.out_dir))
                           for w, s in zip(pool, shards)])
    except ray.exceptions.RayTaskError as e:
        print(f"error: {e.cause if e.cause else e}", file=sys.stderr)
        return 1
    except ray.exceptions.RayActorError as e:
        print(f"error: a worker could not start or died: {e}", file=sys.stderr)
        return 1
    seconds = time.monotonic() - started
    refined = sum(r["refined"] for r in results)
    for i, r in enumerate(results):
        print(f"worker {i} on {r['adapter']}: {r['refined']} frames in {r['seconds']:.1f} s",
              file=sys.stderr)
    print(f"refined {refined} frames in {seconds:.1f} s with {workers} workers into "
          f"{args.out_dir}; {len(frames) - len(todo)} were already done", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
