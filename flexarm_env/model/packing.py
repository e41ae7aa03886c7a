"""Flat-buffer form of :class:`~flexarm_env.model.assembly.KernelModel`.

Calling compiled code costs a type check per argument, and a named tuple of 27 arrays
costs about 4 us per call, more than a whole integration step. The model therefore
travels as two flat arrays (floats, integers) and is re-viewed as a ``KernelModel``
inside compiled code, where building the tuple of views is free.
"""

from __future__ import annotations

import numpy as np

from .._jit import cached_njit
from .assembly import KernelModel

__all__ = ["pack_model", "unpack_model"]

_FLOAT_FIELDS = ("mass", "c0", "J0", "phibar", "s", "Hbar", "M_ff", "MG", "K", "C",
                 "jt_u0", "jt_S", "jt_H", "jt_psi", "jt_offset", "jt_angle0")
_INT_FIELDS = ("body_f", "body_nm", "jt_type", "jt_body", "jt_row", "dr_joint", "dr_row", "act_joint")


def pack_model(model: KernelModel) -> tuple[np.ndarray, np.ndarray]:
    """(floats, ints); ints start with the header n, m, nb, nm, nj, nd, na."""
    nb, nm = model.phibar.shape
    header = [model.n, model.m, nb, nm, model.jt_type.shape[0], model.dr_joint.shape[0], model.act_joint.shape[0]]
    floats = np.concatenate([np.ascontiguousarray(getattr(model, k), dtype=float).ravel() for k in _FLOAT_FIELDS])
    ints = np.concatenate(
        [np.array(header, dtype=np.int64)]
        + [np.ascontiguousarray(getattr(model, k), dtype=np.int64).ravel() for k in _INT_FIELDS]
    )
    return floats, ints


@cached_njit(no_cpython_wrapper=True)  # compiled callers only
def unpack_model(fb, ib):
    n, m, nb, nm, nj, nd, na = ib[0], ib[1], ib[2], ib[3], ib[4], ib[5], ib[6]
    o = 0
    mass = fb[o:o + nb]
    o += nb
    c0 = fb[o:o + 2 * nb].reshape((nb, 2))
    o += 2 * nb
    J0 = fb[o:o + nb]
    o += nb
    phibar = fb[o:o + nb * nm].reshape((nb, nm))
    o += nb * nm
    s = fb[o:o + nb * nm].reshape((nb, nm))
    o += nb * nm
    Hbar = fb[o:o + nb * nm * nm].reshape((nb, nm, nm))
    o += nb * nm * nm
    M_ff = fb[o:o + nb * nm * nm].reshape((nb, nm, nm))
    o += nb * nm * nm
    MG = fb[o:o + nb * nm * nm].reshape((nb, nm, nm))
    o += nb * nm * nm
    K = fb[o:o + nb * nm * nm].reshape((nb, nm, nm))
    o += nb * nm * nm
    C = fb[o:o + nb * nm * nm].reshape((nb, nm, nm))
    o += nb * nm * nm
    jt_u0 = fb[o:o + nj * 4].reshape((nj, 2, 2))
    o += nj * 4
    jt_S = fb[o:o + nj * 2 * nm].reshape((nj, 2, nm))
    o += nj * 2 * nm
    jt_H = fb[o:o + nj * 2 * nm * nm].reshape((nj, 2, nm, nm))
    o += nj * 2 * nm * nm
    jt_psi = fb[o:o + nj * 2 * nm].reshape((nj, 2, nm))
    o += nj * 2 * nm
    jt_offset = fb[o:o + nj]
    o += nj
    jt_angle0 = fb[o:o + nj]
    p = 7
    body_f = ib[p:p + nb]
    p += nb
    body_nm = ib[p:p + nb]
    p += nb
    jt_type = ib[p:p + nj]
    p += nj
    jt_body = ib[p:p + 2 * nj].reshape((nj, 2))
    p += 2 * nj
    jt_row = ib[p:p + nj]
    p += nj
    dr_joint = ib[p:p + nd]
    p += nd
    dr_row = ib[p:p + nd]
    p += nd
    act_joint = ib[p:p + na]
    return KernelModel(n, m, body_f, body_nm, mass, c0, J0, phibar, s, Hbar, M_ff, MG, K, C,
                       jt_type, jt_body, jt_row, jt_u0, jt_S, jt_H, jt_psi, jt_offset, jt_angle0,
                       dr_joint, dr_row, act_joint)
