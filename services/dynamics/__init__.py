"""Vessel dynamics: the models (pure), their integrator, and the service that runs them.

Core (no Zenoh, no files, no clock): :mod:`.kinematics`, :mod:`.integrators`,
:mod:`.mmg` (ONRT 4-DOF, KVLCC2 3-DOF), :mod:`.otter` (Fossen 6-DOF), :mod:`.vessel`
(actuators, saturation, stepping), :mod:`.maneuvers` (turning circle and zigzag metrics).
Edges: :mod:`.params` reads parameter files, :mod:`.node` wires vessels to the bus,
:mod:`.maneuver_cli` is ``shipsim maneuver``.

State layout shared by every model: ``x = [x, y, z, phi, theta, psi, u, v, w, p, q, r,
actuator states...]`` (eta in NED, nu in the body frame); DOFs a model lacks stay 0.
"""
