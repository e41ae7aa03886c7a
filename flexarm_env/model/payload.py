"""Kernel models of the one-link arm for any payload, without re-assembling.

With the mode basis fixed (the nominal payload's clamped-mass modes), every array of the
kernel model is affine in the payload's mass and rotary inertia: the payload is a lumped
attachment at the tip whose terms (mass, first moment, inertia, modal mass, coupling,
foreshortening) are each linear in one of them. Only the modal damping,
C = 2 zeta sqrt(K_ii M_ii), is not, and is recomputed. So three assembled models give
every payload by a linear combination: what a batched environment needs at every reset.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .arms import ArmParameters
from .assembly import KernelModel
from .chain import chain_arm
from .packing import pack_model

__all__ = ["PayloadFamily"]


class PayloadFamily:
    def __init__(self, params: ArmParameters = ArmParameters()):
        self.params = params
        at = lambda m, J: chain_arm(dataclasses.replace(params, payload_mass=m, payload_inertia=J), basis=params)  # noqa: E731
        self.system = at(params.payload_mass, params.payload_inertia)
        base, unit_m, unit_J = (at(m, J).model for m, J in ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)))
        self._base = base
        self._dm = {f: np.asarray(getattr(unit_m, f)) - np.asarray(getattr(base, f)) for f in KernelModel._fields
                    if isinstance(getattr(base, f), np.ndarray) and getattr(base, f).dtype.kind == "f"}
        self._dJ = {f: np.asarray(getattr(unit_J, f)) - np.asarray(getattr(base, f)) for f in self._dm}
        self._zeta = params.damping_ratio

    def model(self, payload_mass: float, payload_inertia: float) -> KernelModel:
        fields = {}
        for f in KernelModel._fields:
            v = getattr(self._base, f)
            if f in self._dm:
                v = v + payload_mass * self._dm[f] + payload_inertia * self._dJ[f]
            fields[f] = v
        M, K = fields["M_ff"], fields["K"]
        C = np.zeros_like(fields["C"])
        for b in range(C.shape[0]):
            d = np.sqrt(np.clip(np.diagonal(K[b]) * np.diagonal(M[b]), 0.0, None))
            C[b] = np.diag(2.0 * self._zeta * d)
        fields["C"] = C
        return KernelModel(**fields)

    def buffer(self, payload_mass: float, payload_inertia: float) -> np.ndarray:
        """The packed float buffer of the kernel (the integer one is the same for all)."""
        return pack_model(self.model(payload_mass, payload_inertia))[0]

    @property
    def int_buffer(self) -> np.ndarray:
        return pack_model(self._base)[1]
