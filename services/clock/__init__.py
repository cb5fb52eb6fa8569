"""The lockstep clock service (protocol in :mod:`shipsim.common.lockstep`).

``python -m shipsim.services.clock`` runs the clock; ``python -m shipsim.services.clock.echo``
runs a participant that does no work (for measuring the clock's own cost and for tests).
"""
