"""The applications: the ``pinleg`` command line (``cli``, ``solve_command``) and the paper's comparison end to end
(``reproduce``, ``reproduce_docs``)."""
