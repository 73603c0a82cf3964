"""pinleg's benchmark: every IK method against robotics-toolbox-python's C++ ``ik_LM`` and pink on the same
URDF and targets, run from the repository root:

    python -m benchmarks             # the full run; prints the tables
    python -m benchmarks --quick     # a short run (smaller sizes, fewer repeats)
    python -m benchmarks --docs      # the full run, its tables written into docs/benchmarks.md

Modules: :mod:`benchmarks.peers` (the peers' adapters), :mod:`benchmarks.runner` (alternated timed runs, medians,
the first call apart, child processes for memory and one-core runs), :mod:`benchmarks.child` (what those child
processes run), :mod:`benchmarks.cases` (the rows), :mod:`benchmarks.report` (Markdown), :mod:`benchmarks.registry`
(the list of cases). A new case is a function ``f(ctx: Context) -> Section`` decorated with
``@registry.case("name")`` in a module listed in :data:`benchmarks.registry.MODULES`; ``--only name`` runs it
alone.
"""
