"""ROS 2 over rmw_zenoh: every vessel a ROS 2 node on the run's Zenoh network, no bridge.

:mod:`.wire` (rmw_zenoh's keys, type hashes, attachments, liveliness tokens, QoS strings:
pure), :mod:`.convert` (shipsim messages to and from ROS 2 messages and CDR, REP 103/105
frames), :mod:`.component` (the service, ``shipsim run --ros2``). Needs the ``ros2`` extra.
"""
