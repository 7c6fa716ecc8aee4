"""Checkpoint I/O of docs/MODEL.md §6: `export` writes `model.state_dict()` with the
`dgornet.*` metadata, `load` reads it back (validating the metadata per §6.2), and the CLI
writes a clearly labelled placeholder checkpoint.

Usage, from the repository root:
    PYTHONPATH=python python -m dgornet.export --placeholder OUT.safetensors [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import math
import struct
import warnings
from collections import OrderedDict

import torch
from safetensors import safe_open
from safetensors.torch import load_file, save_file

from .model import DGORNet
from .preprocess import DEFAULT_IMAGE_MEAN, DEFAULT_IMAGE_STD, DEPTH_ALIGNMENTS, FILL_ALIGNMENTS

FORMAT_VERSION = "1"
# Version 2 adds `depth_alignment` (MODEL.md §2 step 3b); a checkpoint without alignment is
# written as version 1, so readers that predate it still read it.
# Version 3 adds `fill_alignment` (MODEL.md §4.4); it is written only when that is set.
FORMAT_VERSIONS = ("1", "2", "3")
PREFIX = "dgornet."
PROVENANCE_KEYS = ("description", "training_data", "commit", "final_losses")
KNOWN_KEYS = ("version", "image_mean", "image_std", "position_channels_per_axis",
              "depth_alignment", "fill_alignment", "placeholder") + PROVENANCE_KEYS


def metadata_strings(model: DGORNet, metadata: dict | None = None) -> dict[str, str]:
    """The full `dgornet.*` string map for `model`.

    `metadata` may give `image_mean`, `image_std` (3 numbers each), `placeholder` (bool) and
    the provenance texts `description`, `training_data`, `commit`, `final_losses`, with or
    without the `dgornet.` prefix. Version and N are taken from the format and the model.
    """
    given = {}
    for key, value in (metadata or {}).items():
        bare = key[len(PREFIX):] if key.startswith(PREFIX) else key
        if bare not in KNOWN_KEYS or bare in ("version", "position_channels_per_axis",
                                              "depth_alignment", "fill_alignment"):
            raise ValueError(f"metadata key {key!r} cannot be set (known: {KNOWN_KEYS[2:]})")
        given[bare] = value
    mean = [float(v) for v in given.pop("image_mean", DEFAULT_IMAGE_MEAN)]
    std = [float(v) for v in given.pop("image_std", DEFAULT_IMAGE_STD)]
    aligned = model.depth_alignment != "none"
    filled = getattr(model, "fill_alignment", "none") != "none"
    out = {
        "version": "3" if filled else "2" if aligned else FORMAT_VERSION,
        "image_mean": json.dumps(mean),
        "image_std": json.dumps(std),
        "position_channels_per_axis": json.dumps(int(model.position_channels_per_axis)),
        "placeholder": "true" if given.pop("placeholder", False) in (True, "true") else "false",
    }
    if aligned:
        out["depth_alignment"] = model.depth_alignment
    if filled:
        out["fill_alignment"] = model.fill_alignment
    out.update({k: str(v) for k, v in given.items()})
    parse_metadata({PREFIX + k: v for k, v in out.items()})  # refuse to write what we can't read
    return {PREFIX + k: v for k, v in sorted(out.items())}


def export(model: DGORNet, path, metadata: dict | None = None,
           dtype: torch.dtype = torch.float32) -> dict[str, str]:
    """Save `model.state_dict()` (floats cast to `dtype`, counters kept I64) with metadata.

    Returns the metadata written. The header's metadata keys are then put in sorted order:
    safetensors serialises them from a hash map in random order, and reproducible bytes
    matter for the fixtures.
    """
    meta = metadata_strings(model, metadata)
    state = OrderedDict(
        (k, (v.detach().to(dtype) if v.is_floating_point() else v.detach()).cpu().contiguous())
        for k, v in model.state_dict().items()
    )
    save_file(state, str(path), metadata=meta)
    sort_header_metadata(path)
    return meta


def sort_header_metadata(path) -> None:
    """Rewrite the safetensors JSON header with `__metadata__` keys sorted, same length."""
    with open(path, "r+b") as f:
        (n,) = struct.unpack("<Q", f.read(8))
        raw = f.read(n)
        header = json.loads(raw, object_pairs_hook=OrderedDict)
        if "__metadata__" not in header:
            return
        header["__metadata__"] = OrderedDict(sorted(header["__metadata__"].items()))
        text = json.dumps(header, separators=(",", ":"), ensure_ascii=False).encode()
        if len(text) != len(raw.rstrip(b" ")):
            raise RuntimeError(f"{path}: cannot reorder the header metadata in place")
        f.seek(8)
        f.write(text + b" " * (n - len(text)))


def _json(meta: dict, key: str, default):
    if key not in meta:
        return default
    try:
        return json.loads(meta[key])
    except json.JSONDecodeError as e:
        raise ValueError(f"metadata {key}: not JSON ({e}): {meta[key]!r}") from None


def _triple(meta: dict, key: str, default, positive: bool) -> list[float]:
    v = _json(meta, key, list(default))
    ok = (isinstance(v, list) and len(v) == 3
          and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
          and all(math.isfinite(x) and (x > 0 or not positive) for x in v))
    if not ok:
        kind = "positive numbers" if positive else "numbers"
        raise ValueError(f"metadata {key}: expected a JSON array of 3 {kind}, got {meta[key]!r}")
    return [float(x) for x in v]


def parse_metadata(meta: dict[str, str]) -> dict:
    """Typed view of the `dgornet.*` keys per §6.2 (errors name the key)."""
    version = meta.get(PREFIX + "version")
    if version is None:
        warnings.warn("checkpoint has no dgornet.version; assuming \"1\"")
    elif version not in FORMAT_VERSIONS:
        raise ValueError(f"metadata dgornet.version: unsupported {version!r} "
                         f"(expected one of {FORMAT_VERSIONS})")
    alignment = meta.get(PREFIX + "depth_alignment", "none")
    if alignment not in DEPTH_ALIGNMENTS:
        raise ValueError(f"metadata dgornet.depth_alignment: expected \"none\" or "
                         f"\"robust-affine\", got {alignment!r}")
    if alignment != "none" and version not in ("2", "3"):
        raise ValueError(f"metadata dgornet.depth_alignment: {alignment!r} needs "
                         f"dgornet.version \"2\" or later, got {version!r}")
    fill = meta.get(PREFIX + "fill_alignment", "none")
    if fill not in FILL_ALIGNMENTS:
        raise ValueError(f"metadata dgornet.fill_alignment: expected one of {FILL_ALIGNMENTS}, "
                         f"got {fill!r}")
    if fill != "none" and version != "3":
        raise ValueError(f"metadata dgornet.fill_alignment: {fill!r} needs dgornet.version "
                         f"\"3\", got {version!r}")
    n = _json(meta, PREFIX + "position_channels_per_axis", 4)
    if isinstance(n, bool) or not isinstance(n, int) or n < 0 or n > 64 or n % 2:
        raise ValueError(f"metadata dgornet.position_channels_per_axis: expected an even JSON "
                         f"integer in 0..64, got {meta[PREFIX + 'position_channels_per_axis']!r}")
    placeholder = meta.get(PREFIX + "placeholder", "false")
    if placeholder not in ("true", "false"):
        raise ValueError(f"metadata dgornet.placeholder: expected \"true\" or \"false\", "
                         f"got {placeholder!r}")
    for key in meta:
        if key.startswith(PREFIX) and key[len(PREFIX):] not in KNOWN_KEYS:
            warnings.warn(f"unknown metadata key {key!r} ignored")
    return {
        "version": version or FORMAT_VERSION,
        "depth_alignment": alignment,
        "fill_alignment": fill,
        "image_mean": _triple(meta, PREFIX + "image_mean", DEFAULT_IMAGE_MEAN, False),
        "image_std": _triple(meta, PREFIX + "image_std", DEFAULT_IMAGE_STD, True),
        "position_channels_per_axis": n,
        "placeholder": placeholder == "true",
        **{k: meta[PREFIX + k] for k in PROVENANCE_KEYS if PREFIX + k in meta},
    }


def load(path) -> tuple[DGORNet, dict[str, str]]:
    """`(model, metadata)`: a float32 DGORNet in eval mode and the raw string metadata."""
    with safe_open(str(path), framework="pt") as f:
        meta = dict(f.metadata() or {})
    info = parse_metadata(meta)
    model = DGORNet(info["position_channels_per_axis"], info["depth_alignment"],
                    info["fill_alignment"])
    state = {k: (v.float() if v.is_floating_point() else v) for k, v in load_file(str(path)).items()}
    model.load_state_dict(state, strict=True)
    return model.eval(), meta


def write_placeholder(path, seed: int = 0) -> dict[str, str]:
    from .init_weights import seeded_model

    model = seeded_model(seed).float()
    return export(model, path, {
        "placeholder": True,
        "description": f"PLACEHOLDER: untrained random weights (seed {seed}) with BatchNorm "
                       "calibrated on synthetic frames. Not a trained model; outputs are "
                       "meaningless except for testing the pipeline.",
        "training_data": "none",
    })


def _copy_with_note(model: DGORNet, meta: dict[str, str], out, note: str) -> dict[str, str]:
    """Export `model` (loaded with `meta`) to `out`, keeping the provenance keys, the image
    statistics and the placeholder flag, with `note` appended to the description."""
    info = parse_metadata(meta)
    keep = {k: info[k] for k in PROVENANCE_KEYS + ("image_mean", "image_std", "placeholder")
            if k in info}
    keep["description"] = (info.get("description", "") + " " + note).strip()
    return export(model, out, keep)


def shift_opm_bias(src, out, delta: float) -> dict[str, str]:
    """Copy checkpoint `src` to `out` with `delta` added to the OPM head's bias: every logit of
    M moves by `delta`, as retraining with the trust class weighted e^delta times more would
    move a calibrated classifier's. The provenance keys are kept, the description says so."""
    model, meta = load(src)
    with torch.no_grad():
        model.opm.head.bias += delta
    return _copy_with_note(model, meta, out, f"Then the OPM head bias shifted by {delta:+g} "
                                             "(dgornet.export --shift-opm-bias).")


def set_fill_alignment(src, out, fill_alignment: str) -> dict[str, str]:
    """Copy checkpoint `src` to `out` with MODEL.md §4.4's `fill_alignment` (format version 3
    when it is not "none"); the tensors and provenance keys are unchanged."""
    model, meta = load(src)
    model.fill_alignment = fill_alignment
    return _copy_with_note(model, meta, out, f"Then fill_alignment set to {fill_alignment!r} "
                                             "(dgornet.export --fill-alignment).")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m dgornet.export", description=__doc__)
    parser.add_argument("--placeholder", metavar="OUT",
                        help="write an untrained, labelled placeholder checkpoint to OUT")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--shift-opm-bias", nargs=3, metavar=("DELTA", "IN", "OUT"),
                        help="copy IN to OUT with DELTA added to the OPM head's bias")
    parser.add_argument("--fill-alignment", nargs=3, metavar=("KIND", "IN", "OUT"),
                        help="copy IN to OUT with MODEL.md §4.4's fill alignment KIND "
                             f"(one of {FILL_ALIGNMENTS})")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    if args.fill_alignment:
        kind, src, out = args.fill_alignment
        meta = set_fill_alignment(src, out, kind)
        print(f"wrote {out}")
        for k, v in meta.items():
            print(f"  {k} = {v}")
        return
    if args.shift_opm_bias:
        delta, src, out = args.shift_opm_bias
        meta = shift_opm_bias(src, out, float(delta))
        print(f"wrote {out}")
        for k, v in meta.items():
            print(f"  {k} = {v}")
        return
    if not args.placeholder:
        parser.error("give --placeholder OUT, --shift-opm-bias DELTA IN OUT or "
                     "--fill-alignment KIND IN OUT")
    meta = write_placeholder(args.placeholder, args.seed)
    print(f"wrote {args.placeholder}")
    for k, v in meta.items():
        print(f"  {k} = {v}")


if __name__ == "__main__":
    main()
