"""Settings of the optimal-control solvers: one frozen dataclass, every field checked.

Passed as ``options=SolverOptions(...)`` or as a plain dict of the same names; an unknown
name is a ``ValueError`` that lists the known ones (so a misspelt option never passes
unnoticed to IPOPT, which would only print a warning).
"""

from __future__ import annotations

import dataclasses

from flexarm_env.validation import integer, real

__all__ = ["SolverOptions", "solver_options"]


@dataclasses.dataclass(frozen=True)
class SolverOptions:
    """Settings of :func:`~controllers.optimal.time_optimal.solve_time_optimal`.

    Attributes
    ----------
    n_intervals : int
        Intervals of the direct multiple-shooting transcription (default 120), 10 to 2000.
    max_iterations : int
        IPOPT iterations per solve (default 500).
    tolerance : float
        IPOPT's convergence tolerance (default 1e-9).
    max_time_factor : float
        Longest slew considered, in multiples of the rigid bound (default 10): a tip bound
        that needs a longer slew is reported infeasible.
    refine : bool
        Refine a bang-bang solution to its switching times (default True).
    print_level : int
        IPOPT's output, 0 (none, default) to 12.
    """

    n_intervals: int = 120
    max_iterations: int = 500
    tolerance: float = 1e-9
    max_time_factor: float = 10.0
    refine: bool = True
    print_level: int = 0

    def __post_init__(self):
        put = object.__setattr__
        put(self, "n_intervals", integer("SolverOptions.n_intervals", self.n_intervals, 10, 2000))
        put(self, "max_iterations", integer("SolverOptions.max_iterations", self.max_iterations, 1, 100_000))
        put(self, "tolerance", real("SolverOptions.tolerance", self.tolerance, 1e-14, 1e-2))
        put(self, "max_time_factor", real("SolverOptions.max_time_factor", self.max_time_factor, 1.1, 1e3))
        if not isinstance(self.refine, bool):
            raise ValueError(f"SolverOptions.refine must be True or False, got {self.refine!r}")
        put(self, "print_level", integer("SolverOptions.print_level", self.print_level, 0, 12))


def solver_options(options) -> SolverOptions:
    """``options`` (None, a :class:`SolverOptions` or a dict of its fields) as SolverOptions."""
    if options is None:
        return SolverOptions()
    if isinstance(options, SolverOptions):
        return options
    if not isinstance(options, dict):
        raise ValueError(f"solver options must be a dict or SolverOptions, got {options!r}")
    known = [f.name for f in dataclasses.fields(SolverOptions)]
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ValueError(f"unknown solver option(s) {unknown}; the options are {known}")
    return SolverOptions(**options)
