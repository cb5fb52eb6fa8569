"""shipsim: a distributed simulator for autonomous ship navigation on Eclipse Zenoh.

Subpackages: :mod:`shipsim.common` (messages, codec, keys, bus, clock protocol),
:mod:`shipsim.services` (one folder per service process), :mod:`shipsim.deploy` (router,
launcher, launch files, Zenoh configs). The ``shipsim`` command is :mod:`shipsim.cli`.
"""

__version__ = "0.1.0"
