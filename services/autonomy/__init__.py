"""The autonomy: the paper's LiDAR cost-function avoidance, PID heading control, waypoints.

Core (pure): :mod:`.planners` (the ``paper`` planner and the registry for others),
:mod:`.pid` (heading PID, paper eqs. (17)-(18)), :mod:`.waypoints` (the waypoint manager),
:mod:`.control` (from heading to actuators per vessel kind, paper eq. (9)), :mod:`.params`
(parameter files in ``data/``). Edge: :mod:`.node` (the autonomy service). It knows the world
only through its vessel's state, scan and mission: never the world's geometry.
"""
