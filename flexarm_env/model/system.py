"""An assembled multibody system: the paper's symbols as methods, read-outs by name.

Build one with :meth:`flexarm_env.model.assembly.Assembly.build`. Everything here calls the
compiled kernel (:mod:`flexarm_env.model.kernel`); the integrators call it directly.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg

from . import kernel

__all__ = ["MultibodySystem", "Evaluation"]


@dataclasses.dataclass
class Evaluation:
    """Outputs of one kernel evaluation (see :func:`flexarm_env.model.kernel.evaluate`)."""

    M: np.ndarray
    f: np.ndarray
    dMa_dq: np.ndarray
    df_dq: np.ndarray
    df_dqd: np.ndarray
    phi: np.ndarray
    phi_q: np.ndarray
    gamma: np.ndarray


class MultibodySystem:
    """Generalized coordinates ``q = [q_r^1..q_r^N, q_f^1..q_f^N]`` and the DAE terms.

    Attributes: ``n_coordinates``, ``n_constraints``, ``n_inputs`` (actuated joints, in
    ``input_names`` order), ``coordinate_names``, ``body_names``, ``joint_names``.
    """

    def __init__(
        self,
        model,
        body_names,
        invariants,
        beams,
        attachments,
        joint_names,
        input_names,
        driver_names,
        coordinate_names,
        geometric_stiffening,
    ):
        self.model = model
        self.body_names = list(body_names)
        self.invariants = list(invariants)
        self.beams = dict(beams)
        self.attachments = dict(attachments)  # beam name -> [Lumped] merged into it
        self.joint_names = list(joint_names)
        self.input_names = list(input_names)
        self.driver_names = list(driver_names)
        self.coordinate_names = list(coordinate_names)
        self.geometric_stiffening = bool(geometric_stiffening)
        self._work = np.zeros(kernel.work_size(model))

    # -- sizes and names ------------------------------------------------------------
    @property
    def n_coordinates(self) -> int:
        return self.model.n

    @property
    def n_constraints(self) -> int:
        return self.model.m

    @property
    def n_inputs(self) -> int:
        return len(self.input_names)

    @property
    def n_drivers(self) -> int:
        return len(self.driver_names)

    def coordinate_index(self, name: str) -> int:
        try:
            return self.coordinate_names.index(name)
        except ValueError:
            raise KeyError(f"no coordinate {name!r}; coordinates are {self.coordinate_names}") from None

    def body_index(self, name: str) -> int:
        try:
            return self.body_names.index(name)
        except ValueError:
            raise KeyError(f"no body {name!r} in the assembled system; bodies are {self.body_names}") from None

    def joint_index(self, name: str) -> int:
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise KeyError(f"no joint {name!r}; joints are {self.joint_names}") from None

    def joint_bodies(self, name: str) -> tuple[str, str]:
        """(parent, child) body names of a joint; ``"ground"`` for the ground."""
        from .joints import GROUND

        pair = self.model.jt_body[self.joint_index(name)]
        return tuple(GROUND if b < 0 else self.body_names[int(b)] for b in pair)

    def rotation_index(self, body: str) -> int:
        """Index of the body's rotation angle theta in q (its reference frame's angle) [rad]."""
        return self.coordinate_index(f"{self.body_names[self.body_index(body)]}.theta")

    def modal_indices(self) -> np.ndarray:
        """Indices of every modal (flexible) coordinate in q, body by body."""
        return np.concatenate(
            [np.arange(self.modal_slice(b).start, self.modal_slice(b).stop) for b in self.body_names] or [[]]
        ).astype(int)

    def modal_slice(self, body: str) -> slice:
        b = self.body_index(body)
        start = int(self.model.body_f[b])
        return slice(start, start + int(self.model.body_nm[b]))

    # -- the DAE terms (eqs. 1-4) --------------------------------------------------
    def evaluate(self, q, qd=None, qdd=None, lam=None, u=None, drive=None, tangents=True) -> Evaluation:
        n, m = self.n_coordinates, self.n_constraints
        q = np.asarray(q, dtype=float)
        qd = np.zeros(n) if qd is None else np.asarray(qd, dtype=float)
        qdd = np.zeros(n) if qdd is None else np.asarray(qdd, dtype=float)
        lam = np.zeros(m) if lam is None else np.asarray(lam, dtype=float)
        u = np.zeros(self.n_inputs) if u is None else np.asarray(u, dtype=float).reshape(self.n_inputs)
        drive = np.zeros((self.n_drivers, 3)) if drive is None else np.asarray(drive, dtype=float).reshape(-1, 3)
        out = Evaluation(
            np.zeros((n, n)), np.zeros(n), np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n)),
            np.zeros(m), np.zeros((m, n)), np.zeros(m),
        )
        kernel.evaluate(
            self.model, q, qd, qdd, lam, u, drive, tangents,
            out.M, out.f, out.dMa_dq, out.df_dq, out.df_dqd, out.phi, out.phi_q, out.gamma, self._work,
        )
        return out

    def mass_matrix(self, q) -> np.ndarray:
        """M(q), symmetric positive (semi)definite, eq. 1."""
        return self.evaluate(q, tangents=False).M

    def _modal_blocks(self, per_body) -> np.ndarray:
        n = self.n_coordinates
        out = np.zeros((n, n))
        for b in range(len(self.body_names)):
            k = int(self.model.body_nm[b])
            sl = slice(int(self.model.body_f[b]), int(self.model.body_f[b]) + k)
            out[sl, sl] = per_body[b, :k, :k]
        return out

    def stiffness_matrix(self) -> np.ndarray:
        """K (zero on the reference coordinates), eq. 1."""
        return self._modal_blocks(self.model.K)

    def damping_matrix(self) -> np.ndarray:
        """Modal viscous damping C (zero on the reference coordinates)."""
        return self._modal_blocks(self.model.C)

    def quadratic_velocity_vector(self, q, qd) -> np.ndarray:
        """Q_v(q, qd) = -dM/dt qd + 1/2 d/dq (qd^T M qd)^T, eq. 4."""
        e = self.evaluate(q, qd, tangents=False)
        return self.stiffness_matrix() @ np.asarray(q) + self.damping_matrix() @ np.asarray(qd) - e.f

    def generalized_force(self, u) -> np.ndarray:
        """F from the joint torques ``u`` (state independent)."""
        F = np.zeros(self.n_coordinates)
        kernel.input_force(self.model, np.asarray(u, dtype=float).reshape(self.n_inputs), 1.0, F)
        return F

    def constraints(self, q, drive=None) -> np.ndarray:
        """phi(q, t), eq. 2; ``drive`` gives theta_d(t) of each driving constraint."""
        return self.evaluate(q, drive=drive, tangents=False).phi

    def constraint_jacobian(self, q) -> np.ndarray:
        """phi_q(q)."""
        return self.evaluate(q, tangents=False).phi_q

    def consistent_accelerations(self, q, qd, u=None, drive=None) -> tuple[np.ndarray, np.ndarray]:
        """Accelerations and multipliers from M qdd + phi_q^T lambda = F + Q_v - K q - C qd,
        phi_q qdd = gamma."""
        e = self.evaluate(q, qd, u=u, drive=drive, tangents=False)
        n, m = self.n_coordinates, self.n_constraints
        A = np.zeros((n + m, n + m))
        A[:n, :n] = e.M
        A[:n, n:] = e.phi_q.T
        A[n:, :n] = e.phi_q
        sol = np.linalg.solve(A, np.concatenate([-e.f, e.gamma]))
        return sol[:n], sol[n:]

    # -- consistent configurations -----------------------------------------------
    def independent_coordinates(self, q) -> list[int]:
        """Coordinates left independent by a pivoted QR of phi_q(q) (coordinate partitioning)."""
        m = self.n_constraints
        if m == 0:
            return list(range(self.n_coordinates))
        _, _, piv = scipy.linalg.qr(self.constraint_jacobian(q), pivoting=True)
        dependent = set(piv[:m].tolist())
        return [i for i in range(self.n_coordinates) if i not in dependent]

    def coordinate_indices(self, independent, q) -> list[int]:
        """The indices of ``independent`` (names or indices; None: :meth:`independent_coordinates` at ``q``)."""
        if independent is None:
            return self.independent_coordinates(q)
        return [self.coordinate_index(c) if isinstance(c, str) else int(c) for c in independent]

    def assemble(self, q, qd, independent=None, drive=None, tol: float = 1e-13, max_iterations: int = 50):
        """Consistent (q, qd): solve phi(q, t) = 0 and phi_q qd = -phi_t for the dependent
        coordinates, keeping the ``independent`` ones (names or indices) as given.

        Raises ValueError when the constraints cannot be met from this guess.
        """
        q = np.array(q, dtype=float)
        qd = np.array(qd, dtype=float)
        if self.n_constraints == 0:
            return q, qd
        idx = self.coordinate_indices(independent, q)
        dep = [i for i in range(self.n_coordinates) if i not in idx]
        drive = np.zeros((self.n_drivers, 3)) if drive is None else np.asarray(drive, dtype=float).reshape(-1, 3)
        residual = np.inf
        for _ in range(max_iterations):
            e = self.evaluate(q, drive=drive, tangents=False)
            residual = np.abs(e.phi).max()
            if residual <= tol * max(1.0, np.abs(q).max()):
                break
            q[dep] -= np.linalg.lstsq(e.phi_q[:, dep], e.phi, rcond=None)[0]
        else:
            raise ValueError(
                f"cannot satisfy the constraints from this configuration (|phi| = {residual:.3g} after "
                f"{max_iterations} Newton iterations); independent coordinates: "
                f"{[self.coordinate_names[i] for i in idx]}"
            )
        e = self.evaluate(q, drive=drive, tangents=False)
        phi_t = np.zeros(self.n_constraints)
        phi_t[self.model.dr_row] = -drive[:, 1]
        rhs = -phi_t - e.phi_q[:, idx] @ qd[idx]
        qd[dep] = np.linalg.lstsq(e.phi_q[:, dep], rhs, rcond=None)[0]
        if np.abs(e.phi_q @ qd + phi_t).max() > 1e-9 * max(1.0, np.abs(qd).max()):
            raise ValueError("the velocity constraints have no solution for these independent velocities")
        return q, qd

    # -- read-outs ------------------------------------------------------------------
    def point_data(self, body: str, x: float):
        """Kinematics of the beam axis point x of ``body`` (see :class:`PointData`)."""
        from .bodies import PointData

        beam = self.beams.get(body)
        if beam is None:
            raise KeyError(f"body {body!r} is not a flexible beam of this system")
        return PointData.on_beam(beam, float(x), self.geometric_stiffening)

    def point_position(self, body: str, point, q) -> np.ndarray:
        b = self.body_index(body)
        from .bodies import PointData

        if body in self.beams:
            pd = self.point_data(body, point if np.isscalar(point) else point[0])
        else:
            pd = PointData.rigid(point)
        k = int(self.model.body_nm[b])
        S = np.zeros(max(k, 1))
        H = np.zeros((max(k, 1),) * 2)
        S[:k] = pd.S
        H[:k, :k] = pd.H if pd.H.size else 0.0
        q = np.asarray(q, dtype=float)
        return np.array(kernel.point_position(b, pd.u0, S, H, q, self.model.body_f, self.model.body_nm))

    def joint_angle(self, name: str, q, qd) -> tuple[float, float]:
        return kernel.joint_angle(self.model, self.joint_index(name), np.asarray(q, float), np.asarray(qd, float))

    def momentum_and_energy(self, q, qd) -> tuple[float, float, float]:
        """(angular momentum about the origin [kg m^2/s], kinetic [J], strain energy [J])."""
        M = self.mass_matrix(q)
        return kernel.momentum_and_energy(self.model, M, np.asarray(q, float), np.asarray(qd, float))
