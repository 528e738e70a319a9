"""The Drucker-Prager cone with a Rankine tension cut-off: the multisurface return in principal stresses.

The cone and the three planes sigma_i <= f_t, returned per point in numba onto the first consistent active set (de
Souza Neto, Peric & Owen 2008, section 8.1, Box 8.5), with the consistent tangent by forward differences of the whole
return. The active sets and why the cone-and-plane-1 root is bracketed are in docs/plasticity.md.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .elasticity import deviator, elastic_moduli

ELASTIC, CONE, APEX, TENSION, CONE_TENSION, NO_RETURN = 0, 1, 2, 3, 4, -1
"""Modes of a point: elastic, on the cone, at its apex (never with a cut-off), on the Rankine planes only, on
the cone and a Rankine plane; ``NO_RETURN``: no active set was consistent (an error)."""
YIELD_TOL = 1e-10
"""A surface is satisfied within this fraction of xi c or of the largest trial principal stress (Pa / Pa)."""
BISECTION_STEPS = 60
"""Bisection steps of the cone-and-plane-1 return (each halves the interval of dgamma_1)."""
PATH_SAMPLES = 32
"""Points along dgamma_1 in [0, its plane-1-alone value] at which the cone-and-plane-1 equation is bracketed."""
FD_STEP = 1e-6
"""Forward-difference step of the tangent, in units of the yield strain f_c / E (1)."""
VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
"""Tensor indices of the Voigt components (engineering shear strains: 2 eps_23, 2 eps_13, 2 eps_12)."""


@njit(cache=True)
def _cone(sig, eta, xi_c):
    p = (sig[0] + sig[1] + sig[2]) / 3.0
    q = math.sqrt(0.5 * ((sig[0] - p) ** 2 + (sig[1] - p) ** 2 + (sig[2] - p) ** 2))
    return q + eta * p - xi_c


@njit(cache=True)
def _cone_and_plane1(t, x, G, K, eta, eta_bar, xi_c, sig):
    """(dgamma of the cone, q) after a plane-1 multiplier x and the cone's own consistent multiplier; the stress
    into ``sig``."""
    p_t = (t[0] + t[1] + t[2]) / 3.0
    w0 = t[0] - p_t - 4.0 / 3.0 * G * x  # the deviator after plane 1: s_trial - 2G x dev(e_1)
    w1 = t[1] - p_t + 2.0 / 3.0 * G * x
    w2 = t[2] - p_t + 2.0 / 3.0 * G * x
    qw = math.sqrt(0.5 * (w0 * w0 + w1 * w1 + w2 * w2))
    pw = p_t - K * x
    y = max((qw + eta * pw - xi_c) / (G + K * eta * eta_bar), 0.0)
    q = qw - G * y
    p = pw - K * eta_bar * y
    scale = q / qw if qw > 0.0 else 0.0
    sig[0], sig[1], sig[2] = w0 * scale + p, w1 * scale + p, w2 * scale + p
    return y, q


@njit(cache=True)
def _cone_and_plane1_root(t, x_hi, G, K, eta, eta_bar, xi_c, f_t, tol, sig, dgamma):
    """The cone and plane 1: the multiplier x in (0, x_hi] of plane 1 at which sigma_1 = f_t with the cone's
    deviator q > 0, written into ``sig`` and ``dgamma``; False where there is none (``sig`` is then scratch).
    sigma_1(x) - f_t is > 0 at x = 0 and <= 0 at x_hi, but not monotone where the cone alone would return past
    its apex (q < 0 between): the path is sampled (``PATH_SAMPLES``) and each sign change bisected between the
    sample points, from where q has grown back from zero if it starts below, the first consistent root taken."""
    x_prev = 0.0
    y, q_prev = _cone_and_plane1(t, 0.0, G, K, eta, eta_bar, xi_c, sig)
    s_prev = sig[0]
    for k in range(1, PATH_SAMPLES + 1):
        x_next = x_hi * k / PATH_SAMPLES
        y, q_next = _cone_and_plane1(t, x_next, G, K, eta, eta_bar, xi_c, sig)
        s_next = sig[0]
        lo, hi = x_prev, x_next
        if q_next > 0.0 and q_prev <= 0.0:  # start where the deviator has grown back from zero
            for _ in range(BISECTION_STEPS):
                mid = 0.5 * (lo + hi)
                if _cone_and_plane1(t, mid, G, K, eta, eta_bar, xi_c, sig)[1] <= 0.0:
                    lo = mid
                else:
                    hi = mid
            lo, hi = hi, x_next
            _cone_and_plane1(t, lo, G, K, eta, eta_bar, xi_c, sig)
            s_prev = sig[0]
        if q_next > 0.0 and s_prev > f_t >= s_next:
            for _ in range(BISECTION_STEPS):
                mid = 0.5 * (lo + hi)
                _cone_and_plane1(t, mid, G, K, eta, eta_bar, xi_c, sig)
                if sig[0] > f_t:
                    lo = mid
                else:
                    hi = mid
            x = 0.5 * (lo + hi)
            y, q = _cone_and_plane1(t, x, G, K, eta, eta_bar, xi_c, sig)
            if y > 0.0 and q > 0.0 and abs(sig[0] - f_t) <= tol and sig[1] <= f_t + tol and sig[2] <= sig[1] + tol:
                sig[0] = f_t
                dgamma[0], dgamma[3] = x, y
                return True
        x_prev, s_prev, q_prev = x_next, s_next, q_next
    return False


@njit(cache=True)
def _solve3(a00, a01, a02, a10, a11, a12, a20, a21, a22, r0, r1, r2):
    """The solution of a 3 x 3 linear system by Cramer's rule (no allocation)."""
    det = a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20) + a02 * (a10 * a21 - a11 * a20)
    x0 = (r0 * (a11 * a22 - a12 * a21) - a01 * (r1 * a22 - a12 * r2) + a02 * (r1 * a21 - a11 * r2)) / det
    x1 = (a00 * (r1 * a22 - a12 * r2) - r0 * (a10 * a22 - a12 * a20) + a02 * (a10 * r2 - r1 * a20)) / det
    x2 = (a00 * (a11 * r2 - r1 * a21) - a01 * (a10 * r2 - r1 * a20) + r0 * (a10 * a21 - a11 * a20)) / det
    return x0, x1, x2


@njit(cache=True)
def principal_return(t, G, K, eta, eta_bar, xi_c, f_t, sig, dgamma):
    """Return of trial principal stresses onto the cone and the Rankine planes.

    Parameters
    ----------
    t : ndarray (3,)
        Trial principal stresses, descending (Pa).
    G, K : float
        Shear and bulk moduli (Pa).
    eta, eta_bar : float
        Pressure coefficients of the yield function and the flow potential (1).
    xi_c : float
        xi c (Pa).
    f_t : float
        Tension cut-off (Pa).
    sig : ndarray (3,)
        Output: the returned principal stresses (Pa).
    dgamma : ndarray (4,)
        Output: the multipliers of planes 1-3 and the cone (1).

    Returns
    -------
    int
        The mode (``ELASTIC`` ... ``NO_RETURN``).
    """
    lam = K - 2.0 * G / 3.0
    a = lam + 2.0 * G
    tol = YIELD_TOL * max(xi_c, abs(t[0]), abs(t[2]))
    dgamma[:] = 0.0
    f_trial = _cone(t, eta, xi_c)
    if f_trial <= tol and t[0] <= f_t + tol:
        sig[:] = t
        return ELASTIC
    p_t = (t[0] + t[1] + t[2]) / 3.0
    q_t = math.sqrt(0.5 * ((t[0] - p_t) ** 2 + (t[1] - p_t) ** 2 + (t[2] - p_t) ** 2))
    if f_trial > 0.0:  # the cone alone
        y = f_trial / (G + K * eta * eta_bar)
        if G * y < q_t:
            scale = 1.0 - G * y / q_t
            p = p_t - K * eta_bar * y
            for i in range(3):
                sig[i] = scale * (t[i] - p_t) + p
            if sig[0] <= f_t + tol:
                dgamma[3] = y
                return CONE
    if t[0] <= f_t:
        return NO_RETURN
    x_hi = (t[0] - f_t) / a  # plane 1 alone
    sig[0], sig[1], sig[2] = f_t, t[1] - lam * x_hi, t[2] - lam * x_hi
    if sig[1] <= f_t + tol and _cone(sig, eta, xi_c) <= tol:
        dgamma[0] = x_hi
        return TENSION
    if _cone_and_plane1_root(t, x_hi, G, K, eta, eta_bar, xi_c, f_t, tol, sig, dgamma):
        return CONE_TENSION
    det = a * a - lam * lam  # planes 1 and 2
    x1 = (a * (t[0] - f_t) - lam * (t[1] - f_t)) / det
    x2 = (a * (t[1] - f_t) - lam * (t[0] - f_t)) / det
    sig[0], sig[1], sig[2] = f_t, f_t, t[2] - lam * (x1 + x2)
    if x1 >= 0.0 and x2 >= 0.0 and sig[2] <= f_t + tol and _cone(sig, eta, xi_c) <= tol:
        dgamma[0], dgamma[1] = x1, x2
        return TENSION
    c = (xi_c - eta * f_t) / (math.sqrt(3.0) - eta)  # the cone and planes 1 and 2: sigma = (f_t, f_t, f_t - 3c)
    n0, n2 = 1.0 / math.sqrt(3.0), -2.0 / math.sqrt(3.0)  # the cone's flow direction s / q there
    m0, m1, m2 = _solve3(a, lam, G * n0 + K * eta_bar, lam, a, G * n0 + K * eta_bar, lam, lam, G * n2 + K * eta_bar,
                         t[0] - f_t, t[1] - f_t, t[2] - f_t + 3.0 * c)
    if m0 >= 0.0 and m1 >= 0.0 and m2 >= 0.0:
        sig[0], sig[1], sig[2] = f_t, f_t, f_t - 3.0 * c
        dgamma[0], dgamma[1], dgamma[3] = m0, m1, m2
        return CONE_TENSION
    for i in range(3):  # all three planes: sigma = f_t I
        sig[i] = f_t
    E = G * (3.0 * lam + 2.0 * G) / (lam + G)
    nu = lam / (2.0 * (lam + G))
    ok = True
    for i in range(3):
        dgamma[i] = ((t[i] - f_t) - nu * ((t[0] - f_t) + (t[1] - f_t) + (t[2] - f_t) - (t[i] - f_t))) / E
        ok = ok and dgamma[i] >= 0.0
    return TENSION if ok else NO_RETURN


@njit(cache=True)
def _point_stress(elastic, G, K, eta, eta_bar, xi_c, f_t, stress, trial, t, sig, dgamma):
    """Stress (Pa, 3 x 3, into ``stress``) of the elastic trial strain ``elastic`` (1); returns the mode.
    ``trial`` (3 x 3), ``t``, ``sig`` (3) and ``dgamma`` (4) are work arrays."""
    lam = K - 2.0 * G / 3.0
    tr = elastic[0, 0] + elastic[1, 1] + elastic[2, 2]
    for i in range(3):
        for j in range(3):
            trial[i, j] = 2.0 * G * elastic[i, j]
        trial[i, i] += lam * tr
    w, V = np.linalg.eigh(trial)  # ascending
    t[0], t[1], t[2] = w[2], w[1], w[0]
    mode = principal_return(t, G, K, eta, eta_bar, xi_c, f_t, sig, dgamma)
    if mode == ELASTIC or mode == NO_RETURN:
        stress[:, :] = trial
        return mode
    for i in range(3):
        for j in range(3):
            stress[i, j] = sig[0] * V[i, 2] * V[j, 2] + sig[1] * V[i, 1] * V[j, 1] + sig[2] * V[i, 0] * V[j, 0]
    return mode


@njit(cache=True)
def map_points(elastic, G, K, eta, eta_bar, xi_c, f_t, strain_step, stress, mode, tangent, with_tangent):
    """Stress and mode of each point's elastic trial strain, and optionally the forward-difference tangent.

    Work arrays are allocated once, not per point; a point whose perturbed return fails is marked ``NO_RETURN``.

    Parameters
    ----------
    elastic : ndarray (n, 3, 3)
        Elastic trial strains (1).
    G, K, eta, eta_bar, xi_c, f_t
        As for :func:`principal_return`.
    strain_step : float
        Difference step per Voigt component (1).
    stress : ndarray (n, 3, 3)
        Output: stresses (Pa).
    mode : ndarray of int8 (n,)
        Output: modes.
    tangent : ndarray (n, 6, 6)
        Output: tangents (Pa, Voigt), with ``with_tangent``.
    with_tangent : bool
        Whether to compute the tangent.

    Returns
    -------
    None
        The outputs are written in place.
    """
    pairs = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
    moved, out, trial = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    t, sig, dgamma = np.empty(3), np.empty(3), np.empty(4)
    for k in range(elastic.shape[0]):
        mode[k] = _point_stress(elastic[k], G, K, eta, eta_bar, xi_c, f_t, stress[k], trial, t, sig, dgamma)
        if not with_tangent:
            continue
        for j in range(6):
            moved[:, :] = elastic[k]
            r, c = pairs[j]
            if r == c:
                moved[r, r] += strain_step
            else:
                moved[r, c] += 0.5 * strain_step
                moved[c, r] += 0.5 * strain_step
            if _point_stress(moved, G, K, eta, eta_bar, xi_c, f_t, out, trial, t, sig, dgamma) == NO_RETURN:
                mode[k] = NO_RETURN
            for i in range(6):
                ri, ci = pairs[i]
                tangent[k, i, j] = (out[ri, ci] - stress[k, ri, ci]) / strain_step


class NoReturn(RuntimeError):
    """The return found no consistent active set at some point (the message names it)."""


def cutoff_return_map(strain: np.ndarray, plastic_strain: np.ndarray, material, E_Pa: float, nu: float,
                      tangent: bool = False) -> dict[str, np.ndarray]:
    """:func:`fem.plasticity.return_map` with the material's tension cut-off.

    Parameters
    ----------
    strain : ndarray (..., 3, 3)
        Total strain (1).
    plastic_strain : ndarray (..., 3, 3)
        Converged plastic strain (1).
    material : DruckerPrager
        The material, with ``tensile_strength_Pa``.
    E_Pa : float
        Young's modulus (Pa).
    nu : float
        Poisson's ratio (1).
    tangent : bool
        Also return the consistent tangent.

    Returns
    -------
    dict
        ``stress`` (Pa), ``plastic_strain`` (1), ``mode`` and, with ``tangent``, ``tangent`` (..., 6, 6) (Pa,
        Voigt).

    Raises
    ------
    NoReturn
        Where a point has no consistent return.
    """
    G, K = elastic_moduli(E_Pa, nu)
    shape = strain.shape[:-2]
    elastic = np.ascontiguousarray((strain - plastic_strain).reshape(-1, 3, 3), dtype=float)
    n = elastic.shape[0]
    stress = np.empty((n, 3, 3))
    mode = np.empty(n, dtype=np.int8)
    D = np.empty((n, 6, 6) if tangent else (0, 6, 6))
    step = FD_STEP * material.compressive_strength_Pa / E_Pa
    map_points(elastic, G, K, material.eta, material.eta_bar, material.xi_c, material.tensile_strength_Pa, step,
               stress, mode, D, tangent)
    if np.any(mode == NO_RETURN):
        k = int(np.flatnonzero(mode == NO_RETURN)[0])
        raise NoReturn(f"the tension cut-off return found no consistent active set at point {k} "
                       f"(elastic trial strain {elastic[k].tolist()})")
    p = np.trace(stress, axis1=-2, axis2=-1) / 3.0
    new_elastic = deviator(stress) / (2.0 * G) + (p / (3.0 * K))[:, None, None] * np.eye(3)
    out = {"stress": stress.reshape(*shape, 3, 3),
           "plastic_strain": strain - new_elastic.reshape(*shape, 3, 3),
           "mode": mode.reshape(shape)}
    if tangent:
        out["tangent"] = D.reshape(*shape, 6, 6)
    return out


def first_yield_scale(stress: np.ndarray, material) -> np.ndarray:
    """Factor by which each stress of a proportional load must be scaled to reach the cone or the cut-off.

    Parameters
    ----------
    stress : ndarray (..., 3, 3)
        Stress (Pa).
    material : DruckerPrager
        The material.

    Returns
    -------
    ndarray (...)
        The factor (1); inf where it reaches neither.
    """
    p = np.trace(stress, axis1=-2, axis2=-1) / 3.0
    s = deviator(stress)
    cone = np.sqrt(0.5 * np.einsum("...ij,...ij->...", s, s)) + material.eta * p
    scale = np.where(cone > 0.0, material.xi_c / np.where(cone > 0.0, cone, 1.0), np.inf)
    if material.tensile_strength_Pa is not None:
        top = np.linalg.eigvalsh(stress)[..., -1]
        scale = np.minimum(scale, np.where(top > 0.0, material.tensile_strength_Pa / np.where(top > 0.0, top, 1.0),
                                           np.inf))
    return scale
