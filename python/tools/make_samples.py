"""Writes samples/: one synthetic 320×256 stereo-laparoscopy-like frame for the README's run
command. A bumpy tissue surface with a surgical tool in front of it, seen by a stereo camera
(focal 300 px, baseline 5 mm), gives:

    left.png      the left image, 8-bit RGB (shaded tissue with vessels, a metal shaft)
    disp.exr      a coarse disparity as a stereo matcher leaves it: noisy, with the left border
                  and half of the occluded band invalid (0), the other half fattened from the tool,
                  and NaN at specular highlights (float32, channel Y, ZIP)
    depth.exr     a monocular depth up to scale and shift, smooth at edges (half, channel Y, ZIP)
    gt.exr        the true disparity (float32, channel Y, ZIP), for `dgor-gpu eval`
    occluded.png  the pixels the right camera cannot see (255), for `eval --mask`

Usage, from the repository root (needs numpy, OpenEXR and opencv-python-headless):
    python python/tools/make_samples.py [--out samples]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np
import OpenEXR

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from dgornet.samplegen import SAMPLE_SEED, make_frame  # noqa: E402

def exr(path: Path, values: np.ndarray) -> None:
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"Y": values}) as f:
        f.write(str(path))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="samples")
    out = Path(parser.parse_args().out)
    out.mkdir(parents=True, exist_ok=True)
    fr = make_frame(SAMPLE_SEED)
    left, coarse, mono, gt, hidden = fr["left"], fr["coarse"], fr["mono"], fr["gt"], fr["hidden"]

    cv2.imwrite(str(out / "left.png"), left[..., ::-1])
    exr(out / "disp.exr", coarse.astype(np.float32))
    exr(out / "depth.exr", mono.astype(np.float16))
    exr(out / "gt.exr", gt.astype(np.float32))
    cv2.imwrite(str(out / "occluded.png"), (hidden * 255).astype(np.uint8))
    invalid = ~np.isfinite(coarse) | (coarse <= 0)
    print(f"disparity {np.nanmin(gt):.1f}–{np.nanmax(gt):.1f} px; occluded {hidden.mean():.1%}; "
          f"invalid coarse {invalid.mean():.1%}")
    for p in sorted(out.iterdir()):
        print(f"{p}  {p.stat().st_size} bytes")


if __name__ == "__main__":
    main()
