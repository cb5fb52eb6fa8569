"""The 2-D raycast LiDAR (paper section 3.2, eqs. (10)-(11)).

Core (pure): :mod:`.raycast` (exact ray casting on a uniform grid), :mod:`.sensor` (ray
bearings, mount offset, noise, dropout). Edge: :mod:`.node` wires it to the bus: vessel
states and the world's geometry in, ``vessel/<vid>/scan`` out.
"""
