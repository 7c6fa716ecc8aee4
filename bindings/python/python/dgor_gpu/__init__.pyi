"""Type stubs of dgor_gpu, the Python binding of the dgor-gpu engine."""

from os import PathLike
from typing import Literal, Optional, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, PathLike[str]]
_Map = Union[npt.NDArray[np.float32], npt.NDArray[np.float64]]
_Left = Union[npt.NDArray[np.uint8], npt.NDArray[np.uint16], npt.NDArray[np.float32]]

class DeviceError(RuntimeError):
    """The GPU adapter cannot run the work: none found, a device limit, or the device refused
    or lost it."""

def devices() -> list[str]:
    """The adapters wgpu finds, ``"name (backend, device type)"``, the one ``Refiner()`` would
    pick first. ``DGOR_ADAPTER`` steers the choice as in the CLI."""

class Refined:
    """The refined maps of one frame, each ``float32 [H, W]``."""

    @property
    def disparity(self) -> npt.NDArray[np.float32]:
        """Refined disparity in pixels."""
    @property
    def occlusion(self) -> npt.NDArray[np.float32]:
        """"Stereo not trusted", ``1 - W``: the share of the result not taken from the
        stereo (1 where the coarse disparity was invalid); high at occlusions, not a
        calibrated occlusion probability."""
    @property
    def inverse_depth(self) -> npt.NDArray[np.float32]:
        """Refined inverse depth, in disparity units."""

class Refiner:
    """Refines stereo disparity with DGORNet on one GPU adapter (lavapipe on a plain CPU).

    Creating it picks the adapter and compiles the kernels (seconds on lavapipe); the first
    frame of each size plans its buffers, later frames of that size reuse them. A Refiner may
    be used from any thread; calls are served one at a time, with the GIL released while the
    GPU works.

    Raises ``FileNotFoundError``/``OSError`` for an unreadable weights file, ``ValueError`` for
    a bad checkpoint or option, ``DeviceError`` when no adapter can run the engine.
    """

    def __init__(
        self,
        weights: Optional[_Path] = None,
        adapter: Optional[str] = None,
        resolution: Literal["full", "half"] = "full",
        precision: Literal["f32", "f16"] = "f32",
    ) -> None:
        """``weights``: a safetensors checkpoint exported from PyTorch (None: the built-in
        weights). ``adapter``: a name substring or an index from ``devices()`` (None:
        ``DGOR_ADAPTER``, else the best adapter). ``resolution``: ``"half"`` runs the network
        at half resolution, about 4x faster. ``precision``: ``"f16"`` keeps the OPM's
        activations between layers and its weights in f16 (every sum in f32; the rest of the
        network stays f32); the refined disparity differs from f32's by well under 0.1 px.
        It needs the subgroup kernels and weights whose position map has a multiple of 4
        channels per axis; where either is missing the Refiner runs f32 and
        ``precision_fallback`` says why. Anything but ``"f32"`` or ``"f16"`` is a
        ``ValueError``."""
    @property
    def adapter(self) -> str:
        """The adapter's name."""
    @property
    def precision(self) -> Literal["f32", "f16"]:
        """The precision the network runs: the one asked for, or ``"f32"`` where ``"f16"``
        cannot run here."""
    @property
    def precision_fallback(self) -> Optional[str]:
        """Why ``"f32"`` runs although ``"f16"`` was asked for, in one line (e.g. the device
        lacks the subgroup kernels); ``None`` where the Refiner runs what it was given."""
    def refine(
        self,
        left: _Left,
        disparity: _Map,
        depth: _Map,
        depth_kind: Literal["depth", "inverse"] = "depth",
    ) -> Refined:
        """Refines one frame.

        ``left``: uint8 (/255), uint16 (/65535) or float32 already in [0, 1], shaped
        ``[H, W, 3]`` (RGB), ``[H, W, 4]`` (alpha dropped) or ``[H, W]`` (grey).
        ``disparity``: the stereo matcher's disparity in pixels, float32 or float64 ``[H, W]``;
        NaN, +-inf and values <= 0 mark pixels without stereo. ``depth``: monocular depth up to
        scale and shift (``depth_kind="depth"``) or inverse depth (``"inverse"``), same shape
        and validity rule. Any strides are accepted (the arrays are copied).

        Raises ``TypeError`` for a non-array, ``ValueError`` naming the argument for a wrong
        shape, dtype or value range, or a map without valid pixels; ``DeviceError`` when the
        device cannot run the frame.
        """

def read_map(path: _Path, png_scale: Optional[float] = None) -> npt.NDArray[np.float32]:
    """Reads a single-channel map as ``float32 [H, W]`` with the CLI's readers: OpenEXR, PFM,
    float TIFF, ``.npy`` and grey PNG (which stores ``value * png_scale``; KITTI: 256), told
    apart by content. Raises ``FileNotFoundError``/``OSError`` or ``ValueError`` (naming the
    file) for a missing or malformed file."""

def read_left(path: _Path) -> npt.NDArray[np.float32]:
    """Reads a left image (PNG, JPEG or TIFF; 8 or 16 bit; grey, RGB or RGBA) as ``float32
    [H, W, 3]`` in [0, 1], exactly as the CLI gives it to the network."""

def read_q_matrix(path: _Path) -> npt.NDArray[np.float64]:
    """Reads OpenCV's 4x4 reprojection matrix ``Q`` as ``float64 [4, 4]``: a
    ``cv2.FileStorage`` YAML or XML file holding one ``!!opencv-matrix`` (named ``Q``, or the
    only 4x4 one), or 16 bare numbers. Raises ``OSError`` or ``ValueError`` naming the file."""

def write_map(path: _Path, array: _Map) -> None:
    """Writes a ``float32``/``float64 [H, W]`` map as OpenEXR (``.exr``, 32-bit float) or PFM
    (``.pfm``), chosen by the extension, through a temporary file renamed into place: a crash
    never leaves half a file, and an existing file is replaced whole."""
