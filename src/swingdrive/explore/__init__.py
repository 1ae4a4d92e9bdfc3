"""Design exploration: from a requirement to valid drives and their trade-offs.

- :mod:`~swingdrive.explore.requirement`: the requirement file (``[requirement]``, ``[bounds]``, ...).
- :mod:`~swingdrive.explore.rules`: every design rule as a signed margin.
- :mod:`~swingdrive.explore.objectives`: the objective registry and the evaluation of one candidate.
- :mod:`~swingdrive.explore.search`: NSGA-II search (pymoo) for the Pareto front.
- :mod:`~swingdrive.explore.sweep`: one- and two-parameter sweeps of a design.
"""
