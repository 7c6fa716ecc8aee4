"""dgornet: the PyTorch reference of DGORNet as specified by docs/MODEL.md.

Modules: `model` (the network), `preprocess` (§2/§5 and `refine`), `export` (checkpoint I/O),
`folding` (§6.3), `init_weights` and `synthetic` (seeded weights and frames), `fixtures`
(the golden test cases in tests/fixtures). Training: `synthdata` (synthetic stereo-laparoscopy
sequences), `scared` (SCARED-style keyframes), `data` (frame stores and crop batches),
`losses` (the paper's semi-supervised loss with OFDLoss), `train`, `evaluate`.
"""

from .model import ConvBnLRelu, DeconvBn, DGORNet, DisparityRefinement, OcclusionMaskPrediction
from .preprocess import position_map, refine

__all__ = ["ConvBnLRelu", "DeconvBn", "DGORNet", "DisparityRefinement",
           "OcclusionMaskPrediction", "position_map", "refine"]
