"""Off-screen rendering checks and video writing shared by the entry points.

The GL backend (EGL unless MUJOCO_GL is set) is chosen in `tasks/__init__.py`, before
dm_control is first imported.
"""

import os
import pathlib
from collections.abc import Sequence

import numpy as np


def check_rendering(render_frame) -> np.ndarray:
    """Renders one frame, turning a missing GL backend into a clear error.

    Raises:
        RuntimeError: no GL backend works here, with what to try.
    """
    try:
        return render_frame()
    except Exception as error:  # the GL stack raises many types (ImportError, GLError, ...)
        backend = os.environ.get("MUJOCO_GL", "")
        raise RuntimeError(
            f"off-screen rendering failed with MUJOCO_GL={backend!r}: {error}. Install Mesa's "
            "EGL (apt-get install libegl1 libegl-mesa0) or try MUJOCO_GL=osmesa."
        ) from error


def write_video(path: pathlib.Path, frames: Sequence[np.ndarray], fps: int = 25) -> pathlib.Path:
    """Writes RGB frames `[H, W, 3]` uint8 as an H.264 MP4."""
    import imageio.v2 as imageio

    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=8) as w:
        for frame in frames:
            w.append_data(np.asarray(frame))
    return path


def write_png(path: pathlib.Path, frame: np.ndarray) -> pathlib.Path:
    import imageio.v2 as imageio

    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    imageio.imwrite(path, np.asarray(frame))
    return path
