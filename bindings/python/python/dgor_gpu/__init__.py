"""dgor_gpu: DGORNet disparity refinement for stereo laparoscopy, on any Vulkan device.

    import dgor_gpu
    r = dgor_gpu.Refiner()                      # built-in weights, best adapter
    out = r.refine(left, disparity, depth)      # numpy in, numpy out
    out.disparity, out.occlusion, out.inverse_depth

The engine is the Rust crate dgor-gpu (WGSL compute shaders through wgpu); on a machine without
a GPU it runs on Mesa's lavapipe. See the type stubs (``__init__.pyi``) for the full API.
"""

from ._native import (
    DeviceError,
    Refined,
    Refiner,
    __version__,
    devices,
    read_left,
    read_map,
    read_q_matrix,
    write_map,
)

__all__ = [
    "DeviceError",
    "Refined",
    "Refiner",
    "__version__",
    "devices",
    "read_left",
    "read_map",
    "read_q_matrix",
    "write_map",
]
