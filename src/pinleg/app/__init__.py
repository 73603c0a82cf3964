"""The applications: the ``pinleg`` command line (``cli``, ``solve_command``) and the paper's comparison end to end
(``reproduce``, ``reproduce_docs``)."""

from .. import _interrupt as interrupts

#: The Ctrl-C guard of the front ends (``keeping_interrupts``, ``check``, ``is_interrupt``): an interrupt that
#: Python could not raise inside a C callback (numba compiling) is kept and raised at the next check.
__all__ = ["interrupts"]
