"""A small zoo of assembled systems for property tests."""

from flexarm_env.model import GROUND, ArmParameters, Assembly, FlexibleBeam, Revolute, RigidBody, Weld, chain_arm


def two_link_flexible(geometric_stiffening=True, merge_welds=True):
    """Hub - beam - elbow motor - (revolute) - beam - payload, plus an offset rigid tool."""
    bodies = [
        RigidBody("hub", 0.0, 0.5),
        FlexibleBeam("beam1", 0.8, 0.3, 80.0, n_modes=2, mode_tip_mass=0.4, mode_tip_inertia=0.002),
        RigidBody("elbow", 0.4, 0.002),
        FlexibleBeam("beam2", 0.6, 0.15, 30.0, n_modes=3, mode_tip_mass=0.1, mode_tip_inertia=0.001),
        RigidBody("payload", 0.1, 0.001),
        RigidBody("tool", 0.05, 2e-4),
    ]
    joints = [
        Revolute("shoulder", GROUND, "hub"),
        Weld("clamp1", "hub", "beam1", (0.0, 0.0), 0.0),
        Weld("elbow_mount", "beam1", "elbow", 0.8, (0.0, 0.0)),
        Revolute("elbow", "elbow", "beam2", (0.0, 0.0), 0.0),
        Weld("tip", "beam2", "payload", 0.6, (0.0, 0.0)),
        Revolute("wrist", "payload", "tool", (0.0, 0.0), (-0.05, 0.02), actuated=False),
    ]
    return Assembly(bodies, joints).build(geometric_stiffening, merge_welds)


def zoo():
    return {
        "one_link": chain_arm(ArmParameters()),
        "one_link_linear": chain_arm(ArmParameters(geometric_stiffening=False)),
        "one_link_unmerged": chain_arm(ArmParameters(), merge_welds=False),
        "one_link_4modes_damped": chain_arm(ArmParameters(n_modes=4, damping_ratio=0.02)),
        "two_link": two_link_flexible(),
        "two_link_unmerged": two_link_flexible(merge_welds=False),
    }
