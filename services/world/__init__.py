"""The world: scenarios, obstacle geometry, and the ground-truth judge of clearance and contact.

Core (pure): :mod:`.scenario` (scenario files, validated, to messages), :mod:`.judge` (hull
footprints against obstacles and other vessels), :mod:`.paths` (shortest collision-free
paths), :mod:`.generate` (random scenarios). Edges: :mod:`.node` (the world service) and
:mod:`.scenario_cli` (``shipsim scenario``). Built-in scenarios are in ``scenarios/``.
"""
