"""The Rerun view of a run, fed from Zenoh like any other subscriber.

:mod:`.draw` (pure geometry of the views), :mod:`.scene` (messages to Rerun entities and
the default blueprint), :mod:`.columns` (per-step rows as ready Arrow columns),
:mod:`.sinks` (.rrd, native viewer, loopback web server), :mod:`.node` (the live
service), :mod:`.replay` (``shipsim replay``: a recording re-drawn).
"""
