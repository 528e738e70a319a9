"""The critical time step of the 3-D model, rotation included: a bound for any packing of at most
``MAX_CONTACTS`` contacts on the lightest sphere (the derivation is in ``docs/dem3d.md``, "The time step").
"""

from __future__ import annotations

import math

from .groups import PARALLEL_BOND

MAX_CONTACTS = 12
"""Contacts (spheres and walls) of the lightest sphere the bound allows for: the kissing number of equal
spheres, reached by a face-centred cubic or hexagonal close packing; a heavier sphere's more contacts weigh
less per unit mass (its neighbours' sizes bounded by the radius ratio)."""

ROTATION_LEVER2 = 2.5
"""s^2 = 5 / 2: the largest squared lever of a sphere's rotation measured as psi = r theta sqrt(2 / 5), whose
kinetic energy I omega^2 / 2 = m psi'^2 / 2 has the sphere's mass m (I = 2 m r^2 / 5)."""


def contact_stiffness_bound(law, bond, wall_kn: float, wall_ks: float, r_min: float) -> float:
    """The largest stiffness (N/m) one contact adds to a sphere's share of the stiffness energy, in
    translation or rotation (rotation measured by psi = r theta sqrt(2 / 5), of mass m).

    A sphere-sphere contact of normal, shear, bending and twisting stiffness K_n, K_s, K_b, K_t (the linear
    contact plus, with parallel bonds, the cement's kn A, ks A, kn I, ks J at R = multiplier x r_min)
    bounds at max(2 K_n, K_s (2 + 5 / gamma), 5 K_t / r^2), gamma > 0 balancing the shear's translation
    share K_s (2 + 5 / gamma) with its rotation share K_s (2 gamma + 5) + 5 K_b / r^2; a wall contact at
    max(W_n, 3.5 W_s) (Cauchy-Schwarz on the relative displacements).

    Parameters
    ----------
    law : Law
        kn, ks (N/m).
    bond : Bond
        The bond model and the parallel bond's radius multiplier and stiffnesses (Pa/m).
    wall_kn, wall_ks : float
        The stiffest wall's normal and shear stiffness (N/m).
    r_min : float
        Radius of the smallest sphere (m).

    Returns
    -------
    float
        The bound (N/m).
    """
    k_n, k_s, k_b, k_t = law.kn, law.ks, 0.0, 0.0
    if bond.model == PARALLEL_BOND:
        rb = bond.pb_radius_multiplier * r_min
        area = math.pi * rb**2
        inertia = 0.25 * math.pi * rb**4
        k_n += bond.pb_kn * area
        k_s += bond.pb_ks * area
        k_b = bond.pb_kn * inertia
        k_t = bond.pb_ks * 2.0 * inertia
    s2 = ROTATION_LEVER2
    bending = 2.0 * s2 * k_b / r_min**2
    if k_s > 0.0:  # 2 gamma^2 + (2 s^2 - 2 + b) gamma - 2 s^2 = 0, b = bending / k_s: the balancing weight
        b = bending / k_s
        p = 2.0 * s2 - 2.0 + b
        gamma = (math.sqrt(p * p + 16.0 * s2) - p) / 4.0
        shear = k_s * (2.0 + 2.0 * s2 / gamma)
    else:
        shear = bending
    twisting = 2.0 * s2 * k_t / r_min**2
    wall = max(wall_kn, (1.0 + s2) * wall_ks)
    return max(2.0 * k_n, shear, twisting, wall)


def critical_time_step(law, bond, wall_kn: float, wall_ks: float, density: float, r_min: float,
                       max_contacts: int = MAX_CONTACTS) -> float:
    """The critical step (s) of the damped explicit scheme for the lightest sphere, rotation included.

    2 sqrt(m / ((1 + alpha) k)) with m = 4/3 pi rho r_min^3 and k = ``max_contacts`` x
    :func:`contact_stiffness_bound`: a Gershgorin-type row bound on the largest eigenvalue of the
    mass-scaled stiffness of translation and rotation together.

    Parameters
    ----------
    law : Law
        kn, ks (N/m) and local_damping (alpha).
    bond : Bond
        The bond model and the parallel bond's stiffnesses.
    wall_kn, wall_ks : float
        The stiffest wall's stiffnesses (N/m).
    density : float
        Density of the spheres (kg/m^3).
    r_min : float
        Radius of the smallest sphere (m).
    max_contacts : int
        Contacts of the lightest sphere allowed for (default ``MAX_CONTACTS``, 12).

    Returns
    -------
    float
        The critical time step (s).
    """
    mass = 4.0 / 3.0 * math.pi * density * r_min**3
    k = max_contacts * contact_stiffness_bound(law, bond, wall_kn, wall_ks, r_min)
    return 2.0 * math.sqrt(mass / ((1.0 + law.local_damping) * k))
