"""An independent finite-element model of a planar n-link arm at rest, for its linearised frequencies.

Planar frame elements (Hermite-cubic bending with EI; linear axial, with a stiff EA standing in
for the inextensible links of the multibody model, or every element's stretch constrained to
zero), consistent mass matrices, the rigid parts as lumped masses and rotary inertias at their
nodes. Nothing here comes from flexarm_env: the multibody model's assumed modes, its assembly
and its linearisation are what this checks.
"""

from __future__ import annotations

import types

import numpy as np
import scipy.linalg


def _frame_element(length, rho, EI, EA):
    """Local stiffness and consistent mass, dofs (u1, v1, r1, u2, v2, r2)."""
    L = length
    k = np.zeros((6, 6))
    a = EA / L
    k[np.ix_([0, 3], [0, 3])] = a * np.array([[1, -1], [-1, 1]])
    b = EI / L**3 * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L**2, -6 * L, 2 * L**2],
                              [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L**2, -6 * L, 4 * L**2]])
    bend = [1, 2, 4, 5]
    k[np.ix_(bend, bend)] = b
    m = np.zeros((6, 6))
    m[np.ix_([0, 3], [0, 3])] = rho * L / 6 * np.array([[2, 1], [1, 2]])
    m[np.ix_(bend, bend)] = rho * L / 420 * np.array([
        [156, 22 * L, 54, -13 * L], [22 * L, 4 * L**2, 13 * L, -3 * L**2],
        [54, 13 * L, 156, -22 * L], [-13 * L, -3 * L**2, -22 * L, 4 * L**2]])
    return k, m


def _rotation(angle):
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros((6, 6))
    for i in (0, 3):
        R[i:i + 2, i:i + 2] = [[c, s], [-s, c]]  # global -> local
        R[i + 2, i + 2] = 1.0
    return R


def chain_frequencies(p, joint_angles, locked: bool, elements: int = 40, EA: float | None = 1e7):
    """Natural frequencies [rad/s] of the n-link chain of ChainParameters ``p`` at rest, the joints at
    ``joint_angles`` (n relative angles [rad], the shoulder's from x); every joint ``locked`` or every
    one free (the free chain's n zero frequencies, its rigid turns, are dropped).

    ``EA``: the links' axial stiffness [N], or None for inextensible links: every element's stretch
    constrained to zero (the multibody model's kinematics, with no stiff spring) and the pencil solved
    inverted, for the largest 1 / (w^2 + 1), which the eigensolver gets to rounding relative to the
    largest. The direct solve loses the lowest frequencies to the spread of the eigenvalues (the
    highest grows like 1 / h^4): with EA = 1e7 on the three-link arm, up to 4e-6 relative at 40
    elements per link and 3e-5 at 80. Inextensible and inverted, 40 -> 80 elements moves the lowest
    six by 3e-8 at most, but for one (1.9e-7, the 80-element solve's own rounding: finer meshes lose
    the lowest frequency again, 8e-6 at 160): 40 elements a link is the accurate mesh.

    Only the parameters' numbers are read (``lengths``, ``densities``, ``flexural_rigidities``,
    ``hub_inertia``, ``joint_masses``, ``rotor_inertias``, ``stator_inertias``, ``payload_mass``,
    ``payload_inertia``): the rigid parts are point masses and rotary inertias at their nodes.
    """
    n = len(p.lengths)
    if len(joint_angles) != n:
        raise ValueError(f"need {n} joint angles, got {len(joint_angles)}")
    # node numbering: link k (0-based) has nodes k (e+1) .. k (e+1) + e; its root shares link k-1's tip
    # translations (and, locked, its rotation)
    e = elements
    n_nodes = n * (e + 1)
    dofs = np.arange(3 * n_nodes).reshape(n_nodes, 3)
    roots = [k * (e + 1) for k in range(n)]
    tips = [r + e for r in roots]
    directions = np.cumsum(joint_angles)  # each link's absolute angle
    size = 3 * n_nodes
    K, M = np.zeros((size, size)), np.zeros((size, size))
    stretches = []  # inextensible: each element's axial stretch, a row on the dofs
    for first, length, rho, EI, angle in zip(roots, p.lengths, p.densities, p.flexural_rigidities, directions):
        k, m = _frame_element(length / e, rho, EI, 0.0 if EA is None else EA)
        R = _rotation(angle)
        kg, mg = R.T @ k @ R, R.T @ m @ R
        for j in range(e):
            idx = np.r_[dofs[first + j], dofs[first + j + 1]]
            K[np.ix_(idx, idx)] += kg
            M[np.ix_(idx, idx)] += mg
            row = np.zeros(size)
            row[idx] = R[3] - R[0]  # local u2 - u1
            stretches.append(row)
    M[dofs[0, 2], dofs[0, 2]] += p.hub_inertia
    for j in range(n - 1):  # joint j+2: its motor and stator at link j+1's tip, its rotor at link j+2's root
        tip, root = tips[j], roots[j + 1]
        M[dofs[tip, 0], dofs[tip, 0]] += p.joint_masses[j]
        M[dofs[tip, 1], dofs[tip, 1]] += p.joint_masses[j]
        M[dofs[tip, 2], dofs[tip, 2]] += p.stator_inertias[j]
        M[dofs[root, 2], dofs[root, 2]] += p.rotor_inertias[j]
    last = n_nodes - 1
    M[dofs[last, 0], dofs[last, 0]] += p.payload_mass
    M[dofs[last, 1], dofs[last, 1]] += p.payload_mass
    M[dofs[last, 2], dofs[last, 2]] += p.payload_inertia
    # constraints as a map from kept dofs: each pin ties link k's root translations to link k-1's tip;
    # a locked joint ties the rotations too; the shoulder pins the root (and a locked one its rotation)
    tie = {}
    for tip, root in zip(tips[:-1], roots[1:]):
        tie[dofs[root, 0]] = dofs[tip, 0]
        tie[dofs[root, 1]] = dofs[tip, 1]
        if locked:
            tie[dofs[root, 2]] = dofs[tip, 2]
    fixed = {dofs[0, 0], dofs[0, 1]} | ({dofs[0, 2]} if locked else set())
    kept = [d for d in range(size) if d not in fixed and d not in tie]
    T = np.zeros((size, len(kept)))
    col = {d: i for i, d in enumerate(kept)}
    for d in range(size):
        if d in col:
            T[d, col[d]] = 1.0
        elif d in tie:
            T[d, col[tie[d]]] = 1.0
    if EA is None:  # the motions that stretch no element, and the pencil inverted: 1 / (w^2 + 1) (K + M) x = M x
        T = T @ scipy.linalg.null_space(np.array(stretches) @ T)
        Kr, Mr = T.T @ K @ T, T.T @ M @ T
        w2 = 1.0 / scipy.linalg.eigh(Mr, Kr + Mr, eigvals_only=True)[::-1] - 1.0
    else:
        w2 = scipy.linalg.eigh(T.T @ K @ T, T.T @ M @ T, eigvals_only=True)
    w = np.sqrt(np.clip(w2, 0.0, None))
    return w[n:] if not locked else w


def two_link_frequencies(p, elbow_angle: float, locked: bool, elements: int = 40, EA: float = 1e7):
    """:func:`chain_frequencies` of the arm of TwoLinkParameters ``p`` (its flat fields read as a chain's),
    shoulder along x, elbow at ``elbow_angle``."""
    chain = types.SimpleNamespace(
        lengths=(p.link1_length, p.link2_length), densities=(p.link1_density, p.link2_density),
        flexural_rigidities=(p.link1_flexural_rigidity, p.link2_flexural_rigidity), hub_inertia=p.hub_inertia,
        joint_masses=(p.joint2_mass,), rotor_inertias=(p.rotor2_inertia,), stator_inertias=(p.stator_inertia,),
        payload_mass=p.payload_mass, payload_inertia=p.payload_inertia)
    return chain_frequencies(chain, (0.0, elbow_angle), locked, elements, EA)
