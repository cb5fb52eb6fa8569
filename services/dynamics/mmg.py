"""MMG component model: hull + propeller + rudder, 4-DOF (ONRT) or 3-DOF (KVLCC2).

May touch: numpy, math (the kernels are compiled by :mod:`shipsim.common.jit`). No Zenoh, no files.

Equations of motion about the midship origin with the centre of gravity at x_G (Yasukawa &
Yoshimura 2015, eqs. 4-6); with x_G = 0 they are the paper's eqs. (1)-(4):

    (m + m_x) u_dot - (m + m_y) v r - x_G m r^2     = X_H + X_R + X_P          (1)
    (m + m_y) v_dot + (m + m_x) u r + x_G m r_dot   = Y_H + Y_R                (2)
    (I_xx + J_xx) p_dot = K_H + K_R - m g GM sin(phi) + m_x z_H u r           (3), 4-DOF only
    (I_zG + x_G^2 m + J_z) r_dot + x_G m (v_dot + u r) = N_H + N_R             (4)

Hull forces are the MMG polynomials in v' = v/U, r' = rL/U written dimensionally (so U = 0
is harmless), plus the heel terms Y_phi, N_phi, K_phi, K_p of the 4-DOF set. The hull's
roll moment from its lateral force is K = -z_H Y (z_H: depth of the lateral-force centre
below the CG, z down; likewise K_R = -z_HR Y_R), so the rudder heels the ship into the turn
first and the steady turn heels it outward. Propeller: T = N_p (1 - t_P) rho n^2 D^4 K_T(J),
J = u(1 - w_P)/(n D), n in rev/s = shaft_speed / 2 pi, ahead only (n <= 0 gives no thrust).
Rudder: the MMG standard inflow u_R, v_R, normal force F_N and X_R, Y_R, N_R (Yasukawa &
Yoshimura 2015, eqs. 33-46), with cos(phi) on Y_R and N_R in 4-DOF.

Sign convention: positive rudder angle gives F_N > 0 at a stern rudder, Y_R < 0 and N_R > 0:
the ship turns to starboard (psi increasing), as docs/concepts/frames.md says.

State (layout: :mod:`.state`): ``x = [eta(6), nu(6), rudder_angle (rad), shaft_speed (rad/s)]``;
input ``u = [rudder_angle_cmd, shaft_speed_cmd]``. The rudder servo moves the rudder towards the
command at the rate limit between integration steps (:func:`servo`).

A model module of the vessel registry (:mod:`shipsim.common.vessels`): :data:`Params`,
:func:`constants`, :func:`command_limits`, and the kernels :func:`kinetics`, :func:`pose_rate`,
:func:`actuator_step` that :mod:`.integrators` steps.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field

from shipsim.common.jit import njit
from .kinematics import eta_dot
from .params import ParamsBase
from .state import ACT, ETA, NU, PHI, P, Q, R, THETA, U, V, W, Z

DELTA, SHAFT = ACT, ACT + 1  # state indices of the actual rudder angle (rad) and shaft speed (rad/s)


class MMGParams(ParamsBase):
    """Parameters of an MMG ship. Primed coefficients are non-dimensional: forces by
    1/2 rho L d U^2, moments by 1/2 rho L^2 d U^2, v' = v/U, r' = rL/U, masses by
    1/2 rho L^2 d, yaw and roll added inertia by 1/2 rho L^4 d."""

    length: float = Field(gt=0)
    """Length between perpendiculars L, m."""
    beam: float = Field(gt=0)
    """Beam B, m."""
    draft: float = Field(gt=0)
    """Draft d, m."""
    mass: float = Field(gt=0)
    """Displacement mass m, kg."""
    x_g: float
    """Centre of gravity forward of the origin (midship), m."""
    rho: float = Field(gt=0)
    """Water density, kg/m^3."""
    g: float = Field(gt=0)
    """Acceleration of gravity, m/s^2."""
    yaw_gyration_over_length: float = Field(gt=0)
    """Yaw radius of gyration / L (I_zG = m (k L)^2)."""
    m_x: float = Field(ge=0)
    """Surge added mass m_x'."""
    m_y: float = Field(ge=0)
    """Sway added mass m_y'."""
    j_z: float = Field(ge=0)
    """Yaw added inertia J_z'."""
    roll: bool
    """4-DOF with roll (True) or 3-DOF (False)."""
    roll_gyration_over_beam: float = Field(ge=0)
    """Roll radius of gyration / B (I_xx = m (k B)^2); 4-DOF only."""
    j_x: float = Field(ge=0)
    """Roll added inertia J_x' (1/2 rho L^4 d); 4-DOF only."""
    gm: float = Field(ge=0)
    """Transverse metacentric height GM, m; 4-DOF only."""
    z_h_over_draft: float
    """Depth of the hull lateral-force centre below the CG / d; 4-DOF only."""
    z_hr_over_draft: float
    """Depth of the rudder force centre below the CG / d; 4-DOF only."""
    k_p: float
    """Roll damping K_p' (dimensional K = K_p' 1/2 rho U L^3 d p)."""
    k_phi: float
    """Heel moment K_phi' (K = K_phi' 1/2 rho L^2 d U^2 phi)."""
    y_phi: float
    """Heel sway force Y_phi' (Y = Y_phi' 1/2 rho L d U^2 phi)."""
    n_phi: float
    """Heel yaw moment N_phi' (N = N_phi' 1/2 rho L^2 d U^2 phi)."""
    resistance_form: Literal["U2", "u_abs_u"]
    """Straight-ahead resistance: MMG standard -R0' 1/2 rho L d U^2, or -R0' 1/2 rho L d u|u|
    (which does not push a ship at rest astern)."""
    r_0: float = Field(ge=0)
    """Resistance coefficient R_0'."""
    x_vv: float
    """Hull surge coefficient X_vv'."""
    x_vr: float
    """Hull surge coefficient X_vr'."""
    x_rr: float
    """Hull surge coefficient X_rr'."""
    x_vvvv: float
    """Hull surge coefficient X_vvvv'."""
    y_v: float
    """Hull sway coefficient Y_v'."""
    y_r: float
    """Hull sway coefficient Y_r' as given in the source."""
    y_r_lumps_centripetal: bool
    """True if the source's Y_r' has (m' + m_x') subtracted (sway written without the
    (m + m_x) u r term): the model then uses Y_r' + m' + m_x'."""
    y_vvv: float
    """Hull sway coefficient Y_vvv'."""
    y_vvr: float
    """Hull sway coefficient Y_vvr'."""
    y_vrr: float
    """Hull sway coefficient Y_vrr'."""
    y_rrr: float
    """Hull sway coefficient Y_rrr'."""
    n_v: float
    """Hull yaw coefficient N_v'."""
    n_r: float
    """Hull yaw coefficient N_r'."""
    n_vvv: float
    """Hull yaw coefficient N_vvv'."""
    n_vvr: float
    """Hull yaw coefficient N_vvr'."""
    n_vrr: float
    """Hull yaw coefficient N_vrr'."""
    n_rrr: float
    """Hull yaw coefficient N_rrr'."""
    propellers: int = Field(ge=1)
    """Number of (identical, lumped) propellers N_p."""
    propeller_diameter: float = Field(gt=0)
    """Propeller diameter D_P, m."""
    t_p: float
    """Thrust deduction factor t_P."""
    w_p0: float
    """Wake fraction at the propeller in straight motion w_P0."""
    x_p: float
    """Propeller position x_P' (fraction of L) in the drift of the propeller inflow."""
    k_0: float
    """Open-water K_T(J) = k_0 + k_1 J + k_2 J^2."""
    k_1: float
    """Open-water thrust polynomial k_1."""
    k_2: float
    """Open-water thrust polynomial k_2."""
    wake_model: Literal["yasukawa2015", "exponential", "constant"]
    """Wake change with drift: yasukawa2015 (C1, C2), exponential w_P0 exp(-4 beta_P^2), constant."""
    wake_c1: float
    """C_1 of the yasukawa2015 wake model."""
    wake_c2_pos: float
    """C_2 for beta_P > 0."""
    wake_c2_neg: float
    """C_2 for beta_P <= 0."""
    rudder_area: float = Field(gt=0)
    """Total movable rudder area A_R (all rudders), m^2."""
    rudder_eta: float = Field(gt=0, le=1)
    """eta = D_P / H_R (rudder span covered by the slipstream)."""
    f_alpha: float = Field(gt=0)
    """Rudder lift gradient f_alpha, 1/rad."""
    epsilon: float = Field(gt=0)
    """Wake ratio rudder/propeller epsilon."""
    kappa: float
    """Slipstream constant kappa."""
    t_r: float
    """Steering resistance deduction t_R."""
    a_h: float
    """Rudder force increase factor a_H."""
    x_h: float
    """Position of the additional lateral force x_H' (fraction of L)."""
    x_r: float
    """Rudder position x_R' (fraction of L)."""
    gamma_r_neg: float
    """Flow straightening gamma_R for beta_R < 0."""
    gamma_r_pos: float
    """Flow straightening gamma_R for beta_R >= 0."""
    l_r: float
    """Effective rudder position l_R' (fraction of L)."""
    rudder_max_deg: float = Field(gt=0, le=90)
    """Rudder angle limit, degrees."""
    rudder_rate_deg_s: float = Field(gt=0)
    """Rudder servo rate limit, degrees per second."""
    shaft_speed_max: float = Field(gt=0)
    """Largest shaft speed, rad/s."""
    shaft_time_constant: float = Field(ge=0)
    """First-order shaft response, s (0: the shaft follows the command at once)."""
    approach_speed: float = Field(gt=0)
    """Approach speed for turning circle and zigzag, m/s."""
    approach_shaft_speed: float = Field(gt=0)
    """Shaft speed at the approach speed, rad/s."""
    dt: float = Field(gt=0)
    """Default integration step, s."""


#: The parameter class of this model (the registry loads parameter files with it).
Params = MMGParams

(
    _L,
    _D,
    _M,
    _XG,
    _RHO,
    _G,
    _MX,
    _MY,
    _IZ,
    _ROLL,
    _IX,
    _GM,
    _ZH,
    _ZHR,
    _KP,
    _KPHI,
    _YPHI,
    _NPHI,
    _RFORM,
    _R0,
    _XVV,
    _XVR,
    _XRR,
    _XVVVV,
    _YV,
    _YR,
    _YVVV,
    _YVVR,
    _YVRR,
    _YRRR,
    _NV,
    _NR,
    _NVVV,
    _NVVR,
    _NVRR,
    _NRRR,
    _NP,
    _DP,
    _TP,
    _WP0,
    _XP,
    _K0,
    _K1,
    _K2,
    _WAKE,
    _C1,
    _C2P,
    _C2N,
    _AR,
    _ETA,
    _FA,
    _EPS,
    _KAPPA,
    _TR,
    _AH,
    _XH,
    _XR,
    _GRN,
    _GRP,
    _LR,
    _DMAX,
    _DRATE,
    _NMAX,
    _TN,
) = range(64)
N_CONSTANTS = 64
_WAKES = {"yasukawa2015": 0, "exponential": 1, "constant": 2}


def constants(p: MMGParams) -> np.ndarray:
    """Dimensional constants of the kernel, derived once from the parameters."""
    half_l2d = 0.5 * p.rho * p.length**2 * p.draft
    half_l4d = 0.5 * p.rho * p.length**4 * p.draft
    m_prime = p.mass / half_l2d
    y_r = p.y_r + (m_prime + p.m_x if p.y_r_lumps_centripetal else 0.0)
    c = np.zeros(N_CONSTANTS)
    i_zg = p.mass * (p.yaw_gyration_over_length * p.length) ** 2
    i_xx = p.mass * (p.roll_gyration_over_beam * p.beam) ** 2
    values = {
        _L: p.length,
        _D: p.draft,
        _M: p.mass,
        _XG: p.x_g,
        _RHO: p.rho,
        _G: p.g,
        _MX: p.m_x * half_l2d,
        _MY: p.m_y * half_l2d,
        _IZ: i_zg + p.x_g**2 * p.mass + p.j_z * half_l4d,
        _ROLL: 1.0 if p.roll else 0.0,
        _IX: i_xx + p.j_x * half_l4d,
        _GM: p.gm,
        _ZH: p.z_h_over_draft * p.draft,
        _ZHR: p.z_hr_over_draft * p.draft,
        _KP: p.k_p,
        _KPHI: p.k_phi,
        _YPHI: p.y_phi,
        _NPHI: p.n_phi,
        _RFORM: 0.0 if p.resistance_form == "U2" else 1.0,
        _R0: p.r_0,
        _XVV: p.x_vv,
        _XVR: p.x_vr,
        _XRR: p.x_rr,
        _XVVVV: p.x_vvvv,
        _YV: p.y_v,
        _YR: y_r,
        _YVVV: p.y_vvv,
        _YVVR: p.y_vvr,
        _YVRR: p.y_vrr,
        _YRRR: p.y_rrr,
        _NV: p.n_v,
        _NR: p.n_r,
        _NVVV: p.n_vvv,
        _NVVR: p.n_vvr,
        _NVRR: p.n_vrr,
        _NRRR: p.n_rrr,
        _NP: p.propellers,
        _DP: p.propeller_diameter,
        _TP: p.t_p,
        _WP0: p.w_p0,
        _XP: p.x_p,
        _K0: p.k_0,
        _K1: p.k_1,
        _K2: p.k_2,
        _WAKE: _WAKES[p.wake_model],
        _C1: p.wake_c1,
        _C2P: p.wake_c2_pos,
        _C2N: p.wake_c2_neg,
        _AR: p.rudder_area,
        _ETA: p.rudder_eta,
        _FA: p.f_alpha,
        _EPS: p.epsilon,
        _KAPPA: p.kappa,
        _TR: p.t_r,
        _AH: p.a_h,
        _XH: p.x_h * p.length,
        _XR: p.x_r * p.length,
        _GRN: p.gamma_r_neg,
        _GRP: p.gamma_r_pos,
        _LR: p.l_r,
        _DMAX: math.radians(p.rudder_max_deg),
        _DRATE: math.radians(p.rudder_rate_deg_s),
        _NMAX: p.shaft_speed_max,
        _TN: p.shaft_time_constant,
    }
    for k, v in values.items():
        c[k] = v
    return c


def straight_line_stability(p: MMGParams) -> float:
    """C = Y_v' N_r' - N_v' (Y_r' - m' - m_x') with the model's Y_r': > 0 course-stable."""
    m_prime = p.mass / (0.5 * p.rho * p.length**2 * p.draft)
    y_r = p.y_r + (m_prime + p.m_x if p.y_r_lumps_centripetal else 0.0)
    return p.y_v * p.n_r - p.n_v * (y_r - m_prime - p.m_x)


def command_limits(p: MMGParams) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) limits of the commands [rudder angle (rad), shaft speed (rad/s)]: the
    rudder within +-rudder_max_deg, the shaft ahead only up to shaft_speed_max."""
    dmax = math.radians(p.rudder_max_deg)
    return np.array([-dmax, 0.0]), np.array([dmax, p.shaft_speed_max])


@njit
def servo(x, u, c, dt):
    """Rudder servo: move towards the (limited) command at most at the rate limit over
    ``dt``; an instantaneous shaft follows its command."""
    target = min(max(u[0], -c[_DMAX]), c[_DMAX])
    step = c[_DRATE] * dt
    err = target - x[DELTA]
    x[DELTA] += min(max(err, -step), step)
    if c[_TN] == 0.0:
        x[SHAFT] = u[1]


actuator_step = servo


@njit
def pose_rate(x, out):
    """eta_dot into ``out[0:6]``. The MMG models have no heave or pitch: z and theta stay
    0, so the zyx kinematics reduce to phi_dot = p, psi_dot = r cos(phi),
    x_dot = u cos(psi) - v cos(phi) sin(psi), y_dot = u sin(psi) + v cos(phi) cos(psi)."""
    eta_dot(x[ETA:NU], x[NU:ACT], out)
    out[Z] = 0.0
    out[THETA] = 0.0


@njit
def kinetics(x, u, c, out):
    """Write nu_dot and the actuator derivatives into ``out[NU:N_STATES]`` (paper eqs. 1-4).

    Parameters
    ----------
    x : ndarray, shape (N_STATES,)
        State: eta (m, rad), nu (m/s, rad/s), rudder angle (rad), shaft speed (rad/s).
    u : ndarray, shape (2,)
        Commanded rudder angle (rad) and shaft speed (rad/s).
    c : ndarray
        Constants from :func:`constants`.
    out : ndarray, shape (N_STATES,)
        Receives the derivatives (``out[0:6]`` is left for :func:`pose_rate`).
    """
    length, rho = c[_L], c[_RHO]
    uu, v, p, r, phi = x[U], x[V], x[P], x[R], x[PHI]
    delta = x[DELTA]
    n = x[SHAFT] / (2.0 * math.pi)  # rev/s
    big_u = math.sqrt(uu * uu + v * v)
    half = 0.5 * rho * length * c[_D]
    roll = c[_ROLL] > 0.5
    if not roll:
        phi = 0.0
        p = 0.0

    # Hull (MMG polynomials, dimensional).
    if c[_RFORM] > 0.5:
        x0 = -c[_R0] * uu * abs(uu)
    else:
        x0 = -c[_R0] * big_u * big_u
    rl = r * length
    if big_u > 1e-9:
        inv_u = 1.0 / big_u
        v4_u2 = v**4 * inv_u * inv_u
        beta = math.atan2(-v, uu)
        r_prime = rl * inv_u
    else:
        inv_u = 0.0
        v4_u2 = 0.0
        beta = 0.0
        r_prime = 0.0
    x_h = half * (x0 + c[_XVV] * v * v + c[_XVR] * v * rl + c[_XRR] * rl * rl + c[_XVVVV] * v4_u2)
    y_lat = half * (
        c[_YV] * v * big_u
        + c[_YR] * rl * big_u
        + (c[_YVVV] * v**3 + c[_YVVR] * v * v * rl + c[_YVRR] * v * rl * rl + c[_YRRR] * rl**3) * inv_u
    )
    n_lat = (
        half
        * length
        * (
            c[_NV] * v * big_u
            + c[_NR] * rl * big_u
            + (c[_NVVV] * v**3 + c[_NVVR] * v * v * rl + c[_NVRR] * v * rl * rl + c[_NRRR] * rl**3) * inv_u
        )
    )
    y_h = y_lat + half * c[_YPHI] * big_u * big_u * phi
    n_h = n_lat + half * length * c[_NPHI] * big_u * big_u * phi
    k_h = -c[_ZH] * y_lat + half * c[_KP] * big_u * length * length * p + half * length * c[_KPHI] * big_u * big_u * phi

    # Propeller(s).
    beta_p = beta - c[_XP] * r_prime
    wake = int(c[_WAKE])
    if wake == 0:
        c2 = c[_C2P] if beta_p > 0.0 else c[_C2N]
        w_p = 1.0 - (1.0 - c[_WP0]) * (1.0 + (1.0 - math.exp(-c[_C1] * abs(beta_p))) * (c2 - 1.0))
    elif wake == 1:
        w_p = c[_WP0] * math.exp(-4.0 * beta_p * beta_p)
    else:
        w_p = c[_WP0]
    u_p = (1.0 - w_p) * uu
    dp = c[_DP]
    if n > 0.0:
        j = u_p / (n * dp)
        k_t = c[_K0] + c[_K1] * j + c[_K2] * j * j
        x_p = c[_NP] * (1.0 - c[_TP]) * rho * n * n * dp**4 * k_t
        slip = u_p * u_p + 8.0 * k_t * n * n * dp * dp / math.pi
        u_slip = math.sqrt(slip) if slip > 0.0 else 0.0
    else:
        x_p = 0.0
        u_slip = abs(u_p)

    # Rudder(s).
    beta_r = beta - c[_LR] * r_prime
    gamma_r = c[_GRN] if beta_r < 0.0 else c[_GRP]
    v_r = big_u * gamma_r * beta_r
    a = u_p + c[_KAPPA] * (u_slip - u_p)
    u_r = c[_EPS] * math.sqrt(max(c[_ETA] * a * a + (1.0 - c[_ETA]) * u_p * u_p, 0.0))
    if u_p < 0.0:
        u_r = -u_r
    alpha_r = delta - math.atan2(v_r, u_r)
    f_n = 0.5 * rho * c[_AR] * c[_FA] * (u_r * u_r + v_r * v_r) * math.sin(alpha_r)
    cphi = math.cos(phi)
    x_r = -(1.0 - c[_TR]) * f_n * math.sin(delta)
    y_r = -(1.0 + c[_AH]) * f_n * math.cos(delta) * cphi
    n_r = -(c[_XR] + c[_AH] * c[_XH]) * f_n * math.cos(delta) * cphi
    k_r = -c[_ZHR] * y_r

    # Equations of motion.
    m, mx, my, xg = c[_M], c[_MX], c[_MY], c[_XG]
    u_dot = (x_h + x_r + x_p + (m + my) * v * r + xg * m * r * r) / (m + mx)
    b1 = y_h + y_r - (m + mx) * uu * r
    b2 = n_h + n_r - xg * m * uu * r
    a11, a12, a22 = m + my, xg * m, c[_IZ]
    det = a11 * a22 - a12 * a12
    v_dot = (a22 * b1 - a12 * b2) / det
    r_dot = (a11 * b2 - a12 * b1) / det
    if roll:
        p_dot = (k_h + k_r - m * c[_G] * c[_GM] * math.sin(phi) + mx * c[_ZH] * uu * r) / c[_IX]
    else:
        p_dot = 0.0
    out[U] = u_dot
    out[V] = v_dot
    out[W] = 0.0
    out[P] = p_dot
    out[Q] = 0.0
    out[R] = r_dot
    out[DELTA] = 0.0
    if c[_TN] > 0.0:
        out[SHAFT] = (min(max(u[1], 0.0), c[_NMAX]) - x[SHAFT]) / c[_TN]
    else:
        out[SHAFT] = 0.0
