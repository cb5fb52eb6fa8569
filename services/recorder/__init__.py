"""The recorder: every message of a run, as sent, into an MCAP file.

:mod:`.node` (the service; the file format is :mod:`shipsim.common.mcapfile`), :mod:`.report`.
"""
