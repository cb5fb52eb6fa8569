"""Baseline for the dynamics benchmark: the Otter written the straightforward numpy way.

Structured as Fossen's own simulator is (written here from the equations, not copied):
every step builds the 6x6 Coriolis matrices C_RB and C_A, the rotation matrix and the
payload load with numpy, and runs the cross-flow strip loop in Python; forward Euler,
velocities first. Same parameters as shipsim's Otter (it takes shipsim's derived M^-1, G,
D and inertia so that both compute the same model), which ``check_agreement`` verifies.
"""

from __future__ import annotations

import math

import numpy as np

from shipsim.services.dynamics import otter


def smtrx(a):
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]], float)


def hmtrx(r):
    h = np.identity(6)
    h[0:3, 3:6] = smtrx(r).T
    return h


def rzyx(phi, theta, psi):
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


def tzyx(phi, theta):
    cphi, sphi, cth, sth = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    return np.array([[1, sphi * sth / cth, cphi * sth / cth], [0, cphi, -sphi], [0, sphi / cth, cphi / cth]])


class NumpyOtter:
    """The straightforward implementation (the benchmark's baseline)."""

    def __init__(self, p: otter.OtterParams) -> None:
        c = otter.constants(p)
        self.minv = c[otter._MINV : otter._MINV + 36].reshape(6, 6)
        self.g = c[otter._G : otter._G + 36].reshape(6, 6)
        self.ma = np.diag(c[otter._MA : otter._MA + 6])
        self.d = np.diag(c[otter._DLIN : otter._DLIN + 6])
        self.ig = c[otter._IG : otter._IG + 9].reshape(3, 3)
        self.rg = c[otter._RG : otter._RG + 3]
        self.rp = c[otter._RP : otter._RP + 3]
        self.m_tot, self.mp, self.grav = c[otter._MTOT], c[otter._MP] * c[otter._PLOAD], c[otter._GRAV]
        self.k_pos, self.k_neg = c[otter._KPOS], c[otter._KNEG]
        self.l1, self.l2 = c[otter._L1], c[otter._L2]
        self.n_min, self.n_max, self.t_n = c[otter._NMIN], c[otter._NMAX], c[otter._TN]
        self.rho_cf, self.draft, self.length, self.cd = c[otter._RHOCF], c[otter._DRAFT], c[otter._LEN], c[otter._CD]
        self.n_strip = int(c[otter._NSTRIP])
        self.vc, self.beta_c = c[otter._VC], c[otter._BETAC]

    def m2c(self, m, nu):
        m = 0.5 * (m + m.T)
        a = m[0:3, 0:3] @ nu[0:3] + m[0:3, 3:6] @ nu[3:6]
        b = m[3:6, 0:3] @ nu[0:3] + m[3:6, 3:6] @ nu[3:6]
        c = np.zeros((6, 6))
        c[0:3, 3:6] = -smtrx(a)
        c[3:6, 0:3] = -smtrx(a)
        c[3:6, 3:6] = -smtrx(b)
        return c

    def crossflow(self, nu_r):
        dx = self.length / self.n_strip
        y_h = n_h = 0.0
        x_l = -self.length / 2
        for _ in range(self.n_strip + 1):
            ucf = abs(nu_r[1] + x_l * nu_r[5]) * (nu_r[1] + x_l * nu_r[5])
            y_h -= 0.5 * self.rho_cf * self.draft * self.cd * ucf * dx
            n_h -= 0.5 * self.rho_cf * self.draft * self.cd * x_l * ucf * dx
            x_l += dx
        return np.array([0, y_h, 0, 0, 0, n_h])

    def step(self, eta, nu, n, u_cmd, dt):
        u_c = self.vc * math.cos(self.beta_c - eta[5])
        v_c = self.vc * math.sin(self.beta_c - eta[5])
        nu_c = np.array([u_c, v_c, 0, 0, 0, 0])
        dnu_c = np.array([nu[5] * v_c, -nu[5] * u_c, 0, 0, 0, 0])
        nu_r = nu - nu_c
        crb_cg = np.zeros((6, 6))
        crb_cg[0:3, 0:3] = self.m_tot * smtrx(nu[3:6])
        crb_cg[3:6, 3:6] = -smtrx(self.ig @ nu[3:6])
        h = hmtrx(self.rg)
        crb = h.T @ crb_cg @ h
        c = crb + self.m2c(self.ma, nu_r)
        r = rzyx(eta[3], eta[4], eta[5])
        f_p = r.T @ np.array([0, 0, self.mp * self.grav])
        g0 = np.concatenate([f_p, smtrx(self.rp) @ f_p])
        n = np.clip(n, self.n_min, self.n_max)
        thrust = np.array([(self.k_pos if x > 0 else self.k_neg) * x * abs(x) for x in n])
        tau = np.array([thrust[0] + thrust[1], 0, 0, 0, 0, -self.l1 * thrust[0] - self.l2 * thrust[1]])
        tau_damp = -self.d @ nu_r
        tau_damp[5] -= 10 * self.d[5, 5] * abs(nu_r[5]) * nu_r[5]
        total = tau + tau_damp + self.crossflow(nu_r) - c @ nu_r - self.g @ eta + g0
        nu_new = nu + dt * (dnu_c + self.minv @ total)
        n_new = n + dt * (u_cmd - n) / self.t_n
        eta_new = eta.copy()
        eta_new[0:3] = eta[0:3] + dt * rzyx(eta[3], eta[4], eta[5]) @ nu_new[0:3]
        eta_new[3:6] = eta[3:6] + dt * tzyx(eta[3], eta[4]) @ nu_new[3:6]
        return eta_new, nu_new, n_new
