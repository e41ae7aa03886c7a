"""The physics of flexible multibody arms; knows nothing of Gymnasium or torch."""

from .arm import BEAM, JOINT, one_link_arm, one_link_assembly
from .assembly import Assembly
from .beam import BeamModes, clamped_mass_modes
from .bodies import FlexibleBeam, RigidBody
from .joints import GROUND, Revolute, Weld
from .parameters import MAX_MODES, ArmParameters
from .system import MultibodySystem
from .two_link import TwoLinkParameters, link_mode_bases, two_link_arm, two_link_assembly

__all__ = [
    "ArmParameters",
    "MAX_MODES",
    "Assembly",
    "RigidBody",
    "FlexibleBeam",
    "Revolute",
    "Weld",
    "GROUND",
    "MultibodySystem",
    "BeamModes",
    "clamped_mass_modes",
    "one_link_arm",
    "one_link_assembly",
    "JOINT",
    "BEAM",
    "TwoLinkParameters",
    "link_mode_bases",
    "two_link_arm",
    "two_link_assembly",
]
