"""Whether VTK can render off screen here, asked once and safely.

VTK's wheels render without a display through EGL or OSMesa, system
libraries that a bare machine lacks; without them the first render does not
raise but crashes the process (a segmentation fault). So the question is put
to a child process that renders one tiny scene: a crash there is only a "no",
with the reason VTK printed. The answer is kept for the life of the process.

``CUBESTUDY_VTK=off`` answers "no" without asking (the matplotlib pictures
are drawn instead); unset or ``auto``, the child is asked.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
from dataclasses import dataclass
from functools import cache

ENV_SWITCH = "CUBESTUDY_VTK"
SWITCH_VALUES = ("auto", "off")
SYSTEM_PACKAGES = ("libegl1", "libgl1", "libegl-mesa0", "libgl1-mesa-dri", "libglx-mesa0", "libxrender1")
INSTALL_COMMAND = "apt-get install -y " + " ".join(SYSTEM_PACKAGES)
PROBE_TIMEOUT_S = 120.0
PROBE_PX = 16

PROBE_SCRIPT = f"""
import pyvista as pv
plotter = pv.Plotter(off_screen=True, window_size=({PROBE_PX}, {PROBE_PX}))
plotter.add_mesh(pv.Plane(), color="red")
image = plotter.screenshot(return_img=True)
plotter.close()
assert image.shape[:2] == ({PROBE_PX}, {PROBE_PX}) and image.std() > 0, "blank picture"
"""


@dataclass(frozen=True)
class OffscreenSupport:
    """The answer: ``available``, and when not, why (``reason``, one line)."""

    available: bool
    reason: str = ""


def configure_vtk() -> None:
    """Without a display, let VTK open an EGL window directly (instead of failing over from X11 with a warning)."""
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")


def switch() -> str:
    """The value of ``CUBESTUDY_VTK`` (``auto`` when unset).

    Returns
    -------
    str
        ``auto`` or ``off`` (``SWITCH_VALUES``).

    Raises
    ------
    ValueError
        ``CUBESTUDY_VTK`` holds any other value.
    """
    value = os.environ.get(ENV_SWITCH, "auto").strip().lower() or "auto"
    if value not in SWITCH_VALUES:
        raise ValueError(f"{ENV_SWITCH} = {value!r} is not allowed: one of {', '.join(SWITCH_VALUES)}")
    return value


def probe(script: str | None = None, timeout_s: float = PROBE_TIMEOUT_S) -> OffscreenSupport:
    """Run ``script`` (default ``PROBE_SCRIPT``: render one tiny scene) in a child Python; any failure of the
    child, a crash included, is a "no".

    Parameters
    ----------
    script : str or None
        Python source for the child; None for ``PROBE_SCRIPT``.
    timeout_s : float
        Time allowed to the child (s); past it, the answer is "no".

    Returns
    -------
    OffscreenSupport
        ``available``, or the one-line reason the child failed.
    """
    configure_vtk()
    try:
        child = subprocess.run([sys.executable, "-c", PROBE_SCRIPT if script is None else script],
                               capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return OffscreenSupport(False, f"the off-screen render test did not finish in {timeout_s:g} s")
    if child.returncode == 0:
        return OffscreenSupport(True)
    if child.returncode < 0:
        ended = f"crashed ({signal.Signals(-child.returncode).name})"
    else:
        ended = f"failed (exit status {child.returncode})"
    return OffscreenSupport(False, f"the off-screen render test {ended}: {first_complaint(child.stderr)}")


def first_complaint(stderr: str) -> str:
    """The first sentence of the first warning or error VTK printed (else Python's last line); 'no message'.

    Parameters
    ----------
    stderr : str
        The child's standard error.

    Returns
    -------
    str
        One line.
    """
    lines = [line.replace("\x1b[0m", "").strip() for line in stderr.splitlines() if line.strip()]
    for line in lines:
        for mark in ("WARN|", "ERR|"):
            if mark in line:
                message = line.split(mark, 1)[1].strip()
                return re.split(r"(?<=[.!])\s", message, maxsplit=1)[0]
    return lines[-1] if lines else "no message"


@cache
def vtk_offscreen() -> OffscreenSupport:
    """Whether VTK renders off screen in this process: ``CUBESTUDY_VTK=off``, or the child's answer (asked once).

    Returns
    -------
    OffscreenSupport
        The answer, cached for the process.

    Raises
    ------
    ValueError
        ``CUBESTUDY_VTK`` holds a value other than ``auto`` or ``off``.
    """
    if switch() == "off":
        return OffscreenSupport(False, f"{ENV_SWITCH}=off")
    return probe()


LEFT_OUT_WITHOUT_VTK: tuple[str, ...] = ()
"""Pictures that are 3-D by nature, which only VTK draws and which are left out without it: none today (every
slice picture is drawn by matplotlib instead)."""


def rendering_record() -> dict:
    """What a summary says of its pictures: whether VTK rendered, why not, what was left out, and the fix.

    Returns
    -------
    dict
        ``vtk_offscreen``, ``vtk_unavailable_reason``, ``slices_drawn_by``, ``pictures_left_out`` and
        ``install_for_vtk`` (None where VTK renders).
    """
    support = vtk_offscreen()
    return {
        "vtk_offscreen": support.available,
        "vtk_unavailable_reason": support.reason or None,
        "slices_drawn_by": "vtk" if support.available else "matplotlib",
        "pictures_left_out": [] if support.available else list(LEFT_OUT_WITHOUT_VTK),
        "install_for_vtk": None if support.available else INSTALL_COMMAND,
    }


def fallback_line() -> str | None:
    """The one terminal line where VTK cannot render (what matplotlib draws instead, what is left out, the
    command that brings the libraries); None where it can.

    Returns
    -------
    str or None
        The line.
    """
    support = vtk_offscreen()
    if support.available:
        return None
    return (f"VTK cannot render off screen here ({support.reason}): the slice pictures are drawn with matplotlib; "
            f"left out: {', '.join(LEFT_OUT_WITHOUT_VTK) or 'none'}; for VTK rendering: {INSTALL_COMMAND}")
