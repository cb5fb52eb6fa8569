"""Otter USV: Fossen's 6-DOF model, paper eqs. (5)-(9).

May touch: numpy, math (the kernels are compiled by :mod:`shipsim.common.jit`). No Zenoh, no files.

    M nu_dot + C(nu_r) nu_r + D(nu_r) nu_r + g(eta) - g_0 = tau           (paper eq. 5)

with M = M_RB + M_A, C = C_RB(nu) + C_A(nu_r), linear damping plus quadratic yaw damping
and strip-theory cross-flow drag, hydrostatic restoring G eta of two pontoons, the payload
load g_0 on the force side (as in Fossen's simulator, although eq. (5) writes it on the left),
an ocean current (nu_r = nu - nu_c), and two propellers T_i = k n_i |n_i| (k_pos ahead,
k_neg astern) with first-order shaft dynamics. Control allocation is paper eq. (9):
tau_X = T_1 + T_2, tau_N = -l_1 T_1 - l_2 T_2.

Facts (equations and numbers) from T. I. Fossen, *Handbook of Marine Craft Hydrodynamics
and Motion Control*, 2nd ed., Wiley 2021, ch. 3, 4, 6, and the Otter model of Fossen's
PythonVehicleSimulator (``vehicles/otter.py``, 2024); the numbers and where each comes from
are in ``data/otter.toml``. The code is ours.

State (layout: :mod:`.state`): ``x = [eta(6), nu(6), n_port, n_starboard]``; input
``u = [n_port_cmd, n_starboard_cmd]`` (rad/s). The model's port propeller is Fossen's
propeller 1 (lever arm l1 = -0.395 m).

A model module of the vessel registry (:mod:`shipsim.common.vessels`): :data:`Params`,
:func:`constants`, :func:`command_limits`, and the kernels :func:`kinetics`, :func:`pose_rate`,
:func:`actuator_step` that :mod:`.integrators` steps.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from shipsim.common.jit import njit
from .kinematics import eta_dot
from .params import ParamsBase
from .state import ACT, ETA, NU, PHI, PSI, R, THETA

N_PORT, N_STBD = ACT, ACT + 1  # state indices of the actual shaft speeds port, starboard (rad/s)


class OtterParams(ParamsBase):
    """Parameters of the Otter model (SI units). Defaults are none: the file gives them all."""

    length: float = Field(gt=0)
    """Length overall L, m."""
    beam: float = Field(gt=0)
    """Beam B, m."""
    hull_mass: float = Field(gt=0)
    """Mass of the hull without payload, kg."""
    payload_kg: float = Field(ge=0)
    """Payload mass m_p, kg (10 gives the paper's 65 kg total; Fossen's default is 25)."""
    payload_x: float
    """Payload position in the body frame, x (forward), m."""
    payload_y: float
    """Payload position in the body frame, y (starboard), m."""
    payload_z: float
    """Payload position in the body frame, z (down), m."""
    hull_cg_x: float
    """Centre of gravity of the hull alone, x, m."""
    hull_cg_y: float
    """Centre of gravity of the hull alone, y, m."""
    hull_cg_z: float
    """Centre of gravity of the hull alone, z (down), m."""
    r44_over_beam: float = Field(gt=0)
    """Roll radius of gyration of the hull, fraction of B (R44 = 0.4 B)."""
    r55_over_length: float = Field(gt=0)
    """Pitch radius of gyration, fraction of L (R55 = 0.25 L)."""
    r66_over_length: float = Field(gt=0)
    """Yaw radius of gyration, fraction of L (R66 = 0.25 L)."""
    rho: float = Field(gt=0)
    """Water density for mass, hydrostatics and added mass, kg/m^3."""
    rho_crossflow: float = Field(gt=0)
    """Water density in the cross-flow drag integral, kg/m^3 (Fossen's code uses 1026)."""
    g: float = Field(gt=0)
    """Acceleration of gravity, m/s^2."""
    u_max: float = Field(gt=0)
    """Maximum speed U_max, m/s (sets the surge damping X_u)."""
    max_thrust_ahead_kgf: float = Field(gt=0)
    """Total bollard thrust ahead in kgf (24.4): X_u = -max_thrust * g / U_max and n_max."""
    max_thrust_astern_kgf: float = Field(gt=0)
    """Total bollard thrust astern in kgf (13.6): sets n_min."""
    t_sway: float = Field(gt=0)
    """Sway time constant T_sway, s (Y_v = -M22 / T_sway)."""
    t_yaw: float = Field(gt=0)
    """Yaw time constant T_yaw, s (N_r = -M66 / T_yaw)."""
    zeta_heave: float = Field(ge=0)
    """Relative damping in heave."""
    zeta_roll: float = Field(ge=0)
    """Relative damping in roll."""
    zeta_pitch: float = Field(ge=0)
    """Relative damping in pitch."""
    yaw_quadratic_factor: float = Field(ge=0)
    """Nonlinear yaw damping N = -factor * D66 |r| r (Fossen: 10)."""
    pontoon_beam: float = Field(gt=0)
    """Beam of one pontoon, m."""
    pontoon_y: float = Field(gt=0)
    """Lateral position of each pontoon's waterline centroid, m."""
    pontoon_cw: float = Field(gt=0, le=1)
    """Waterplane area coefficient of a pontoon."""
    pontoon_cb: float = Field(gt=0, le=1)
    """Block coefficient of a pontoon."""
    longitudinal_inertia_scale: float = Field(gt=0)
    """Scale on the pontoon waterplane I_L (Fossen: 0.8)."""
    lcf: float
    """Longitudinal centre of flotation from CO, m (the spring stiffness is moved from CF to CO)."""
    added_mass_surge: float
    """X_udot as a multiple of the hull mass (-0.1)."""
    added_mass_sway: float
    """Y_vdot as a multiple of the hull mass (-1.5)."""
    added_mass_heave: float
    """Z_wdot as a multiple of the hull mass (-1.0)."""
    added_inertia_roll: float
    """K_pdot as a multiple of I_xx (-0.2)."""
    added_inertia_pitch: float
    """M_qdot as a multiple of I_yy (-0.8)."""
    added_inertia_yaw: float
    """N_rdot as a multiple of I_zz (-1.7)."""
    k_pos: float = Field(gt=0)
    """Thrust coefficient ahead per propeller, N/(rad/s)^2 (T = k_pos n|n| for n > 0)."""
    k_neg: float = Field(gt=0)
    """Thrust coefficient astern per propeller, N/(rad/s)^2 (T = k_neg n|n| for n <= 0)."""
    propeller_y: float = Field(gt=0)
    """Lever arm of each propeller, m (l1 = -y port, l2 = +y starboard)."""
    shaft_time_constant: float = Field(gt=0)
    """Propeller shaft speed time constant T_n, s."""
    crossflow_strips: int = Field(ge=1)
    """Number of strips in the cross-flow integral (strip points = strips + 1)."""
    current_speed: float = Field(ge=0)
    """Ocean current speed V_c, m/s."""
    current_direction: float
    """Direction the current flows towards, beta_c, rad from north, clockwise."""
    payload_weight_load: bool
    """Add the payload's weight at r_p as the load g_0 (Fossen's simulator: True). Its mass
    is in the displacement already, so this trims the boat (z ~ 0.04 m, theta ~ -0.026 rad
    at 25 kg) and makes a boat at rest creep ahead at -sin(theta) m_p g / |X_u| (8 cm/s at
    25 kg, 1.3 cm/s at 10 kg). False: the physically consistent model, which comes to rest."""
    dt: float = Field(gt=0)
    """Default integration step, s."""


#: The parameter class of this model (the registry loads parameter files with it).
Params = OtterParams


# Hoerner's 2-D cross-flow drag coefficient of a rectangular section versus B/(2T)
# (Hoerner 1965, as tabulated in Fossen's MSS toolbox). Interpolated linearly.
HOERNER_B_2T = np.array(
    [
        0.0109,
        0.1766,
        0.3530,
        0.4519,
        0.4728,
        0.4929,
        0.4933,
        0.5585,
        0.6464,
        0.8336,
        0.9880,
        1.3081,
        1.6392,
        1.8600,
        2.3129,
        2.6000,
        3.0088,
        3.4508,
        3.7379,
        4.0031,
    ]
)
HOERNER_CD = np.array(
    [
        1.9661,
        1.9657,
        1.8976,
        1.7872,
        1.5837,
        1.2786,
        1.2108,
        1.0836,
        0.9986,
        0.8796,
        0.8284,
        0.7599,
        0.6914,
        0.6571,
        0.6307,
        0.5962,
        0.5868,
        0.5859,
        0.5599,
        0.5593,
    ]
)


def skew(a) -> np.ndarray:
    """S(a): the cross-product matrix, S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def transform_h(r) -> np.ndarray:
    """H(r) (Fossen eq. 3.29): moves a 6-DOF system matrix from point r to the CO."""
    h = np.eye(6)
    h[0:3, 3:6] = skew(r).T
    return h


# Offsets into the constant vector of the kernel.
_MINV, _G = 0, 36
_MA, _DLIN, _IG, _RG, _RP = 72, 78, 84, 93, 96
(
    _MTOT,
    _MP,
    _GRAV,
    _KPOS,
    _KNEG,
    _L1,
    _L2,
    _NMIN,
    _NMAX,
    _TN,
    _NQ,
    _RHOCF,
    _DRAFT,
    _BPONT,
    _LEN,
    _CD,
    _NSTRIP,
    _VC,
    _BETAC,
    _PLOAD,
) = range(99, 119)
N_CONSTANTS = 119


def constants(p: OtterParams) -> np.ndarray:
    """Everything the kernel needs, derived once from the parameters (Fossen ch. 3, 4, 6).

    Returns
    -------
    ndarray, shape (N_CONSTANTS,)
        Flat float64 vector (M^-1, G, diag M_A, diag D, I_g, r_g, r_p and scalars).
    """
    m, mp = p.hull_mass, p.payload_kg
    m_tot = m + mp
    rp = np.array([p.payload_x, p.payload_y, p.payload_z])
    rg_hull = np.array([p.hull_cg_x, p.hull_cg_y, p.hull_cg_z])
    rg = (m * rg_hull + mp * rp) / m_tot  # CG of hull and payload
    s_rg, s_rp = skew(rg), skew(rp)
    r44, r55, r66 = p.r44_over_beam * p.beam, p.r55_over_length * p.length, p.r66_over_length * p.length
    # Inertia dyadic as Fossen's simulator builds it: the hull's about its CG plus the
    # parallel-axis terms of the hull (at the combined CG) and of the payload.
    ig = m * np.diag([r44**2, r55**2, r66**2]) - m * s_rg @ s_rg - mp * s_rp @ s_rp
    mrb_cg = np.zeros((6, 6))
    mrb_cg[0:3, 0:3] = m_tot * np.eye(3)
    mrb_cg[3:6, 3:6] = ig
    h_rg = transform_h(rg)
    mrb = h_rg.T @ mrb_cg @ h_rg
    ma = -np.array(
        [
            p.added_mass_surge * m,
            p.added_mass_sway * m,
            p.added_mass_heave * m,
            p.added_inertia_roll * ig[0, 0],
            p.added_inertia_pitch * ig[1, 1],
            p.added_inertia_yaw * ig[2, 2],
        ]
    )
    mass = mrb + np.diag(ma)

    # Hydrostatics of two pontoons (Fossen 2021 ch. 4).
    nabla = m_tot / p.rho
    draft = nabla / (2 * p.pontoon_cb * p.pontoon_beam * p.length)
    aw_pont = p.pontoon_cw * p.length * p.pontoon_beam
    cw = p.pontoon_cw
    i_t = (
        2 * (1 / 12) * p.length * p.pontoon_beam**3 * (6 * cw**3 / ((1 + cw) * (1 + 2 * cw)))
        + 2 * aw_pont * p.pontoon_y**2
    )
    i_l = p.longitudinal_inertia_scale * 2 * (1 / 12) * p.pontoon_beam * p.length**3
    kb = (1 / 3) * (5 * draft / 2 - 0.5 * nabla / (p.length * p.pontoon_beam))
    kg = draft - rg[2]
    gm_t = kb + i_t / nabla - kg
    gm_l = kb + i_l / nabla - kg
    g33 = p.rho * p.g * 2 * aw_pont
    g44 = p.rho * p.g * nabla * gm_t
    g55 = p.rho * p.g * nabla * gm_l
    h_cf = transform_h(np.array([p.lcf, 0.0, 0.0]))
    g_co = h_cf.T @ np.diag([0.0, 0.0, g33, g44, g55, 0.0]) @ h_cf

    # Linear damping.
    w3, w4, w5 = math.sqrt(g33 / mass[2, 2]), math.sqrt(g44 / mass[3, 3]), math.sqrt(g55 / mass[4, 4])
    d_lin = -np.array(
        [
            -p.max_thrust_ahead_kgf * p.g / p.u_max,
            -mass[1, 1] / p.t_sway,
            -2 * p.zeta_heave * w3 * mass[2, 2],
            -2 * p.zeta_roll * w4 * mass[3, 3],
            -2 * p.zeta_pitch * w5 * mass[4, 4],
            -mass[5, 5] / p.t_yaw,
        ]
    )

    c = np.zeros(N_CONSTANTS)
    c[_MINV : _MINV + 36] = np.linalg.inv(mass).ravel()
    c[_G : _G + 36] = g_co.ravel()
    c[_MA : _MA + 6] = ma
    c[_DLIN : _DLIN + 6] = d_lin
    c[_IG : _IG + 9] = ig.ravel()
    c[_RG : _RG + 3] = rg
    c[_RP : _RP + 3] = rp
    n_max, n_min = shaft_limits(p)
    c[[_MTOT, _MP, _GRAV, _KPOS, _KNEG, _L1, _L2, _NMIN, _NMAX, _TN, _NQ]] = [
        m_tot,
        mp,
        p.g,
        p.k_pos,
        p.k_neg,
        -p.propeller_y,
        p.propeller_y,
        n_min,
        n_max,
        p.shaft_time_constant,
        p.yaw_quadratic_factor,
    ]
    c[[_RHOCF, _DRAFT, _BPONT, _LEN, _NSTRIP, _VC, _BETAC]] = [
        p.rho_crossflow,
        draft,
        p.pontoon_beam,
        p.length,
        p.crossflow_strips,
        p.current_speed,
        p.current_direction,
    ]
    c[_PLOAD] = 1.0 if p.payload_weight_load else 0.0
    c[_CD] = float(np.interp(p.pontoon_beam / (2 * draft), HOERNER_B_2T, HOERNER_CD))
    return c


def shaft_limits(p: OtterParams) -> tuple[float, float]:
    """(n_max, n_min), rad/s: the shaft speeds at which each propeller gives half the
    bollard thrust ahead / astern."""
    n_max = math.sqrt(0.5 * p.max_thrust_ahead_kgf * p.g / p.k_pos)
    n_min = -math.sqrt(0.5 * p.max_thrust_astern_kgf * p.g / p.k_neg)
    return n_max, n_min


def command_limits(p: OtterParams) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) limits of the commands [port, starboard shaft speed], rad/s
    (:func:`shaft_limits` for both)."""
    n_max, n_min = shaft_limits(p)
    return np.array([n_min, n_min]), np.array([n_max, n_max])


@njit
def pose_rate(x, out):
    """eta_dot = J(eta) nu into ``out[0:6]`` (6 DOF, Fossen eq. 2.40)."""
    eta_dot(x[ETA:NU], x[NU:ACT], out)


@njit
def actuator_step(x, u, c, dt):
    """No discrete actuator dynamics: the shafts are first-order states of :func:`kinetics`."""


@njit
def kinetics(x, u, c, out):
    """Write nu_dot and the shaft accelerations into ``out[NU:N_STATES]`` (paper eq. 5).

    Parameters
    ----------
    x : ndarray, shape (N_STATES,)
        State: eta (m, rad), nu (m/s, rad/s), actual shaft speeds port, starboard (rad/s).
    u : ndarray, shape (2,)
        Commanded shaft speeds port, starboard, rad/s (already saturated).
    c : ndarray
        Constants from :func:`constants`.
    out : ndarray, shape (N_STATES,)
        Receives the derivatives (``out[0:6]`` is left for :func:`pose_rate`).
    """
    psi = x[PSI]
    # Ocean current in the body frame and its time derivative (rotation only).
    u_c = c[_VC] * math.cos(c[_BETAC] - psi)
    v_c = c[_VC] * math.sin(c[_BETAC] - psi)
    nu_r = x[NU:ACT].copy()
    nu_r[0] -= u_c
    nu_r[1] -= v_c
    omega = x[NU + 3 : ACT]

    # Rigid-body Coriolis C_RB(nu) applied to nu_r: C_RB = H(rg)^T C_RB^CG H(rg),
    # C_RB^CG = diag(m S(omega), -S(I_g omega)) (Fossen eq. 3.64, moved from CG to CO).
    rg = c[_RG : _RG + 3]
    ig = c[_IG : _IG + 9].reshape(3, 3)
    v_lin = nu_r[0:3] + np.cross(nu_r[3:6], rg)  # H(rg) nu_r, linear part
    f_rb = c[_MTOT] * np.cross(omega, v_lin)
    n_rb = np.cross(nu_r[3:6], ig @ omega)
    m_rb = np.cross(rg, f_rb) + n_rb

    # Added-mass Coriolis C_A(nu_r) nu_r (Fossen eq. 6.43, diagonal M_A).
    ma = c[_MA : _MA + 6]
    a1 = ma[0:3] * nu_r[0:3]
    a2 = ma[3:6] * nu_r[3:6]
    f_a = np.cross(nu_r[3:6], a1)
    m_a = np.cross(nu_r[0:3], a1) + np.cross(nu_r[3:6], a2)

    # Payload load g_0 in BODY: R^T [0, 0, m_p g] and its moment about the CO.
    cphi, sphi = math.cos(x[PHI]), math.sin(x[PHI])
    cth, sth = math.cos(x[THETA]), math.sin(x[THETA])
    wp = c[_MP] * c[_GRAV] * c[_PLOAD]
    f_p = np.array([-sth * wp, cth * sphi * wp, cth * cphi * wp])
    m_p = np.cross(c[_RP : _RP + 3], f_p)

    # Propellers: saturate the actual shaft speed, thrust k n|n| (paper eqs. 7-9).
    n1 = min(max(x[N_PORT], c[_NMIN]), c[_NMAX])
    n2 = min(max(x[N_STBD], c[_NMIN]), c[_NMAX])
    t1 = (c[_KPOS] if n1 > 0 else c[_KNEG]) * n1 * abs(n1)
    t2 = (c[_KPOS] if n2 > 0 else c[_KNEG]) * n2 * abs(n2)

    # Cross-flow drag by strip theory over the length (one pontoon's beam, Hoerner's C_D).
    n_strip = int(c[_NSTRIP])
    length = c[_LEN]
    dx = length / n_strip
    k_cf = 0.5 * c[_RHOCF] * c[_DRAFT] * c[_CD] * dx
    y_cf = 0.0
    n_cf = 0.0
    for i in range(n_strip + 1):
        xl = -length / 2 + i * dx
        vr = nu_r[1] + xl * nu_r[5]
        ucf = abs(vr) * vr
        y_cf -= k_cf * ucf
        n_cf -= k_cf * xl * ucf

    # Sum of forces: tau + damping + cross-flow - C nu_r - G eta + g_0.
    d_lin = c[_DLIN : _DLIN + 6]
    g_mat = c[_G : _G + 36].reshape(6, 6)
    g_eta = g_mat @ x[ETA:NU]
    tau = np.empty(6)
    tau[0] = t1 + t2 - d_lin[0] * nu_r[0] - f_rb[0] - f_a[0] + f_p[0]
    tau[1] = -d_lin[1] * nu_r[1] + y_cf - f_rb[1] - f_a[1] + f_p[1]
    tau[2] = -d_lin[2] * nu_r[2] - f_rb[2] - f_a[2] + f_p[2]
    tau[3] = -d_lin[3] * nu_r[3] - m_rb[0] - m_a[0] + m_p[0]
    tau[4] = -d_lin[4] * nu_r[4] - m_rb[1] - m_a[1] + m_p[1]
    tau[5] = (
        -c[_L1] * t1
        - c[_L2] * t2
        - d_lin[5] * nu_r[5]
        - c[_NQ] * d_lin[5] * abs(nu_r[5]) * nu_r[5]
        + n_cf
        - m_rb[2]
        - m_a[2]
        + m_p[2]
    )
    for i in range(6):
        tau[i] -= g_eta[i]

    minv = c[_MINV : _MINV + 36].reshape(6, 6)
    nu_dot = minv @ tau
    r = x[R]
    nu_dot[0] += r * v_c  # d/dt nu_c in BODY
    nu_dot[1] -= r * u_c
    for i in range(6):
        out[NU + i] = nu_dot[i]
    out[N_PORT] = (u[0] - n1) / c[_TN]
    out[N_STBD] = (u[1] - n2) / c[_TN]
