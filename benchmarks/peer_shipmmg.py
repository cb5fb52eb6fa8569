"""Run the PyPI package shipmmg (a peer MMG implementation, test extra only) on the same
inputs as shipsim's MMG model: same coefficients, same initial speed, and shipsim's own
rudder-angle history fed in as the peer's input."""

from __future__ import annotations

import math

import numpy as np

from shipsim.services.dynamics.maneuvers import Trajectory


def run_peer(p, u0: float, ours: Trajectory) -> Trajectory:
    """shipmmg's 3-DOF MMG (DOP853, rtol 1e-9) over the samples of ``ours``."""
    from shipmmg.mmg_3dof import Mmg3DofBasicParams, Mmg3DofManeuveringParams, simulate_mmg_3dof

    rho, length, d = p.rho, p.length, p.draft
    h2, h4 = 0.5 * rho * length**2 * d, 0.5 * rho * length**4 * d
    basic = Mmg3DofBasicParams(
        L_pp=length,
        B=p.beam,
        d=d,
        x_G=p.x_g,
        D_p=p.propeller_diameter,
        m=p.mass,
        I_zG=p.mass * (p.yaw_gyration_over_length * length) ** 2,
        A_R=p.rudder_area,
        η=p.rudder_eta,
        m_x=p.m_x * h2,
        m_y=p.m_y * h2,
        J_z=p.j_z * h4,
        f_α=p.f_alpha,
        ϵ=p.epsilon,
        t_R=p.t_r,
        x_R=p.x_r * length,
        a_H=p.a_h,
        x_H=p.x_h * length,
        γ_R_minus=p.gamma_r_neg,
        γ_R_plus=p.gamma_r_pos,
        l_R=p.l_r,
        κ=p.kappa,
        t_P=p.t_p,
        w_P0=p.w_p0,
        x_P=p.x_p,
    )
    man = Mmg3DofManeuveringParams(
        k_0=p.k_0,
        k_1=p.k_1,
        k_2=p.k_2,
        R_0_dash=p.r_0,
        X_vv_dash=p.x_vv,
        X_vr_dash=p.x_vr,
        X_rr_dash=p.x_rr,
        X_vvvv_dash=p.x_vvvv,
        Y_v_dash=p.y_v,
        Y_r_dash=p.y_r,
        Y_vvv_dash=p.y_vvv,
        Y_vvr_dash=p.y_vvr,
        Y_vrr_dash=p.y_vrr,
        Y_rrr_dash=p.y_rrr,
        N_v_dash=p.n_v,
        N_r_dash=p.n_r,
        N_vvv_dash=p.n_vvv,
        N_vvr_dash=p.n_vvr,
        N_vrr_dash=p.n_vrr,
        N_rrr_dash=p.n_rrr,
    )
    t = ours["t"]
    nps = np.full(len(t), ours["shaft_speed"][0] / (2 * math.pi))
    sol = simulate_mmg_3dof(
        basic, man, list(t), list(ours["rudder_angle"]), list(nps), u0=u0, ρ=rho, method="DOP853", rtol=1e-9, atol=1e-9
    )
    u, v, r, x, y, psi, delta, _ = sol.sol(t)
    return Trajectory(
        ("t", "x", "y", "psi", "u", "v", "r", "rudder_angle"), np.column_stack([t, x, y, psi, u, v, r, delta])
    )
