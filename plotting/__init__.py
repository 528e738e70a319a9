"""Pictures without a screen, shared by fem/, dem/ and compare/.

``pyplot()`` gives matplotlib on its Agg canvas (no display needed), set once
here rather than at the import of every module that plots; ``offscreen``
tells whether VTK can render off screen on this machine. Like
``atomicfiles``, this package imports neither fem, dem nor compare.
"""

from __future__ import annotations


def pyplot():
    """``matplotlib.pyplot`` drawing on the Agg canvas (PNG without a display).

    Returns
    -------
    module
        ``matplotlib.pyplot``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt
