"""Coordinates, bodies and joints by name: what upper layers use instead of index arithmetic."""

from flexarm_env.model import ArmParameters, chain_arm

from .systems import two_link_flexible


def test_rotation_and_modal_indices_follow_the_coordinate_names():
    for system in (chain_arm(ArmParameters(n_modes=3)), two_link_flexible()):
        names = system.coordinate_names
        for body in system.body_names:
            assert names[system.rotation_index(body)] == f"{body}.theta"
        modal = list(system.modal_indices())
        assert [names[i] for i in modal] == [c for c in names if c.split(".")[-1].startswith("q")]
        rigid = [i for i in range(system.n_coordinates) if i not in modal]
        assert all(names[i].split(".")[-1] in ("R_x", "R_y", "theta") for i in rigid)


def test_joint_bodies_name_parent_and_child():
    arm = chain_arm(ArmParameters())
    assert arm.joint_bodies(arm.joint_names[0]) == ("ground", "link1")
    two = two_link_flexible()
    pairs = [two.joint_bodies(j) for j in two.joint_names]
    assert pairs[0][0] == "ground" and all(child in two.body_names for _, child in pairs)
