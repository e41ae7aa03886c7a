"""The physics of flexible multibody arms; knows nothing of Gymnasium or torch."""

from .arm import BEAM, JOINT, one_link_arm, one_link_assembly
from .arms import THREE_LINK, TwoLinkParameters
from .assembly import Assembly
from .beam import BeamModes, clamped_mass_modes
from .bodies import FlexibleBeam, RigidBody
from .chain import ChainParameters, chain_arm, chain_assembly, link_mode_bases
from .joints import GROUND, Revolute, Weld
from .parameters import MAX_MODES, ArmParameters
from .system import MultibodySystem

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
    "ChainParameters",
    "chain_arm",
    "chain_assembly",
    "link_mode_bases",
    "TwoLinkParameters",
    "THREE_LINK",
]
