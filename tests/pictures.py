"""Reading rendered PNGs back in tests: coloured pixels and slice panels."""

import numpy as np
from PIL import Image


def read_rgb(path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def chromatic(img: np.ndarray) -> np.ndarray:
    """Coloured pixels; background (white), text (black/grey antialiasing) and platens (grey) are not."""
    return img.max(axis=2) - img.min(axis=2) > 40


def runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """Half-open [start, stop) index ranges of the True runs in a 1-D boolean array."""
    edges = np.diff(np.concatenate([[0], flags.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def panel_boxes(img: np.ndarray) -> list[tuple[int, int, int, int]]:
    """(row0, row1, col0, col1) of each panel: the tallest band of coloured rows (the colour bar is
    a thin band, text is not coloured), split into its runs of coloured columns."""
    mask = chromatic(img)
    r0, r1 = max(runs(mask.sum(axis=1) >= 10), key=lambda r: r[1] - r[0])
    cols = runs(mask[r0:r1].mean(axis=0) > 0.5)
    return [(r0, r1, c0, c1) for c0, c1 in cols]
