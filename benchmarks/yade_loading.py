"""The loading phase of the 3-D cube in Yade: run by ``benchmarks/yade_cube.py`` as

    yade -jN -n -x benchmarks/yade_loading.py SPECIMEN.npz STEPS RESULT.json

inside Yade's own Python (numpy and Yade only; nothing of cubestudy is imported). SPECIMEN.npz is what
``benchmarks/yade_cube.py`` exports from the genesis of ``cubestudy`` (centres and radii in m, the bonded pairs,
the platens' positions, speeds and the contact parameters, SI). The model, as close to the cube's as Yade's laws
come (the differences are listed in ``docs/dem3d.md``, "Throughput"):

- spheres of ``CohFrictMat``; sphere-sphere contacts ``Ig2_Sphere_Sphere_ScGeom6D`` +
  ``Ip2_CohFrictMat_CohFrictMat_CohFrictPhys`` + ``Law2_ScGeom6D_CohFrictPhys_CohesionMoment`` (linear normal and
  incremental shear springs, Coulomb friction; no moments: ``momentRotationLaw`` off, as a contact bond);
- the bonded pairs made interactions before the first step (``utils.createInteraction``), each with kn, ks and a
  normal and shear adhesion of the bond strengths in N, ``cohesionDisablesFriction`` (a contact bond's shear
  strength is its own, friction comes after it breaks), ``fragile`` (a bond that breaks is gone);
- platens: two ``utils.wall`` planes normal to z with ``FrictMat`` (``Ig2_Wall_Sphere_ScGeom`` +
  ``Ip2_FrictMat_FrictMat_FrictPhys`` + ``Law2_ScGeom_FrictPhys_CundallStrack``), moving at the platen speed;
- every contact's kn and ks set to the given values after the first step (Yade derives them from a Young's modulus
  and the radii; the modulus is chosen so that a contact made later has kn at the mean radius);
- ``InsertionSortCollider`` with ``verletDist`` = skin / 2 of the cube's Verlet list, ``NewtonIntegrator`` with
  ``damping`` (Cundall's local damping, as PFC's), no gravity, the cube's time step.

Writes RESULT.json: spheres, steps, wall and CPU seconds (all threads) of the timed steps, OpenMP threads, interactions and intact bonds
at the end, and the platens' forces (N) at the end.
"""

import json
import math
import sys
import time

import numpy as np
from yade import O, utils
from yade.wrapper import (
    Bo1_Sphere_Aabb,
    Bo1_Wall_Aabb,
    CohFrictMat,
    CohFrictPhys,
    ForceResetter,
    FrictMat,
    Ig2_Sphere_Sphere_ScGeom6D,
    Ig2_Wall_Sphere_ScGeom,
    InsertionSortCollider,
    InteractionLoop,
    Ip2_CohFrictMat_CohFrictMat_CohFrictPhys,
    Ip2_FrictMat_FrictMat_FrictPhys,
    Law2_ScGeom6D_CohFrictPhys_CohesionMoment,
    Law2_ScGeom_FrictPhys_CundallStrack,
    NewtonIntegrator,
)

WARM_STEPS = 10


def build(d) -> tuple[int, int]:
    """The spheres, the platens, the engines and the bonds of the specimen ``d``; returns the platens' ids."""
    kn, ks = float(d["kn_N_m"]), float(d["ks_N_m"])
    radius = d["radius_m"]
    young = kn / float(radius.mean())  # Yade's kn = 2 E r1 r2 / (r1 + r2): kn at the mean radius
    spheres = O.materials.append(CohFrictMat(
        young=young, poisson=ks / kn, frictionAngle=math.atan(float(d["friction"])), density=float(d["density_kg_m3"]),
        isCohesive=True, fragile=True, momentRotationLaw=False, normalCohesion=0.0, shearCohesion=0.0))
    platens = O.materials.append(FrictMat(young=young, poisson=float(d["wall_ks_N_m"]) / float(d["wall_kn_N_m"]),
                                          frictionAngle=math.atan(float(d["platen_friction"])), density=1.0))
    for centre, r in zip(d["pos_m"], radius):
        O.bodies.append(utils.sphere(tuple(float(c) for c in centre), float(r), material=spheres))
    bottom = O.bodies.append(utils.wall(float(d["bottom_m"]), axis=2, sense=1, material=platens))
    top = O.bodies.append(utils.wall(float(d["top_m"]), axis=2, sense=-1, material=platens))
    O.bodies[bottom].state.vel = (0.0, 0.0, float(d["platen_speed_m_s"]))
    O.bodies[top].state.vel = (0.0, 0.0, -float(d["platen_speed_m_s"]))
    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()], verletDist=float(d["verlet_dist_m"])),
        InteractionLoop(
            [Ig2_Sphere_Sphere_ScGeom6D(), Ig2_Wall_Sphere_ScGeom()],
            [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(), Ip2_FrictMat_FrictMat_FrictPhys()],
            [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(useIncrementalForm=True), Law2_ScGeom_FrictPhys_CundallStrack()]),
        NewtonIntegrator(damping=float(d["local_damping"]), gravity=(0.0, 0.0, 0.0)),
    ]
    O.dt = float(d["dt_s"])
    for i, j in d["bonds"]:
        inter = utils.createInteraction(int(i), int(j))
        p = inter.phys
        p.kn, p.ks = kn, ks
        p.cohesionBroken, p.fragile, p.cohesionDisablesFriction = False, True, True
        p.normalAdhesion, p.shearAdhesion = float(d["bond_normal_N"]), float(d["bond_shear_N"])
    return bottom, top


def set_stiffnesses(d, platens: tuple[int, int]) -> None:
    """kn and ks of every interaction: the spheres' or, with a platen, the walls'."""
    for inter in O.interactions:
        wall = inter.id1 in platens or inter.id2 in platens
        inter.phys.kn = float(d["wall_kn_N_m"] if wall else d["kn_N_m"])
        inter.phys.ks = float(d["wall_ks_N_m"] if wall else d["ks_N_m"])


def main() -> None:
    specimen, steps, result = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    d = np.load(specimen)
    platens = build(d)
    O.step()
    set_stiffnesses(d, platens)
    O.run(WARM_STEPS, True)
    start, cpu = time.perf_counter(), time.process_time()
    O.run(steps, True)
    seconds, cpu_seconds = time.perf_counter() - start, time.process_time() - cpu
    bonds = sum(1 for inter in O.interactions
                if isinstance(inter.phys, CohFrictPhys) and not inter.phys.cohesionBroken)
    with open(result, "w") as f:
        json.dump({"n_spheres": len(d["radius_m"]), "steps": steps, "seconds": seconds, "cpu_seconds": cpu_seconds,
                   "omp_threads": int(O.numThreads), "interactions_at_end": O.interactions.countReal(),
                   "bonds_intact_at_end": bonds, "bonds_at_start": len(d["bonds"]),
                   "platen_force_bottom_N": float(O.forces.f(platens[0])[2]),
                   "platen_force_top_N": float(O.forces.f(platens[1])[2])}, f)


main()
