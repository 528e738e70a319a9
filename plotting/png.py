"""A picture (an RGB array) written as PNG, atomically, with what drew it in the PNG's Software field."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, PngImagePlugin

from atomicfiles import atomic_path


def write_png(image: np.ndarray, path, software: str) -> Path:
    """Write an RGB(A) array as PNG, atomically, with ``software`` in its Software field.

    Parameters
    ----------
    image : ndarray (rows, columns, 3 or 4)
        The picture (uint8).
    path : Path
        The PNG file.
    software : str
        What drew it (e.g. ``matplotlib 3.11``, ``VTK 9.4 (pyvista 0.46, off screen)``).

    Returns
    -------
    Path
        The file.
    """
    path = Path(path)
    info = PngImagePlugin.PngInfo()
    info.add_text("Software", software)
    with atomic_path(path) as tmp:
        Image.fromarray(np.ascontiguousarray(image)).save(tmp, format="PNG", pnginfo=info)
    return path
