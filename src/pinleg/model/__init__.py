"""The leg model: a URDF becomes a :class:`~pinleg.model.leg.Leg` (Pinocchio model, limits, comfort zones, FK).

Modules: ``leg`` (the chain), ``urdf`` (URDF in, pinleg's comfort element), ``anthropometry`` (Winter's segment
table and Table 2's limits as a URDF), ``scaling`` (the leg scaled to a subject's markers), ``reach`` (how far a
chain reaches from its hip).
"""
