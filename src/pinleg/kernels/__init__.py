"""pinleg's compiled kernels (numba ``@njit(cache=True)``): planar kinematics (:mod:`pinleg.kernels.planar`).

Each kernel is an ordinary function on float64 arrays, tested equal to Pinocchio or to the method's reference
path; a chain's constants are read once from the Leg (e.g. :func:`planar_chain`)."""

from .planar import (
    PlanarChain,
    fk_jacobian_into,
    planar_chain,
    planar_fk,
    planar_fk_batch,
    planar_fk_jacobian,
    planar_fk_jacobian_batch,
)

__all__ = ["PlanarChain", "fk_jacobian_into", "planar_chain", "planar_fk", "planar_fk_batch", "planar_fk_jacobian",
           "planar_fk_jacobian_batch"]
