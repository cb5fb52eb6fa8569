"""Rigid-body kinematics in NED (Fossen 2021, ch. 2): eta_dot = J(eta) nu.

May touch: math only (compiled by :mod:`.jit`).
"""

from __future__ import annotations

import math

import numpy as np

from shipsim.common.jit import njit


@njit
def eta_dot(eta, nu, out):
    """Write eta_dot = J_Theta(eta) nu into ``out[0:6]`` (zyx Euler angles, Fossen eq. 2.40).

    Parameters
    ----------
    eta : ndarray, shape (6,)
        Pose (x, y, z, phi, theta, psi): m, m, m, rad, rad, rad.
    nu : ndarray, shape (6,)
        Body velocities (u, v, w, p, q, r): m/s and rad/s.
    out : ndarray, shape (>= 6,)
        Receives (x_dot, y_dot, z_dot, phi_dot, theta_dot, psi_dot).
    """
    cphi, sphi = math.cos(eta[3]), math.sin(eta[3])
    cth, sth = math.cos(eta[4]), math.sin(eta[4])
    cpsi, spsi = math.cos(eta[5]), math.sin(eta[5])
    u, v, w, p, q, r = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    out[0] = cpsi * cth * u + (-spsi * cphi + cpsi * sth * sphi) * v + (spsi * sphi + cpsi * cphi * sth) * w
    out[1] = spsi * cth * u + (cpsi * cphi + sphi * sth * spsi) * v + (-cpsi * sphi + sth * spsi * cphi) * w
    out[2] = -sth * u + cth * sphi * v + cth * cphi * w
    out[3] = p + sphi * sth / cth * q + cphi * sth / cth * r
    out[4] = cphi * q - sphi * r
    out[5] = sphi / cth * q + cphi / cth * r


def rotation_zyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """Rotation matrix R_zyx from BODY to NED (Fossen eq. 2.18)."""
    cphi, sphi, cth, sth, cpsi, spsi = (
        math.cos(phi),
        math.sin(phi),
        math.cos(theta),
        math.sin(theta),
        math.cos(psi),
        math.sin(psi),
    )
    return np.array(
        [
            [cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth],
            [spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi],
            [-sth, cth * sphi, cth * cphi],
        ]
    )
