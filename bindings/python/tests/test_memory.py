"""A long loop of frames does not grow the process: plans are reused, outputs freed."""

import numpy as np


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def test_200_frames_do_not_grow_memory(refiner):
    rng = np.random.default_rng(5)
    h, w = 40, 48
    left = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    disparity = rng.uniform(5, 30, (h, w)).astype(np.float32)
    depth = rng.uniform(40, 150, (h, w)).astype(np.float32)
    for _ in range(20):  # the plan, lavapipe's shader cache, allocator pools
        refiner.refine(left, disparity, depth)
    before = rss_bytes()
    for i in range(200):
        out = refiner.refine(left, disparity + (i % 7), depth)
        assert out.disparity.shape == (h, w)
    grown = rss_bytes() - before
    # 200 frames of outputs alone would be 200 × 3 × 7.7 KB = 4.6 MB if they leaked.
    assert grown < 2 * 1024 * 1024, f"RSS grew by {grown / 2**20:.1f} MiB over 200 frames"
