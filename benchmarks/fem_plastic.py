"""Benchmark: perfectly plastic limit loads (fem.plastic_solve) of the BAM specimens, as the strength-ratio check
runs them (compare.studies.plastic_ratio: Drucker-Prager phi = 30 deg, psi = 0, plateau at 0.001 of the elastic
stiffness).

Run by hand:  python benchmarks/fem_plastic.py [CELLS ...]   (default: 4 8 12)

Prints, per mesh, the time, Newton iterations and load steps of the 150 mm cube and the 99 x 300 mm cylinder
under fixed platens and Coulomb platens at mu = 0.1, and the limit stress over f_c; without and with a Rankine
tension cut-off at F_T (fem.tension_cutoff: its return is per point in principal stresses, its tangent by
forward differences).
"""

from __future__ import annotations

import sys
from itertools import product

from record import emit

from fem.elasticity import assemble
from fem.plastic_solve import PlasticSolver
from fem.plasticity import DruckerPrager
from fem.specimens import SpecimenShape, specimen_mesh

F_C = 52.3e6
F_T = 3.8e6
"""The BAM mixes' mean cylinder strength and its Model Code 2010 f_ctm (Pa)."""
SHAPES = {"cube 150 mm": SpecimenShape.prism(0.15, 0.15, 0.15),
          "cylinder 99 x 300 mm": SpecimenShape.cylinder(0.0988, 0.3)}


def main(cells_list: list[int]) -> None:
    materials = {f_t: DruckerPrager(compressive_strength_Pa=F_C, friction_angle_deg=30.0, dilation_angle_deg=0.0,
                                    tensile_strength_Pa=f_t) for f_t in (None, F_T)}
    print(f"{'specimen':22s} {'cells':>5s} {'dofs':>6s} {'platens':>12s} {'f_t (MPa)':>9s} {'time (s)':>9s} "
          f"{'steps':>5s} {'Newton its':>10s} {'limit / f_c':>11s} {'stop':>9s}")
    for cells in cells_list:
        for name, shape in SHAPES.items():
            mesh = specimen_mesh(shape, cells)
            system = assemble(mesh, 30e9, 0.2)
            area = mesh.volume_m3 / shape.height_m
            for (bc, mu), (f_t, material) in product((("fixed", 0.0), ("coulomb", 0.1)), materials.items()):
                run = PlasticSolver(system, bc, material, mu=mu).run(max_strain=0.05, progress=lambda _: None)
                label = bc if bc == "fixed" else f"mu = {mu:g}"
                cut = "none" if f_t is None else f"{f_t / 1e6:g}"
                print(f"{name:22s} {cells:5d} {system.K.shape[0]:6d} {label:>12s} {cut:>9s} {run.run_time_s:9.2f} "
                      f"{len(run.steps):5d} {sum(s.iterations for s in run.steps):10d} "
                      f"{run.limit_force_N / area / F_C:11.4f} {run.stop_reason:>9s}")
                emit("fem_plastic", specimen=name, cells=cells, dofs=int(system.K.shape[0]), platens=label,
                     tension_cutoff_Pa=f_t, wall_s=run.run_time_s, steps=len(run.steps),
                     newton_iterations=sum(s.iterations for s in run.steps), limit_over_f_c=run.limit_force_N / area / F_C,
                     stop_reason=run.stop_reason)


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [4, 8, 12])
