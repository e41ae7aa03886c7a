"""The assembled chain's frequencies linearised about rest, joints locked (driving constraints) or free."""

import numpy as np
import pytest

from flexarm_env.model import Assembly
from flexarm_env.model.chain import as_chain, chain_assembly
from flexarm_env.model.linearize import linearize


def multibody_frequencies(params, joint_angles, locked):
    """[rad/s], ascending, of the arm ``params`` at rest with its joints at ``joint_angles`` (relative, the
    shoulder's first); every joint locked by a driving constraint, or every one free (its n rigid turns
    dropped, after checking that they are zero)."""
    p = as_chain(params)
    n = p.n_links
    assembly = chain_assembly(p)
    if locked:
        assembly = Assembly(list(assembly.bodies.values()), assembly.joints, drivers=p.joints)
    system = assembly.build(p.geometric_stiffening)
    modal = [c for c in system.coordinate_names if ".q" in c]
    thetas = [f"{link}.theta" for link in p.links]
    independent = modal if locked else thetas + modal
    q0 = np.zeros(system.n_coordinates)
    directions = np.cumsum(joint_angles)  # each link's absolute angle, the arm straight along its links
    root = np.zeros(2)
    for k, link in enumerate(p.links):
        q0[system.coordinate_index(thetas[k])] = directions[k]
        if k:
            q0[system.coordinate_index(f"{link}.R_x")], q0[system.coordinate_index(f"{link}.R_y")] = root
        root = root + p.lengths[k] * np.array([np.cos(directions[k]), np.sin(directions[k])])
    drive = np.array([[angle, 0.0, 0.0] for angle in joint_angles]) if locked else None
    q, qd = system.assemble(q0, np.zeros_like(q0), independent, drive=drive)
    A, _, _ = linearize(system, q, qd, np.zeros(system.n_inputs), independent, drive=drive)
    k = len(independent)
    w = np.sqrt(np.clip(np.sort(np.linalg.eigvals(-A[k:, :k]).real), 0.0, None))
    if not locked:
        assert w[:n] == pytest.approx(0.0, abs=1e-6)  # the joints turn freely
    return w if locked else w[n:]
