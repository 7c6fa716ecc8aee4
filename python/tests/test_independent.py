"""The `independent` evaluation set: regenerated frames are byte-identical to the frozen
manifest, the generator uses none of the training code, its geometry is consistent, and the
seeds and photographs of every split are disjoint."""

import ast
import itertools
import json
import re
from pathlib import Path

import numpy as np
import pytest

from dgornet import evalsets, independent, samplegen, synthdata

ROOT = Path(__file__).resolve().parents[2]
RECORD = json.loads(independent.MANIFEST.read_text())
# Two of the eight sequences (one with a single shaft, one with three), all their frames:
# about 20 s on one core.
CHECKED_SEQUENCES = (0, 7)


@pytest.fixture(scope="module")
def regenerated():
    return independent.generate(CHECKED_SEQUENCES)


def test_regenerated_frames_match_the_manifest(regenerated):
    frames, meta = regenerated
    assert len(frames) == len(CHECKED_SEQUENCES) * independent.FRAMES_PER_SEQUENCE
    assert independent.check(frames, meta, RECORD) == []
    by_name = {f["name"]: f for f in RECORD["frames"]}
    for name, seq in zip(meta["frame_names"], meta["frame_sequence"]):
        assert by_name[name]["sequence"] == seq


def test_photographs_match_the_manifest():
    for name in independent.PHOTOS:
        assert independent.photo_digest(name) == RECORD["photos"][name], name


def test_manifest_describes_the_whole_set():
    p = RECORD["parameters"]
    assert p["sequence_seeds"] == list(independent.SEQUENCE_SEEDS)
    n = p["sequences"] * p["frames_per_sequence"]
    assert len(RECORD["frames"]) == n and 16 <= n <= 24
    assert len({f["name"] for f in RECORD["frames"]}) == n
    assert sorted({f["sequence"] for f in RECORD["frames"]}) == list(range(p["sequences"]))
    assert set(RECORD["arrays"]) == set(evalsets.ARRAYS)
    for f in RECORD["frames"]:
        assert set(f["sha256"]) == set(evalsets.ARRAYS)


def test_same_format_as_the_other_sets(regenerated, tmp_path):
    frames, meta = regenerated
    assert independent.ARRAYS == evalsets.ARRAYS
    independent.save(tmp_path / "ind", frames[:2], dict(meta, frames=2,
                                                         frame_names=meta["frame_names"][:2],
                                                         frame_sequence=meta["frame_sequence"][:2]))
    s = evalsets.load(tmp_path / "ind")
    assert len(s) == 2 and s.name == "independent" and (s.h, s.w) == (256, 320)
    assert s.left.dtype == np.uint8 and s.coarse.dtype == np.float32
    assert s.occlusion.dtype == bool and s.lrc.dtype == bool and s.gt_valid.all()
    assert np.array_equal(s.lrc, s.coarse > 0)             # consistent = what the matcher kept
    assert (s.coarse_filled > 0).all() and (s.mono > 0).all() and np.isfinite(s.mono).all()
    assert np.array_equal(s.coarse_filled[s.lrc], s.coarse[s.lrc])


def test_the_generator_imports_no_training_code():
    tree = ast.parse(Path(independent.__file__).read_text())
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, "no import from the dgornet package"
            imported.add(node.module)
    roots = {m.split(".")[0] for m in imported}
    assert roots <= {"__future__", "argparse", "datetime", "gzip", "hashlib", "json", "math",
                     "pathlib", "platform", "numpy", "scipy", "matplotlib", "PIL"}, roots


def _forward_warp_occlusion(disp: np.ndarray) -> np.ndarray:
    """Left pixels that a nearer left pixel further right covers in the right view (a
    z-buffer along each row), or that leave the right frame."""
    h, w = disp.shape
    target = np.arange(w)[None, :] - disp
    hidden = np.zeros((h, w), bool)
    running = np.full(h, np.inf)
    for x in range(w - 1, -1, -1):
        hidden[:, x] = running < target[:, x] - 0.5
        running = np.minimum(running, target[:, x])
    return hidden | (target < -0.5)


def test_occlusion_agrees_with_a_forward_warp(regenerated):
    frames, _ = regenerated
    for f in frames:
        warp = _forward_warp_occlusion(f["gt"].astype(np.float64))
        # the ray test is exact; the z-buffer on the pixel grid differs by about a pixel at
        # the edge of each occluded band
        assert np.mean(warp != f["occlusion"]) < 0.01
        assert f["occlusion"][:, 0].all()


def test_the_set_is_neither_trivial_nor_hopeless():
    st = RECORD["statistics"]
    assert 0.10 <= st["failed"] <= 0.40
    assert 0.03 <= st["occluded"] <= 0.20
    assert st["coarse_epe"]["consistent"] < st["coarse_epe"]["failed"]


# ---------------------------------------------------------------- the splits are disjoint

# The data of the first weights (the starting point of the shipped ones), as weights/README.md
# records it: synthdata --seed 1 --sequences 16, trainer --seed 0.
FIRST_WEIGHTS_DATA = ((1, 16),)
FIRST_WEIGHTS_TRAINER = (0,)


def _commands(script: str) -> list[str]:
    """The shell script's commands, continuation lines joined."""
    return [c for c in script.replace("\\\n", " ").splitlines() if c.strip() and not c.lstrip().startswith("#")]


def split_seeds() -> dict:
    """Every generator seed of every split (an int s as the 1-tuple (s,): numpy seeds s and
    [s] alike), from the recipe (python/train_synthetic.sh) and
    the modules' rules: synthdata sequence i of --seed S uses S·1000 + i; evalsets' samples
    frame i of --seed S uses samplegen seed S·100 + i (and [seed, 1]); its layered frame i
    uses S·1000 + i; the trainer draws batches from --seed and the simulated stereo-network
    maps from [7, frame]."""
    cmds = _commands((ROOT / "python" / "train_synthetic.sh").read_text())
    out = {k: set() for k in ("training", "validation", "synthetic", "samples", "layered",
                              "independent")}
    synth_split = {"train320": "training", "train640": "training", "val320": "validation",
                   "test320": "synthetic"}
    frames_of = {}
    for c in cmds:
        m = re.search(r'synth "\$DATA/(\w+)" --seed (\d+) --sequences (\d+) --frames (\d+)', c)
        if m:
            name, seed, n, f = m.group(1), *map(int, m.groups()[1:])
            out[synth_split[name]] |= {(seed * 1000 + i,) for i in range(n)}
            frames_of[name] = n * f
        elif "dgornet.evalsets" in c:
            seed = int(re.search(r"--seed (\d+)", c).group(1))
            ns = int(re.search(r"--sample-frames (\d+)", c).group(1))
            nl = int(re.search(r"--layered-frames (\d+)", c).group(1))
            val = "--validation" in c
            for i in range(ns):
                s = seed * 100 + i
                out["validation" if val else "samples"] |= {(s,), (s, 1)}
            out["validation" if val else "layered"] |= {(seed * 1000 + i,) for i in range(nl)}
        elif "dgornet.train " in c:
            out["training"] |= {(int(s),) for s in re.findall(r"--seed (\d+)", c)}
    assert {"train320", "test320", "val320"} <= set(frames_of), "recipe not understood"
    for seed, n in FIRST_WEIGHTS_DATA:
        out["training"] |= {(seed * 1000 + i,) for i in range(n)}
    out["training"] |= {(s,) for s in FIRST_WEIGHTS_TRAINER}
    out["training"] |= {(7, i) for i in range(max(frames_of["train320"], frames_of["train640"]))}
    out["samples"] |= {(samplegen.SAMPLE_SEED,), (samplegen.SAMPLE_SEED, 1)}
    for s in independent.SEQUENCE_SEEDS:
        out["independent"] |= {(s,)} | {(s, k) for k in range(independent.FRAMES_PER_SEQUENCE)}
    return out


def test_seeds_of_all_splits_are_pairwise_disjoint():
    seeds = split_seeds()
    assert all(seeds.values())
    for a, b in itertools.combinations(seeds, 2):
        assert not seeds[a] & seeds[b], (a, b, sorted(seeds[a] & seeds[b])[:5])


def split_photos() -> dict:
    """The photographs each split textures its scenes with (samples: procedural only)."""
    return {"training": set(synthdata.TRAIN_PHOTOS),
            "validation": set(synthdata.TRAIN_PHOTOS),        # by design: to select on
            "synthetic": set(synthdata.TEST_PHOTOS),
            "samples": set(),
            "layered": set(evalsets.LAYERED_PHOTOS),
            "independent": set(independent.PHOTOS)}


def test_photographs_of_the_splits_are_disjoint_but_for_the_known_pairs():
    photos = split_photos()
    shared = {(a, b) for a, b in itertools.combinations(photos, 2) if photos[a] & photos[b]}
    # validation shares training's photographs on purpose; layered reuses the synthetic test
    # split's (evalsets.LAYERED_PHOTOS). Any other shared photograph is a leak.
    assert shared == {("training", "validation"), ("synthetic", "layered")}
    held_out = ("synthetic", "samples", "layered", "independent")
    for s in held_out:
        assert not photos["training"] & photos[s], s


def _thumb(a: np.ndarray) -> np.ndarray:
    """A 16×16 zero-mean, unit-norm grey thumbnail (block means), to spot a copied image."""
    a = np.asarray(a, np.float64)
    if a.ndim == 3:
        a = a[..., :3].mean(-1)
    h, w = (a.shape[0] // 16) * 16, (a.shape[1] // 16) * 16
    t = a[:h, :w].reshape(16, h // 16, 16, w // 16).mean((1, 3))
    t = t - t.mean()
    return t / (np.linalg.norm(t) + 1e-12)


def test_independent_photographs_are_no_copy_of_the_others():
    import skimage
    import skimage.data

    ours = {n: independent._sample_data(n) for n in independent.PHOTOS}
    ship = Path(skimage.__file__).parent / "data"
    import hashlib
    theirs_files = {hashlib.sha256(p.read_bytes()).hexdigest() for p in ship.iterdir() if p.is_file()}
    for n, p in ours.items():
        assert hashlib.sha256(p.read_bytes()).hexdigest() not in theirs_files, n
    others = set(synthdata.TRAIN_PHOTOS) | set(synthdata.TEST_PHOTOS) | set(evalsets.LAYERED_PHOTOS)
    thumbs = {n: _thumb(getattr(skimage.data, n)()) for n in sorted(others)}
    for n in independent.PHOTOS:
        mine = _thumb(independent.load_photo(n))
        for m, t in thumbs.items():
            assert abs(float((mine * t).sum())) < 0.9, (n, m)
