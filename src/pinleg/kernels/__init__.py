"""pinleg's compiled kernels (numba ``@njit(cache=True)``, compiled on first use and cached on disk), one module per
concept: :mod:`.planar` (FK, Jacobian and tip angle of a planar chain, the base of the others), :mod:`.lmdls` (the
LMDLS iteration: one target, a trajectory, a batch), :mod:`.analytical` (the closed form and its comfort search),
and the paper methods' kernels (:mod:`.ccd`, :mod:`.mppi`, :mod:`.barrier`, :mod:`.nsga2`).

Each kernel is an ordinary function on float64 arrays, tested equal to Pinocchio or to the method's reference
path; a chain's constants are read once from the Leg (e.g. :func:`planar_chain`, :attr:`pinleg.Leg.planar_chain`)
or from a solver (``LMDLSSolver.kernel_settings``, ``AnalyticalSolver.kernel_constants``)."""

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
