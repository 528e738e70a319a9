"""The cube / cylinder strength ratio from limit loads of a perfectly plastic concrete (``fem.plasticity``,
Drucker-Prager): platen friction mu read off the ratio's curve over mu (``MU_GRID``) at the measured ratio of some
mixes and the ratio predicted for the others, with the ratio's sensitivity to the mesh, phi, psi, nu, the plateau
test and a tension cut-off. Why the mu found is argued to be a lower estimate: docs/plasticity.md.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from atomicfiles import atomic_path
from fem.elasticity import assemble
from fem.plastic_solve import PlasticSolver
from fem.plasticity import DruckerPrager
from fem.specimens import SpecimenShape, specimen_mesh
from plotting import pyplot

plt = pyplot()

CELLS = 8
"""Elements across each specimen for the fit (the cylinder's are smaller by its diameter / the cube's side)."""
MESHES = (4, 8, 12)
"""Meshes of the fixed-platen ceiling and of the ratio at the fitted mu."""
MU_GRID = (0.025, 0.05, 0.075, 0.1, 0.125, 0.15, 0.2, 0.3)
"""Platen friction coefficients (1) of the ratio curve, besides 0 (frictionless) and fixed platens."""
FRICTION_ANGLE_DEG = 30.0
DILATION_ANGLE_DEG = 0.0
NU = 0.2
"""phi, psi (deg) and Poisson's ratio of the fit; ``OTHER`` gives the sensitivity cases (concrete's phi is usually
put at 30-37 deg)."""
PLATEAU_FRACTION = 0.001
"""A run has reached its limit load when a step's secant stiffness falls below this fraction of the elastic
one (``fem.plastic_solve``); ``OTHER`` has a stricter one."""
OTHER = {"psi": 10.0, "phi": 37.0, "nu": (0.15, 0.25), "plateau": 0.0003}
"""The ratio at the fitted mu is also computed with each of these in turn (and with the tension cut-off, where
``Limits`` has a tensile strength)."""
MAX_STRAIN = 0.05
"""Largest platen travel / height (1) of a run: a run that ends there without passing the plateau test gives no
limit (the fixed-platen cube passes it only on its last step, at this travel)."""
E_PA = 30e9
"""A typical concrete's E (Pa): the limit load does not depend on E."""


class Limits:
    """Limit platen stress (Pa, force over the section's area) of the cube and the cylinder, cached per case."""

    def __init__(self, sizes: dict[str, float], f_c_Pa: float, tensile_strength_Pa: float | None = None):
        """``tensile_strength_Pa``: the Rankine cut-off of the ``tension`` case (None: that case is not run).

        Parameters
        ----------
        sizes : dict of str to float
            ``cube_side_m``, ``cylinder_diameter_m``, ``cylinder_height_m`` (m).
        f_c_Pa : float
            Compressive strength of the Drucker-Prager concrete (Pa).
        tensile_strength_Pa : float or None
            The Rankine cut-off (Pa).
        """
        side = sizes["cube_side_m"]
        self.shapes = {"cube": SpecimenShape.prism(side, side, side),
                       "cylinder": SpecimenShape.cylinder(sizes["cylinder_diameter_m"], sizes["cylinder_height_m"])}
        self.f_c_Pa, self.tensile_strength_Pa = f_c_Pa, tensile_strength_Pa
        self._systems, self._limits = {}, {}

    def _system(self, name: str, cells: int, nu: float):
        if (name, cells, nu) not in self._systems:
            mesh = specimen_mesh(self.shapes[name], cells)
            self._systems[name, cells, nu] = (assemble(mesh, E_PA, nu), mesh.volume_m3 / self.shapes[name].height_m)
        return self._systems[name, cells, nu]

    def stress(self, name: str, mu: float | None, cells: int | None = None, phi: float | None = None,
               psi: float | None = None, nu: float | None = None, plateau: float | None = None,
               tension: bool = False) -> dict:
        """The run of ``name`` at platen friction ``mu`` (0: frictionless, None: fixed): its largest platen stress
        ``limit_Pa``, a limit load only if ``reached_plateau``. ``cells``, ``phi``, ``psi``, ``nu``, ``plateau``
        default to CELLS, FRICTION_ANGLE_DEG, DILATION_ANGLE_DEG, NU and PLATEAU_FRACTION; ``tension`` adds the
        tension cut-off at ``tensile_strength_Pa``.

        Parameters
        ----------
        name : str
            ``cube`` or ``cylinder``.
        mu : float or None
            Platen friction coefficient (1).
        cells : int or None
            Elements across.
        phi, psi : float or None
            Friction and dilation angle (deg).
        nu : float or None
            Poisson's ratio (1).
        plateau : float or None
            The plateau test's fraction of the elastic stiffness (1).
        tension : bool
            Add the tension cut-off.

        Returns
        -------
        dict
            ``limit_Pa`` (Pa), ``reached_plateau``, ``stop_reason``, ``strain_at_end`` (1) and ``run_time_s`` (s).

        Raises
        ------
        ValueError
            ``tension`` without a ``tensile_strength_Pa``.
        """
        if tension and self.tensile_strength_Pa is None:
            raise ValueError("tension = True needs Limits(..., tensile_strength_Pa) [unit: Pa]")
        key = (name, mu, CELLS if cells is None else cells, FRICTION_ANGLE_DEG if phi is None else phi,
               DILATION_ANGLE_DEG if psi is None else psi, NU if nu is None else nu,
               PLATEAU_FRACTION if plateau is None else plateau, self.tensile_strength_Pa if tension else None)
        if key not in self._limits:
            _, _, cells, phi, psi, nu, plateau, f_t = key
            system, area = self._system(name, cells, nu)
            material = DruckerPrager(compressive_strength_Pa=self.f_c_Pa, friction_angle_deg=phi,
                                     dilation_angle_deg=psi, tensile_strength_Pa=f_t)
            bc = "fixed" if mu is None else "both-frictionless" if mu == 0 else "coulomb"
            run = PlasticSolver(system, bc, material, mu=mu or 0.0).run(
                max_strain=MAX_STRAIN, plateau_fraction=plateau, progress=lambda _: None)
            self._limits[key] = {"limit_Pa": run.limit_force_N / area, "reached_plateau": run.reached_plateau,
                                 "stop_reason": run.stop_reason,
                                 "strain_at_end": run.steps[-1].delta_m / system.cube.height_m,
                                 "run_time_s": run.run_time_s}
        return self._limits[key]

    @property
    def runs(self) -> dict[str, dict]:
        """Every run so far, keyed by shape, mu, cells, phi, psi, nu, plateau fraction and tension cut-off (Pa)."""
        return {f"{k[0]}|mu={k[1]}|cells={k[2]}|phi={k[3]:g}|psi={k[4]:g}|nu={k[5]:g}|plateau={k[6]:g}"
                + ("" if k[7] is None else f"|f_t={k[7]:g}"): v for k, v in self._limits.items()}

    def ratio(self, mu: float | None, **case) -> float | None:
        """Cube / cylinder limit stress (1); None where either run did not reach its plateau.

        Parameters
        ----------
        mu : float or None
            Platen friction coefficient (1); 0 frictionless, None fixed.
        **case
            ``cells``, ``phi``, ``psi``, ``nu``, ``plateau``, ``tension`` as for ``stress``.

        Returns
        -------
        float or None
            The ratio (1).
        """
        cube, cylinder = self.stress("cube", mu, **case), self.stress("cylinder", mu, **case)
        if not (cube["reached_plateau"] and cylinder["reached_plateau"]):
            return None
        return cube["limit_Pa"] / cylinder["limit_Pa"]


def mu_for(ratio: float, curve: list[dict]) -> float | None:
    """mu (1) at which the ratio curve (rows of ``mu`` and ``ratio``, rising from mu = 0) reaches ``ratio``; None
    outside it (below the frictionless ratio or above the largest mu's).

    Parameters
    ----------
    ratio : float
        Cube / cylinder strength ratio (1).
    curve : list of dict
        Rows with ``mu`` (1) and ``ratio`` (1), in rising mu.

    Returns
    -------
    float or None
        mu (1), linearly interpolated.

    Raises
    ------
    RuntimeError
        The ratio does not rise with mu on the curve.
    """
    mus = np.array([r["mu"] for r in curve])
    ratios = np.array([r["ratio"] for r in curve])
    if not np.all(np.diff(ratios) > 0):
        raise RuntimeError(f"the plastic cube / cylinder ratio does not rise with mu on the grid: {ratios.round(4)}")
    if not ratios[0] <= ratio <= ratios[-1]:
        return None
    return float(np.interp(ratio, ratios, mus))


def ratio_at(mu: float | None, curve: list[dict]) -> float | None:
    """The ratio curve's (1) at ``mu``, linearly interpolated; None for None.

    Parameters
    ----------
    mu : float or None
        Platen friction coefficient (1).
    curve : list of dict
        Rows with ``mu`` (1) and ``ratio`` (1).

    Returns
    -------
    float or None
        The ratio (1).
    """
    if mu is None:
        return None
    return float(np.interp(mu, [r["mu"] for r in curve], [r["ratio"] for r in curve]))


def _curve(limits: Limits, progress: Callable[[str], None]) -> tuple[list[dict], list[str]]:
    """The ratio at mu = 0 and each of MU_GRID, and the mu left out (a run without a plateau)."""
    curve, left_out = [], []
    for mu in (0.0, *MU_GRID):
        ratio = limits.ratio(mu)
        if ratio is None:
            stops = {n: limits.stress(n, mu)["stop_reason"] for n in ("cube", "cylinder")}
            left_out.append(f"mu = {mu:g}: no plateau ({', '.join(f'{n} {s}' for n, s in stops.items())})")
            progress(f"strength ratio check: plastic limit loads, mu = {mu:g}: no plateau, left out")
            continue
        curve.append({"mu": mu, "ratio": ratio, "cube_limit_Pa": limits.stress("cube", mu)["limit_Pa"],
                      "cylinder_limit_Pa": limits.stress("cylinder", mu)["limit_Pa"]})
        progress(f"strength ratio check: plastic limit loads, mu = {mu:g}: ratio {ratio:.4f}")
    return curve, left_out


def _fmt(x: float | None) -> str:
    return "no plateau" if x is None else f"{x:.3f}"


def _case(key: str) -> str:
    """'psi_10' -> 'psi = 10 deg', 'plateau_0.0003' -> 'the plateau at 0.0003 of the elastic stiffness',
    'tension_3.8e+06' -> 'a tension cut-off at 3.8 MPa'."""
    name, value = key.split("_", 1)
    if name == "tension":
        return f"a tension cut-off at {float(value) / 1e6:.3g} MPa"
    return {"psi": f"psi = {value} deg", "phi": f"phi = {value} deg", "nu": f"nu = {value}",
            "plateau": f"the plateau at {value} of the elastic stiffness"}[name]


def fit_and_check(limits: Limits, measured: dict[str, float], progress: Callable[[str], None] = print) -> dict:
    """The ratio curve, mu fitted on all mixes and on all but each one (``measured``: mix -> measured ratio), and
    the held-out mix's predicted ratio and error; with the ceiling and the fitted mu's ratio on other meshes and in
    the ``OTHER`` cases, and a run at the fitted mu against the curve's interpolation. A mean ratio off the curve
    leaves mu None, with a note; a run without a plateau gives no limit and is left out, with a note.

    Every mix is modelled by the same specimens (the records' mean sizes) and the ratio does not depend on f_c,
    so the model's ratio is the same for every mix: the held-out mix's prediction is the ratio at the mu of the
    other mixes' mean ratio, i.e. that mean. The check tests whether one mu serves every mix, not the model's
    ability to tell mixes apart.

    Parameters
    ----------
    limits : Limits
        The runs of the records' specimens.
    measured : dict of str to float
        Mix to its measured cube / cylinder strength ratio (1).
    progress : callable
        Receives one-line progress messages.

    Returns
    -------
    dict
        ``ratio_curve`` (mu and ratio, 1; limit stresses, Pa), ``fixed_ratio`` and ``ceiling_by_mesh`` (1),
        ``all_mixes`` and ``leave_one_mix_out`` (``platen_mu``, 1; ``predicted_ratio``, 1; ``error_pct``, %),
        ``checks``, ``runs``, ``summary``, ``method`` and ``run_time_s`` (s).
    """
    start = time.perf_counter()
    curve, left_out = _curve(limits, progress)
    fixed = limits.ratio(None)

    def fitted(mixes: list[str]) -> dict:
        target = float(np.mean([measured[m] for m in mixes]))
        mu = mu_for(target, curve) if len(curve) >= 2 else None
        note = None
        if mu is None and len(curve) < 2:
            note = "fewer than two points of the ratio curve reached their plateau"
        elif mu is None:
            note = (f"the mean measured ratio {target:.3f} lies outside the plastic ratio curve "
                    f"({curve[0]['ratio']:.3f} at mu = {curve[0]['mu']:g} to {curve[-1]['ratio']:.3f} at mu = "
                    f"{curve[-1]['mu']:g})")
            if target > curve[-1]["ratio"] and fixed is not None and target <= fixed:
                note += (f", below the fixed-platen ratio {fixed:.3f}: a mu above {curve[-1]['mu']:g} would reach "
                         "it (extend MU_GRID)")
            elif target > curve[-1]["ratio"]:
                note += f", and above the fixed-platen ratio {_fmt(fixed)}: no mu reaches it"
        return {"fit_on": mixes, "target_ratio": target, "platen_mu": mu, "note": note}

    together = fitted(sorted(measured))
    held_out = {}
    for m in sorted(measured) if len(measured) > 1 else []:
        fit = fitted([x for x in sorted(measured) if x != m])
        predicted = ratio_at(fit["platen_mu"], curve)
        held_out[m] = {**fit, "measured_ratio": measured[m], "predicted_ratio": predicted,
                       "error_pct": None if predicted is None else 100 * (predicted / measured[m] - 1)}
    mu = together["platen_mu"]
    check = {}
    if mu is not None:
        check["ratio_run_at_fitted_mu"] = limits.ratio(mu)  # the curve's interpolation checked by a run
        check["ratio_at_fitted_mu_by_mesh"] = {f"cells_{c}": limits.ratio(mu, cells=c) for c in MESHES}
        check["ratio_at_fitted_mu_other"] = {
            f"psi_{OTHER['psi']:g}": limits.ratio(mu, psi=OTHER["psi"]),
            f"phi_{OTHER['phi']:g}": limits.ratio(mu, phi=OTHER["phi"]),
            **{f"nu_{nu:g}": limits.ratio(mu, nu=nu) for nu in OTHER["nu"]},
            f"plateau_{OTHER['plateau']:g}": limits.ratio(mu, plateau=OTHER["plateau"])}
        if limits.tensile_strength_Pa is not None:
            check["ratio_at_fitted_mu_other"][f"tension_{limits.tensile_strength_Pa:g}"] = limits.ratio(
                mu, tension=True)
    ceiling = {f"cells_{c}": limits.ratio(None, cells=c) for c in MESHES}
    errors = [abs(v["error_pct"]) for v in held_out.values() if v["error_pct"] is not None]
    meshes = ", ".join(map(str, MESHES))
    head = ("Perfectly plastic limit loads (Drucker-Prager concrete matched to Mohr-Coulomb, phi = "
            f"{FRICTION_ANGLE_DEG:g} deg, psi = {DILATION_ANGLE_DEG:g} deg, nu = {NU:g}, no softening, no tension "
            f"cut-off; {CELLS} elements across; Coulomb platens): the cube / cylinder ratio rises from "
            + (f"{curve[0]['ratio']:.3f} at mu = {curve[0]['mu']:g}" if curve else "no mu with a plateau")
            + f" to {_fmt(fixed)} (fixed platens; "
            + ", ".join(map(_fmt, ceiling.values())) + f" at {meshes} elements)"
            + (f" [left out: {'; '.join(left_out)}]" if left_out else ""))
    if mu is None:
        summary = f"{head}; {together['note']}."
    else:
        other = check["ratio_at_fitted_mu_other"]
        summary = (f"{head}, so the mixes' mean measured ratio {together['target_ratio']:.3f} is reached at mu = "
                   f"{mu:.3f} (a run there gives {_fmt(check['ratio_run_at_fitted_mu'])})"
                   + (f"; fitted on all mixes but one, the held-out mix's ratio is within {max(errors):.1f} % "
                      + (f"for {len(errors)} of {len(held_out)} held-out mixes (the others: no mu)"
                         if len(errors) < len(held_out) else "") if errors else "")
                   + ". At that mu the ratio is " + ", ".join(map(_fmt, check["ratio_at_fitted_mu_by_mesh"].values()))
                   + f" at {meshes} elements; "
                   + ", ".join(f"{_fmt(v)} with {_case(k)}" for k, v in other.items() if not k.startswith("tension_"))
                   + ". " + _tension_note(limits, check)
                   + "What this says of the mu of a softening concrete: docs/plasticity.md.")
    return {"method": "fem.plastic_solve (Drucker-Prager, perfect plasticity, B-bar trilinear hexahedra) on the "
                      f"records' cube and cylinder (mean sizes), E = {E_PA:g} Pa, f_c the mixes' mean cylinder "
                      "strength (the ratio does not depend on f_c or E); limit load: the platen force once a step's "
                      f"secant stiffness is below {PLATEAU_FRACTION:g} of the elastic one; mu read off the ratio "
                      "curve (linear interpolation) at the mean measured ratio of the mixes fitted on",
            "friction_angle_deg": FRICTION_ANGLE_DEG, "dilation_angle_deg": DILATION_ANGLE_DEG, "nu": NU,
            "cells": CELLS, "f_c_Pa": limits.f_c_Pa, "ratio_curve": curve, "left_out": left_out,
            "fixed_ratio": fixed, "ceiling_by_mesh": ceiling, "all_mixes": together, "leave_one_mix_out": held_out,
            "checks": check, "measured_ratio": measured, "runs": limits.runs, "summary": summary,
            "run_time_s": time.perf_counter() - start}


def _tension_note(limits: Limits, check: dict) -> str:
    """What the tension cut-off case says (empty without it)."""
    if limits.tensile_strength_Pa is None:
        return ""
    key = f"tension_{limits.tensile_strength_Pa:g}"
    with_cutoff, without = check["ratio_at_fitted_mu_other"][key], check["ratio_run_at_fitted_mu"]
    if with_cutoff is None or without is None:
        return f"With {_case(key)} a run reached no plateau. "
    return (f"With {_case(key)} the ratio there is {with_cutoff:.5f} against {without:.5f} "
            f"({100 * (with_cutoff / without - 1):+.3f} %). ")


def plastic_ratio_check(sizes: dict[str, float], f_c_Pa: float, measured: dict[str, float],
                        progress: Callable[[str], None] = print, tensile_strength_Pa: float | None = None) -> dict:
    """``fit_and_check`` on the records' specimens (``compare.studies.cube_cylinder.specimen_sizes``); with
    ``tensile_strength_Pa`` (Pa) the ratio at the fitted mu is also run with that tension cut-off.

    Parameters
    ----------
    sizes : dict of str to float
        ``cube_side_m``, ``cylinder_diameter_m``, ``cylinder_height_m`` (m).
    f_c_Pa : float
        The mixes' mean cylinder strength (Pa).
    measured : dict of str to float
        Mix to its measured cube / cylinder strength ratio (1).
    progress : callable
        Receives one-line progress messages.
    tensile_strength_Pa : float or None
        The tension cut-off (Pa); None for none.

    Returns
    -------
    dict
        ``fit_and_check``.

    Raises
    ------
    ValueError
        ``f_c_Pa`` is not a positive finite number, or the material refuses ``tensile_strength_Pa``.
    """
    if not (np.isfinite(f_c_Pa) and f_c_Pa > 0):
        raise ValueError(f"f_c_Pa = {f_c_Pa} is not allowed: the mixes' mean cylinder strength, a positive "
                         "finite number [unit: Pa]")
    if tensile_strength_Pa is not None:  # refused here, before any run, as the material refuses it
        DruckerPrager(compressive_strength_Pa=f_c_Pa, friction_angle_deg=FRICTION_ANGLE_DEG,
                      dilation_angle_deg=DILATION_ANGLE_DEG, tensile_strength_Pa=tensile_strength_Pa)
    return fit_and_check(Limits(sizes, f_c_Pa, tensile_strength_Pa), measured, progress)


def plot(result: dict, path) -> None:
    """The ratio curve against mu, the fixed-platen ceiling, the measured ratios and the fitted mu, as a PNG.

    Parameters
    ----------
    result : dict
        ``fit_and_check``.
    path : Path
        The PNG file (written atomically).
    """
    curve = result["ratio_curve"]
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.plot([r["mu"] for r in curve], [r["ratio"] for r in curve], "o-", label="plastic limit loads (Coulomb platens)")
    if result["fixed_ratio"] is not None:
        ax.axhline(result["fixed_ratio"], color="0.4", ls="--", label=f"fixed platens {result['fixed_ratio']:.3f}")
    for i, (mix, r) in enumerate(sorted(result["measured_ratio"].items())):
        ax.axhline(r, color=f"C{i + 1}", lw=1, label=f"measured {mix} {r:.3f}")
    mu = result["all_mixes"]["platen_mu"]
    if mu is not None:
        ax.axvline(mu, color="k", lw=1, ls=":", label=f"fitted mu = {mu:.3f}")
    ax.set_xlabel("platen friction coefficient mu (1)")
    ax.set_ylabel("cube / cylinder limit stress (1)")
    ax.set_title(f"Cube / cylinder ratio, Drucker-Prager phi = {result['friction_angle_deg']:g} deg, "
                 f"{result['cells']} elements across", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
