"""An independent finite-element model of the two-link arm at rest, for its linearised frequencies.

Planar frame elements (Hermite-cubic bending with EI, linear axial with a stiff EA standing in
for the inextensible links of the multibody model), consistent mass matrices, the rigid parts
as lumped masses and rotary inertias at their nodes. Nothing here comes from flexarm_env: the
multibody model's assumed modes, its assembly and its linearisation are what this checks.
"""

from __future__ import annotations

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


def two_link_frequencies(p, elbow_angle: float, locked: bool, elements: int = 40, EA: float = 1e7):
    """Natural frequencies [rad/s] of the arm of TwoLinkParameters ``p`` at rest, shoulder along x,
    elbow at ``elbow_angle``; both joints ``locked`` or both free (the free arm's two zero
    frequencies, its rigid turns, are dropped)."""
    # node numbering: link 1 nodes 0..e, link 2 nodes e+1..2e+1 (its root shares link 1's tip translations)
    e = elements
    n_nodes = 2 * (e + 1)
    dofs = np.arange(3 * n_nodes).reshape(n_nodes, 3)
    tip1, root2 = e, e + 1
    links = [(0, p.link1_length, p.link1_density, p.link1_flexural_rigidity, 0.0),
             (e + 1, p.link2_length, p.link2_density, p.link2_flexural_rigidity, elbow_angle)]
    size = 3 * n_nodes
    K, M = np.zeros((size, size)), np.zeros((size, size))
    for first, length, rho, EI, angle in links:
        k, m = _frame_element(length / e, rho, EI, EA)
        R = _rotation(angle)
        kg, mg = R.T @ k @ R, R.T @ m @ R
        for j in range(e):
            idx = np.r_[dofs[first + j], dofs[first + j + 1]]
            K[np.ix_(idx, idx)] += kg
            M[np.ix_(idx, idx)] += mg
    M[dofs[0, 2], dofs[0, 2]] += p.hub_inertia
    M[dofs[tip1, 0], dofs[tip1, 0]] += p.joint2_mass
    M[dofs[tip1, 1], dofs[tip1, 1]] += p.joint2_mass
    M[dofs[tip1, 2], dofs[tip1, 2]] += p.stator_inertia
    M[dofs[root2, 2], dofs[root2, 2]] += p.rotor2_inertia
    last = n_nodes - 1
    M[dofs[last, 0], dofs[last, 0]] += p.payload_mass
    M[dofs[last, 1], dofs[last, 1]] += p.payload_mass
    M[dofs[last, 2], dofs[last, 2]] += p.payload_inertia
    # constraints as a map from kept dofs: the elbow pin ties link 2's root translations to link 1's tip;
    # a locked elbow ties the rotations too; the shoulder pins the root (and a locked one its rotation)
    tie = {dofs[root2, 0]: dofs[tip1, 0], dofs[root2, 1]: dofs[tip1, 1]}
    if locked:
        tie[dofs[root2, 2]] = dofs[tip1, 2]
    fixed = {dofs[0, 0], dofs[0, 1]} | ({dofs[0, 2]} if locked else set())
    kept = [d for d in range(size) if d not in fixed and d not in tie]
    T = np.zeros((size, len(kept)))
    col = {d: i for i, d in enumerate(kept)}
    for d in range(size):
        if d in col:
            T[d, col[d]] = 1.0
        elif d in tie:
            T[d, col[tie[d]]] = 1.0
    w2 = scipy.linalg.eigh(T.T @ K @ T, T.T @ M @ T, eigvals_only=True)
    w = np.sqrt(np.clip(w2, 0.0, None))
    return w[2:] if not locked else w
