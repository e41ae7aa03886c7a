"""Optimal-control baselines on the arm's own model (CasADi + IPOPT; the ``optimal`` extra).

* :func:`~.time_optimal.solve_time_optimal`: minimum-time rest-to-rest slews, bang-bang
  switching times, tip-deflection bounds, the env's zero-order hold;
* :class:`~.tracking.TimeOptimalTracking`: that slew tracked by a time-varying LQR;
* :class:`~.nmpc.NonlinearMPC`: receding-horizon control on the same model.
"""

from .nmpc import NonlinearMPC
from .options import SolverOptions
from .time_optimal import InfeasibleSlewError, SolveError, TimeOptimalSlew, rigid_bound, solve_time_optimal
from .tracking import TimeOptimalTracking, tracking_weights
from .verify import verify_on_mbd

__all__ = ["SolverOptions", "TimeOptimalSlew", "InfeasibleSlewError", "SolveError", "rigid_bound",
           "solve_time_optimal", "TimeOptimalTracking", "tracking_weights", "NonlinearMPC", "verify_on_mbd"]
