"""Foxglove: a run's messages in Foxglove's well-known schemas, exported or served live.

:mod:`.frames` (shipsim's NED frames in ROS's ENU ones), :mod:`.scene` (messages to
Foxglove messages), :mod:`.jsonform` (the JSON form of every message), :mod:`.sink`
(channels), :mod:`.export` (``shipsim export foxglove``), :mod:`.component` (the live
server, ``shipsim run --foxglove``), :mod:`.layout`. Needs the ``foxglove`` extra.
"""
