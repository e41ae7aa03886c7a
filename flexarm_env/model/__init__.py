"""The physics of flexible multibody arms; knows nothing of Gymnasium or torch."""

from .arms import THREE_LINK, ArmParameters, TwoLinkParameters
from .assembly import Assembly
from .beam import BeamModes, clamped_mass_modes
from .bodies import FlexibleBeam, RigidBody
from .chain import ChainParameters, chain_arm, chain_assembly, link_mode_bases
from .joints import GROUND, Revolute, Weld
from .parameters import MAX_MODES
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
    "ChainParameters",
    "chain_arm",
    "chain_assembly",
    "link_mode_bases",
    "TwoLinkParameters",
    "THREE_LINK",
]
