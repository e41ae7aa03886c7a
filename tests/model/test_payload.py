import dataclasses

import numpy as np
import pytest

from flexarm_env.model import ArmParameters, chain_arm
from flexarm_env.model.packing import pack_model
from flexarm_env.model.payload import PayloadFamily


@pytest.mark.parametrize("damping", [0.0, 0.02])
def test_affine_payload_models_equal_assembled_ones(damping):
    params = ArmParameters(n_modes=3, damping_ratio=damping)
    family = PayloadFamily(params)
    for m, J in ((0.0, 0.0), (0.1, 0.001), (0.3, 0.004), (0.17, 0.0)):
        built = chain_arm(dataclasses.replace(params, payload_mass=m, payload_inertia=J), basis=params)
        fb, ib = pack_model(built.model)
        np.testing.assert_allclose(family.buffer(m, J), fb, rtol=1e-13, atol=1e-15)
        assert np.array_equal(family.int_buffer, ib)
