"""Trainer smoke test, the SCARED-style loader and the evaluation helpers."""

import json

import numpy as np
import pytest
import torch

from dgornet import scared, synthdata
from dgornet.data import load_synthetic, make_batch
from dgornet.evaluate import Accumulator, align_depth
from dgornet.export import load
from dgornet.train import main as train_main
from dgornet.train import train


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    d = tmp_path_factory.mktemp("synth")
    synthdata.write_dataset(d, seed=3, sequences=1, frames=2, width=64, height=48)
    return d


def test_batch_layout(tiny):
    st = load_synthetic(tiny)
    assert st.pairs.tolist() == [[0, 1, 1]]
    b = make_batch([st], np.random.default_rng(0), 2, (32, 32), 4)
    assert b["x"].shape == (4, 3, 32, 32) and b["pos"].shape == (4, 8, 32, 32)
    assert b["flow_left"].shape == (2, 2, 32, 32) and b["flow_right"].shape == (2, 2, 48, 64)
    # crops are normalised with the full frame's mean (as at inference)
    x0, y0 = (int(v) for v in b["offset"][0])
    assert np.allclose(b["s"][0, 0].numpy(), st.s[0][y0:y0 + 32, x0:x0 + 32])


def test_trainer_loss_decreases(tiny):
    """A few iterations on one tiny pair (full-frame crop, so every batch is the same)."""
    st = load_synthetic(tiny)
    _, log = train([st], steps=15, batch_pairs=1, crop=(48, 64), lr=2e-3, warmup=1, seed=0)
    first, last = log[0]["total"], np.mean([r["total"] for r in log[-3:]])
    assert np.isfinite(last) and last < 0.8 * first, (first, last)


def test_train_cli_exports_checkpoint(tiny, tmp_path):
    out = tmp_path / "w.safetensors"
    train_main(["--data", str(tiny), "--steps", "2", "--batch-pairs", "1", "--crop", "32", "32",
                "--out", str(out), "--no-position-map", "--no-ofd", "--log", str(tmp_path / "l")])
    model, meta = load(out)
    assert model.position_channels_per_axis == 0
    assert meta["dgornet.placeholder"] == "false"
    for k in ("training_data", "commit", "final_losses", "description"):
        assert meta["dgornet." + k]
    assert "total" in json.loads(meta["dgornet.final_losses"])


@pytest.mark.parametrize("use_depth", [True, False])
def test_scared_keyframes_feed_the_trainer(tmp_path, use_depth):
    scared.write_standin(tmp_path, keyframes=2, seed=4, width=64, height=48, use_depth=use_depth)
    st = scared.load_keyframes(tmp_path)
    ref, _ = synthdata.generate_sequence(4, 2, 48, 64, "test", 0.0)
    assert len(st) == 2 and st.pairs[:, 2].tolist() == [0, 0]
    assert not st.gt_valid[:, :6].any()          # the unlabelled band
    v = st.gt_valid
    assert v[:, 6:].all()
    assert np.allclose(st.gt[v], ref["gt_disparity"][v], atol=1e-3)
    assert np.array_equal(st.left, ref["left"])
    _, log = train([st], steps=2, batch_pairs=2, crop=(32, 32), seed=1)
    assert all(r["ofd"] == 0.0 for r in log)     # keyframes have no temporal pair
    assert all(np.isfinite(r["total"]) for r in log)


def test_scared_loader_refuses_without_mono(tmp_path):
    (d,) = scared.write_standin(tmp_path, keyframes=1, seed=4, width=64, height=48)
    (d / "mono.tiff").unlink()
    with pytest.raises(ValueError, match="mono"):
        scared.load_keyframes(tmp_path)
    assert len(scared.load_keyframes(tmp_path, simulate_mono=True)) == 1


def test_align_depth_recovers_affine_inverse_depth():
    rng = np.random.default_rng(0)
    mono = rng.uniform(40, 150, (20, 30))
    disp = 800.0 / mono + 1.5
    mask = rng.random((20, 30)) > 0.5
    assert np.allclose(align_depth(mono, disp, mask), disp)


def test_accumulator_metrics():
    acc = Accumulator(fb=100.0)
    gt = np.array([[10.0, 10.0, 20.0, 20.0]])
    pred = np.array([[10.0, 14.0, 20.0, 25.0]])
    valid = np.ones_like(gt, bool)
    occ = np.array([[False, False, True, True]])
    acc.add(pred, gt, valid, occ, np.ones_like(valid))
    r = acc.result()
    assert r["all"]["epe"] == pytest.approx(9 / 4)
    assert r["all"]["bad3"] == pytest.approx(50.0)
    assert r["occluded"]["epe"] == pytest.approx(2.5)
    dz = np.array([0, 100 / 14 - 10, 0, 100 / 25 - 5])
    assert r["all"]["rmse_mm"] == pytest.approx(np.sqrt(np.mean(dz ** 2)))


def test_stereo_weight_target():
    from dgornet.data import stereo_weight_target

    coarse = np.array([[10.0, 10.0, 10.0, 0.0, 10.0]], np.float32)
    gt = np.array([[10.5, 11.5, 13.0, 10.0, 20.0]], np.float32)
    valid = np.array([[True, True, True, True, False]])
    lrc = np.array([[False, True, True, True, True]])
    t = stereo_weight_target(coarse, gt, valid, lrc, "gt")
    # right within 1 px -> 1, 1.5 px -> 0.5, 3 px -> 0, hole -> 0, no label -> M_LRC
    assert t.tolist() == [[1.0, 0.5, 0.0, 0.0, 1.0]]
    assert stereo_weight_target(coarse, gt, valid, lrc, "lrc").tolist() == [[0, 1, 1, 0, 1]]
    with pytest.raises(ValueError):
        stereo_weight_target(coarse, gt, valid, lrc, "oracle")


def test_holes_batches_feed_zero_where_the_matcher_gave_up(tiny):
    st = load_synthetic(tiny)
    assert st.coarse_holes is not None and (st.coarse_holes == 0).any()
    b = make_batch([st], np.random.default_rng(1), 1, (48, 64), 4, holes_fraction=1.0,
                   mask_target="gt")
    holes = st.coarse_holes[0] == 0
    s = b["s"][0, 0].numpy()
    assert (s[holes] == 0).all() and (s[~holes] > 0).all()
    assert np.isclose(float(b["mu_s"][0]), st.coarse_holes[0][~holes].mean(), rtol=1e-5)
    assert (b["lrc"][0, 0].numpy()[holes] == 0).all()   # never trust a hole
    b0 = make_batch([st], np.random.default_rng(1), 1, (48, 64), 4, holes_fraction=0.0)
    assert (b0["s"][0, 0].numpy() > 0).all()             # the hole-filled map


def test_resume_continues_bit_for_bit(tiny, tmp_path):
    """A run stopped at step 2 and resumed from its checkpoint ends where an uninterrupted run
    ends."""
    st = load_synthetic(tiny)
    kw = dict(steps=4, batch_pairs=1, crop=(32, 32), lr=1e-3, warmup=1, seed=3,
              holes_fraction=0.5, mask_target="gt", mask_balance=False)
    whole, _ = train([st], **kw)
    ck = tmp_path / "ck.pt"
    train([st], checkpoint=ck, checkpoint_every=10, stop_at=2, **kw)
    resumed, log = train([st], checkpoint=ck, resume=True, **kw)
    assert [r["step"] for r in log] == [0, 1, 2, 3]
    for (k, a), b in zip(whole.state_dict().items(), resumed.state_dict().values()):
        assert torch.equal(a, b), k


def test_network_batches_use_the_simulated_dense_map(tiny):
    st = load_synthetic(tiny)
    dense = [i for i in range(len(st)) if st.dense_label(i)]
    assert dense, "the tiny set has densely labelled frames"
    b = make_batch([st], np.random.default_rng(2), 1, (48, 64), 4, holes_fraction=0.0,
                   mask_target="gt", network_fraction=1.0)
    coarse, s, mu = st.network_coarse(0, False)
    assert np.allclose(b["s"][0, 0].numpy(), s) and np.isclose(float(b["mu_s"][0]), mu)
    # sub-pixel right away from occlusions, so the target trusts most of it
    visible = ~st.occlusion[0]
    assert np.median(np.abs(coarse - st.gt[0])[visible]) < 1.0
    assert float(b["lrc"][0, 0].mean()) > 0.5


def test_dense_network_coarse_holes_drop_the_left_border():
    gt = np.full((32, 48), 12.0, np.float32)
    occ = np.zeros((32, 48), bool)
    occ[:, :12] = True
    filled, holes = synthdata.dense_network_coarse(np.random.default_rng(0), gt, occ)
    assert (filled > 0).all()
    assert (holes[:, :12] == 0).all()                    # x < disparity: no match possible
    kept = holes > 0
    assert np.array_equal(holes[kept], filled[kept])


def test_aligned_batches_feed_the_depth_fitted_to_each_stereo_variant(tiny):
    from dgornet.preprocess import align_depth
    st = load_synthetic(tiny)
    b = make_batch([st], np.random.default_rng(4), 1, (48, 64), 4, holes_fraction=1.0,
                   depth_alignment="robust-affine")
    i = 0 if np.allclose(b["s"][0, 0].numpy(), st.s_holes[0]) else 1
    want, _, _ = align_depth(st.s_holes[i].astype(np.float64), st.d[i].astype(np.float64),
                             "robust-affine")
    assert np.allclose(b["d"][0, 0].numpy(), want, atol=1e-6)
    assert not np.allclose(b["d"][0, 0].numpy(), st.d[i])       # it did change d


def test_a_frozen_identity_drm_leaves_the_aligned_depth_untouched(tiny):
    """--reset-drm-head --drm-lr-scale 0: K = 1, B = 0 stay exact, so d̂ = d after training."""
    st = load_synthetic(tiny)
    model, _ = train([st], steps=3, batch_pairs=1, crop=(32, 32), lr=1e-3, warmup=1, seed=5,
                     depth_alignment="robust-affine", reset_drm_head=True, drm_lr_scale=0.0,
                     mask_target="gt", mask_balance=False)
    assert model.depth_alignment == "robust-affine"
    assert torch.count_nonzero(model.drm.head.weight) == 0
    assert torch.equal(model.drm.head.bias, torch.tensor([1.0, 0.0]))


def test_dropping_the_position_map_keeps_the_other_input_weights():
    from dgornet.model import DGORNet
    from dgornet.train import drop_position_map
    torch.manual_seed(0)
    m = DGORNet(4)
    out = drop_position_map(m)
    assert out.position_channels_per_axis == 0
    w, w0 = m.opm.blocks[0].conv.weight, out.opm.blocks[0].conv.weight
    assert w0.shape[1] == 5
    assert torch.equal(w0[:, :3], w[:, :3]) and torch.equal(w0[:, 3:], w[:, 11:])
    assert torch.equal(out.drm.head.weight, m.drm.head.weight)


def test_a_frozen_opm_keeps_its_weights_and_batchnorm_statistics(tiny):
    """--opm-lr-scale 0 trains the DRM alone: the OPM's state, BatchNorm included, is unchanged."""
    from dgornet.init_weights import seeded_model

    st = load_synthetic(tiny)
    start = seeded_model(3).float()
    before = {k: v.clone() for k, v in start.opm.state_dict().items()}
    drm_before = start.drm.head.weight.clone()
    model, _ = train([st], steps=3, batch_pairs=1, crop=(32, 32), lr=1e-3, warmup=1, seed=6,
                     model=start, opm_lr_scale=0.0)
    after = model.opm.state_dict()
    assert all(torch.equal(before[k], after[k].cpu()) for k in before)
    assert not torch.equal(model.drm.head.weight, drm_before)
