"""The paper's one-link flexible arm as an assembly of a hub, a beam and a payload."""

from __future__ import annotations

from .assembly import Assembly
from .bodies import FlexibleBeam, RigidBody
from .joints import GROUND, Revolute, Weld
from .parameters import ArmParameters
from .system import MultibodySystem

__all__ = ["one_link_assembly", "one_link_arm", "JOINT", "BEAM"]

#: Names of the arm's actuated joint and of its flexible body.
JOINT, BEAM = "joint", "beam"


def one_link_assembly(
    params: ArmParameters = ArmParameters(), drive_joint: bool = False, basis: ArmParameters | None = None
) -> Assembly:
    """Hub pinned to the ground, beam clamped to the hub, payload fixed to the beam tip.

    The beam's assumed modes are its clamped-mass modes, whose tip body is the payload of
    ``basis`` (default: ``params``). Keeping one basis while the payload varies (domain
    randomisation, payload sweeps) keeps the modal coordinates comparable between
    payloads; any admissible basis converges to the same physics as modes are added.
    With ``drive_joint`` the joint angle is prescribed (a driving constraint) instead of
    actuated.
    """
    basis = params if basis is None else basis
    hub = RigidBody("hub", mass=0.0, inertia=params.hub_inertia)
    beam = FlexibleBeam(
        BEAM,
        length=params.length,
        mass=params.beam_mass,
        flexural_rigidity=params.flexural_rigidity,
        n_modes=params.n_modes,
        damping_ratio=params.damping_ratio,
        mode_tip_mass=basis.payload_mass,
        mode_tip_inertia=basis.payload_inertia,
    )
    payload = RigidBody("payload", mass=params.payload_mass, inertia=params.payload_inertia)
    joints = [
        Revolute(JOINT, GROUND, "hub"),
        Weld("clamp", "hub", BEAM, (0.0, 0.0), 0.0),
        Weld("tip", BEAM, "payload", params.length, (0.0, 0.0)),
    ]
    return Assembly([hub, beam, payload], joints, drivers=(JOINT,) if drive_joint else ())


def one_link_arm(
    params: ArmParameters = ArmParameters(),
    merge_welds: bool = True,
    drive_joint: bool = False,
    basis: ArmParameters | None = None,
) -> MultibodySystem:
    """The assembled one-link arm; with ``merge_welds`` (default) one body, 5 coordinates."""
    return one_link_assembly(params, drive_joint, basis).build(params.geometric_stiffening, merge_welds)
