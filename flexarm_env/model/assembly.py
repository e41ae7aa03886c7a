"""Assembly of bodies and joints into the arrays of the multibody kernel.

The generalized coordinates follow the paper's ordering,
``q = [q_r^1 ... q_r^N, q_f^1 ... q_f^N]``: the reference coordinates ``(R_x, R_y, theta)``
of every body first, then the modal coordinates of every flexible body.

Welds are eliminated where the physics allows it (``merge_welds=True``): a rigid body
welded at its centre of mass to a beam axis point becomes a lumped mass and rotary
inertia of the beam. Substituting the weld's constraint equations into the rigid body's
kinetic energy gives exactly those lumped terms, kept, like the beam's own energy, to
second order in the deformation. For the linear-elastic model (no foreshortening) that is
the whole energy, and merged and constrained assemblies are one model (the tests show
their difference closing at second order in the step). With geometric stiffening the
constrained payload also keeps its kinetic-energy terms of third and fourth order in the
deformation, which the consistently truncated model drops: about 2e-5 rad of joint angle
on the paper's 90-degree slew. Other welds stay as constraint rows.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from .bodies import BodyInvariants, FlexibleBeam, Lumped, PointData, RigidBody
from .joints import GROUND, Revolute, Weld
from .system import MultibodySystem

__all__ = ["Assembly", "KernelModel"]

REVOLUTE, WELD = 0, 1


class KernelModel(NamedTuple):
    """Arrays the compiled kernel reads; padded to ``nm`` modes per body."""

    n: int  # number of coordinates
    m: int  # number of constraint rows
    body_f: np.ndarray  # (nb,) first modal coordinate of each body
    body_nm: np.ndarray  # (nb,) number of modes of each body
    mass: np.ndarray  # (nb,)
    c0: np.ndarray  # (nb, 2)
    J0: np.ndarray  # (nb,)
    phibar: np.ndarray  # (nb, nm)
    s: np.ndarray  # (nb, nm)
    Hbar: np.ndarray  # (nb, nm, nm)
    M_ff: np.ndarray  # (nb, nm, nm)
    MG: np.ndarray  # (nb, nm, nm) M_tt - G
    K: np.ndarray  # (nb, nm, nm)
    C: np.ndarray  # (nb, nm, nm)
    jt_type: np.ndarray  # (nj,) REVOLUTE or WELD
    jt_body: np.ndarray  # (nj, 2) parent, child body index (-1: ground)
    jt_row: np.ndarray  # (nj,) first constraint row
    jt_u0: np.ndarray  # (nj, 2, 2)
    jt_S: np.ndarray  # (nj, 2, nm)
    jt_H: np.ndarray  # (nj, 2, nm, nm)
    jt_psi: np.ndarray  # (nj, 2, nm)
    jt_offset: np.ndarray  # (nj,) constant added to the raw relative angle (merged frames)
    jt_angle0: np.ndarray  # (nj,) weld angle
    dr_joint: np.ndarray  # (nd,) driven joint
    dr_row: np.ndarray  # (nd,) its constraint row
    act_joint: np.ndarray  # (na,) joint of each input torque


@dataclasses.dataclass(frozen=True)
class _Placement:
    """Where a body's frame sits: in its own frame, or merged into a beam at axis point x.

    ``angle`` is the constant angle of the body's frame relative to the cross-section it
    is welded to.
    """

    host: str
    x: float | None = None
    angle: float = 0.0


class Assembly:
    """Bodies and joints of a planar multibody system.

    Parameters
    ----------
    bodies : sequence of RigidBody or FlexibleBeam
    joints : sequence of Revolute or Weld
    drivers : names of revolute joints whose angle is prescribed, theta_rel = theta_d(t)
    """

    def __init__(self, bodies: Sequence, joints: Sequence, drivers: Sequence[str] = ()):
        self.bodies = {}
        for body in bodies:
            if not isinstance(body, (RigidBody, FlexibleBeam)):
                raise ValueError(f"bodies must be RigidBody or FlexibleBeam, got {body!r}")
            if body.name in self.bodies or body.name == GROUND:
                raise ValueError(f"body name {body.name!r} is used twice or reserved")
            self.bodies[body.name] = body
        self.joints = list(joints)
        names = set()
        for joint in self.joints:
            if not isinstance(joint, (Revolute, Weld)):
                raise ValueError(f"joints must be Revolute or Weld, got {joint!r}")
            if joint.name in names:
                raise ValueError(f"joint name {joint.name!r} is used twice")
            names.add(joint.name)
            for side in (joint.parent, joint.child):
                if side != GROUND and side not in self.bodies:
                    raise ValueError(f"joint {joint.name!r} refers to unknown body {side!r}")
        by_name = {j.name: j for j in self.joints}
        for d in drivers:
            if not isinstance(by_name.get(d), Revolute):
                raise ValueError(f"driver {d!r} is not the name of a revolute joint")
        self.drivers = tuple(drivers)

    def _merge(self, merge_welds: bool):
        """Eliminate the welds that are exactly a lumped attachment; return what is left."""
        placement = {name: _Placement(name) for name in self.bodies}
        attachments = {name: [] for name, b in self.bodies.items() if isinstance(b, FlexibleBeam)}
        kept = []
        for weld in self.joints:
            if isinstance(weld, Weld) and merge_welds and self._absorb(weld, placement, attachments):
                continue
            kept.append(weld)
        return placement, attachments, kept

    def _absorb(self, weld: Weld, placement, attachments) -> bool:
        for donor, _donor_point, keeper, k_point, sign in (
            (weld.child, weld.child_point, weld.parent, weld.parent_point, 1.0),
            (weld.parent, weld.parent_point, weld.child, weld.child_point, -1.0),
        ):
            if GROUND in (donor, keeper) or not isinstance(self.bodies[donor], RigidBody):
                continue
            if placement[donor].host != donor:  # already merged elsewhere
                continue
            # Every joint point of the donor must be its centre of mass.
            used = [j.parent_point for j in self.joints if j.parent == donor]
            used += [j.child_point for j in self.joints if j.child == donor]
            if any(p != (0.0, 0.0) for p in used):
                continue
            k_place = placement[keeper]
            if isinstance(self.bodies[k_place.host], FlexibleBeam):
                if k_place.host == keeper:
                    x, y = k_point
                    angle = 0.0
                else:
                    if k_point != (0.0, 0.0):
                        continue
                    x, y, angle = k_place.x, 0.0, k_place.angle
                beam = self.bodies[k_place.host]
                if y != 0.0 or not 0.0 <= x <= beam.length:
                    continue
                body = self.bodies[donor]
                attachments[k_place.host].append(Lumped(x, body.mass, body.inertia))
                placement[donor] = _Placement(k_place.host, x, angle + sign * weld.angle)
                return True
        return False

    # -- build ------------------------------------------------------------------------
    def build(self, geometric_stiffening: bool = True, merge_welds: bool = True) -> MultibodySystem:
        """Assemble the kernel arrays (done once; the time-step loop reads only arrays)."""
        placement, attachments, joints = self._merge(merge_welds)
        names = [n for n in self.bodies if placement[n].host == n]
        invariants = self._invariants(names, attachments, geometric_stiffening)
        layout = _layout(invariants)
        joint_arrays, row = self._joint_arrays(joints, names, placement, layout.nm, geometric_stiffening)
        driver_arrays, m, actuated = self._driver_arrays(joints, row, layout.n)
        model = KernelModel(
            n=layout.n,
            m=m,
            body_f=layout.body_f,
            body_nm=layout.nm_each,
            **_body_arrays(invariants, layout.nm),
            **joint_arrays,
            **driver_arrays,
        )
        return MultibodySystem(
            model=model,
            body_names=names,
            invariants=invariants,
            beams={b: self.bodies[b] for b in names if isinstance(self.bodies[b], FlexibleBeam)},
            attachments={b: list(attachments[b]) for b in names if b in attachments},
            joint_names=[j.name for j in joints],
            input_names=actuated,
            driver_names=list(self.drivers),
            coordinate_names=_coordinate_names(names, layout.nm_each),
            geometric_stiffening=geometric_stiffening,
        )

    def _invariants(self, names, attachments, geometric_stiffening: bool) -> list[BodyInvariants]:
        """Inertia and stiffness invariants of each body of the model (merged ones are lumped into their beam)."""
        invariants = []
        for n in names:
            body = self.bodies[n]
            if isinstance(body, FlexibleBeam):
                invariants.append(BodyInvariants.beam(body, attachments[n], geometric_stiffening))
            else:
                invariants.append(BodyInvariants.rigid(body.mass, (0.0, 0.0), body.inertia))
        return invariants

    def _point_data(
        self, body: str, point, placement, index, geometric_stiffening: bool
    ) -> tuple[int, PointData, float]:
        """Host body index, point kinematics and frame angle offset of a joint side."""
        if body == GROUND:
            return -1, PointData.rigid(point), 0.0
        place = placement[body]
        host = self.bodies[place.host]
        if place.host != body:  # merged into a beam at its centre of mass
            return index[place.host], PointData.on_beam(host, place.x, geometric_stiffening), place.angle
        if isinstance(host, FlexibleBeam):
            if point[1] != 0.0:
                raise ValueError(
                    f"point {point!r} of beam {body!r} is off its axis; beam joint points lie on the axis"
                )
            return index[body], PointData.on_beam(host, point[0], geometric_stiffening), 0.0
        return index[body], PointData.rigid(point), 0.0

    def _joint_arrays(self, joints, names, placement, nm: int, geometric_stiffening: bool) -> tuple[dict, int]:
        """The ``jt_*`` arrays of :class:`KernelModel` and the number of joint constraint rows.

        A revolute joint has two position rows, a weld a third (angle) row.
        """
        index = {n: i for i, n in enumerate(names)}
        nj = len(joints)
        jt_type = np.zeros(nj, dtype=np.int64)
        jt_body = np.zeros((nj, 2), dtype=np.int64)
        jt_row = np.zeros(nj, dtype=np.int64)
        jt_u0 = np.zeros((nj, 2, 2))
        jt_S = np.zeros((nj, 2, nm))
        jt_H = np.zeros((nj, 2, nm, nm))
        jt_psi = np.zeros((nj, 2, nm))
        jt_offset = np.zeros(nj)
        jt_angle0 = np.zeros(nj)
        row = 0
        for k, joint in enumerate(joints):
            jt_type[k] = WELD if isinstance(joint, Weld) else REVOLUTE
            jt_row[k] = row
            row += 3 if isinstance(joint, Weld) else 2
            alpha = [0.0, 0.0]
            for side, (body, point) in enumerate(
                ((joint.parent, joint.parent_point), (joint.child, joint.child_point))
            ):
                b, pd, alpha[side] = self._point_data(body, point, placement, index, geometric_stiffening)
                jt_body[k, side] = b
                jt_u0[k, side] = pd.u0
                jt_S[k, side] = _pad1(pd.S, nm)
                jt_H[k, side] = _pad2(pd.H, nm) if pd.H.size else 0.0
                jt_psi[k, side] = _pad1(pd.psi, nm)
            jt_offset[k] = alpha[1] - alpha[0]
            if isinstance(joint, Weld):
                jt_angle0[k] = joint.angle
            if jt_body[k, 0] == jt_body[k, 1]:
                raise ValueError(f"joint {joint.name!r} connects body {names[jt_body[k, 0]]!r} to itself")
        arrays = dict(
            jt_type=jt_type, jt_body=jt_body, jt_row=jt_row, jt_u0=jt_u0, jt_S=jt_S, jt_H=jt_H, jt_psi=jt_psi,
            jt_offset=jt_offset, jt_angle0=jt_angle0,
        )
        return arrays, row

    def _driver_arrays(self, joints, row: int, n: int) -> tuple[dict, int, list[str]]:
        """Driving constraint rows (after the joints' ``row`` rows) and the actuated joints.

        Returns the ``dr_*`` and ``act_joint`` arrays of :class:`KernelModel`, the number of
        constraint rows m and the names of the inputs (actuated joints that are not driven).
        """
        joint_index = {j.name: k for k, j in enumerate(joints)}
        dr_joint = np.array([joint_index[d] for d in self.drivers], dtype=np.int64)
        dr_row = np.arange(row, row + len(self.drivers), dtype=np.int64)
        m = row + len(self.drivers)
        actuated = [j.name for j in joints if isinstance(j, Revolute) and j.actuated and j.name not in self.drivers]
        act_joint = np.array([joint_index[a] for a in actuated], dtype=np.int64)
        if m > n:
            raise ValueError(f"the system has {m} constraint equations for {n} coordinates")
        return dict(dr_joint=dr_joint, dr_row=dr_row, act_joint=act_joint), m, actuated


class _Layout(NamedTuple):
    """Where each body's coordinates sit in q (the paper's ordering, module docstring)."""

    nm_each: np.ndarray  # (nb,) number of modes of each body
    nm: int  # modes per body in the padded kernel arrays (at least 1)
    body_f: np.ndarray  # (nb,) first modal coordinate of each body
    n: int  # number of coordinates


def _layout(invariants) -> _Layout:
    """Coordinate layout: 3 reference coordinates per body, then each body's modes."""
    nb = len(invariants)
    nm_each = np.array([inv.n_modes for inv in invariants], dtype=np.int64)
    nm = max(1, int(nm_each.max()) if nb else 1)
    body_f = 3 * nb + np.concatenate([[0], np.cumsum(nm_each)[:-1]]).astype(np.int64)
    n = 3 * nb + int(nm_each.sum())
    return _Layout(nm_each, nm, body_f, n)


def _pad1(v, nm: int) -> np.ndarray:
    """A vector zero-padded to ``nm`` entries."""
    out = np.zeros(nm)
    out[: len(v)] = v
    return out


def _pad2(a, nm: int) -> np.ndarray:
    """A matrix zero-padded to ``nm`` x ``nm``."""
    out = np.zeros((nm, nm))
    out[: a.shape[0], : a.shape[1]] = a
    return out


def _body_arrays(invariants, nm: int) -> dict:
    """The per-body arrays of :class:`KernelModel` (``mass`` ... ``C``), padded to ``nm`` modes."""
    nb = len(invariants)
    return dict(
        mass=np.array([inv.mass for inv in invariants]),
        c0=np.array([inv.c0 for inv in invariants]).reshape(nb, 2),
        J0=np.array([inv.J0 for inv in invariants]),
        phibar=np.array([_pad1(inv.phibar, nm) for inv in invariants]).reshape(nb, nm),
        s=np.array([_pad1(inv.s, nm) for inv in invariants]).reshape(nb, nm),
        Hbar=np.array([_pad2(inv.Hbar, nm) for inv in invariants]).reshape(nb, nm, nm),
        M_ff=np.array([_pad2(inv.M_ff, nm) for inv in invariants]).reshape(nb, nm, nm),
        MG=np.array([_pad2(inv.M_tt - inv.G, nm) for inv in invariants]).reshape(nb, nm, nm),
        K=np.array([_pad2(inv.K, nm) for inv in invariants]).reshape(nb, nm, nm),
        C=np.array([_pad2(inv.C, nm) for inv in invariants]).reshape(nb, nm, nm),
    )


def _coordinate_names(names, nm_each) -> list[str]:
    """``body.R_x``, ``body.R_y``, ``body.theta`` of every body, then ``body.q1`` ... of its modes."""
    coordinate_names = [f"{b}.{c}" for b in names for c in ("R_x", "R_y", "theta")]
    coordinate_names += [f"{b}.q{i + 1}" for b, k in zip(names, nm_each) for i in range(k)]
    return coordinate_names
