"""Deployment: the Zenoh router process, the process launcher, launch files and Zenoh configs.

Nothing here imports service code: services are started as processes by their entry points
(``python -m shipsim.services.<name>``).
"""
