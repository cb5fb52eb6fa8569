"""The recorder: every message of a run, as sent, into an MCAP file.

:mod:`.mcapfile` (pure: writing and reading the file), :mod:`.node` (the service).
"""
