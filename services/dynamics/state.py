"""The state vector every vessel model integrates: its layout, names and units.

May touch: nothing (constants only; the compiled kernels read them as constants).

``x = [eta (6), nu (6), actuator states (2)]`` (Fossen 2021, ch. 2 notation):

======  =====  ==========================================================  =========
index   name   meaning                                                     unit
======  =====  ==========================================================  =========
0       x      north position (NED)                                        m
1       y      east position                                               m
2       z      down position (heave)                                       m
3       phi    roll angle                                                  rad
4       theta  pitch angle                                                 rad
5       psi    heading (yaw) from north, clockwise                         rad
6       u      surge velocity (body)                                       m/s
7       v      sway velocity                                               m/s
8       w      heave velocity                                              m/s
9       p      roll rate                                                   rad/s
10      q      pitch rate                                                  rad/s
11      r      yaw rate                                                    rad/s
12, 13  --     the actual actuator states, named by the vessel kind's      rad or
               actuator fields (rudder angle and shaft speed, or port      rad/s
               and starboard shaft speeds)
======  =====  ==========================================================  =========

DOFs a model lacks stay 0 (the MMG ships: z, theta, w, q).
"""

from __future__ import annotations

# shipsim-jit: constants (the compiled kernels hold these values; see shipsim.common.jit)

#: Indices of the pose eta.
X, Y, Z, PHI, THETA, PSI = range(6)
#: Indices of the body velocity nu.
U, V, W, P, Q, R = range(6, 12)
#: eta is ``x[ETA:NU]``, nu is ``x[NU:ACT]``, the actuator states ``x[ACT:N_STATES]``.
ETA, NU, ACT = 0, 6, 12
#: Actuator states (and commands) per vessel.
N_ACTUATORS = 2
#: Length of the state vector.
N_STATES = ACT + N_ACTUATORS

#: Names of the rigid-body states ``x[0:ACT]``, in order.
NAMES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
#: Their units.
UNITS = ("m", "m", "m", "rad", "rad", "rad", "m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")
