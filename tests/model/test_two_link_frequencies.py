"""The two-link arm's linearised frequencies against a finite-element model of our own (frame_fe).

Both joints locked and both free, with the elbow at 0 and 90 degrees. The multibody arm is
linearised about rest (flexarm_env.model.linearize; the locked joints are driving
constraints); the reference is 40 frame elements per link (40 -> 80 elements moves the
first frequency by 4e-6 relative: the direct eigensolver's rounding, see
frame_fe.chain_frequencies, whose inextensible links, solved inverted, differ from it by 6e-6 at most).
"""

import numpy as np
import pytest

from flexarm_env.model import TwoLinkParameters

from .frame_fe import two_link_frequencies
from .linearised import multibody_frequencies as chain_multibody_frequencies

# the paper's arm has no stator inertia: its basis warning is tested once, in test_two_link.py
pytestmark = pytest.mark.filterwarnings("ignore::flexarm_env.errors.ModeBasisWarning")


def multibody_frequencies(params, elbow_angle, locked):
    """[rad/s], ascending; the free arm's two rigid turns dropped."""
    return chain_multibody_frequencies(params, (0.0, elbow_angle), locked)


# Published in the user guide, docs/guide.md (Hz): FE reference, locked / free, elbow 0 and 90 degrees
EXPECTED_HZ = {
    (0.0, True): [0.4381, 1.9728, 2.6689, 16.1178], (0.0, False): [1.4199, 2.6473, 16.1170, 22.1257],
    (90.0, True): [0.4780, 1.6914, 2.6778, 15.9502], (90.0, False): [1.4210, 2.5128, 15.9500, 22.1050],
}


@pytest.mark.parametrize("elbow_deg, locked", list(EXPECTED_HZ), ids=lambda v: str(v))
def test_linearised_frequencies_match_the_finite_element_arm(elbow_deg, locked):
    elbow = np.radians(elbow_deg)
    fe = two_link_frequencies(TwoLinkParameters(), elbow, locked)[:4]
    np.testing.assert_allclose(fe / (2 * np.pi), EXPECTED_HZ[elbow_deg, locked], atol=6e-5)
    # the paper's 2 + 2 modes: the frequencies they carry within 1.1e-4 (the worst: the free straight arm's
    # third, 1.03e-4; the fourth free one needs more modes)
    two = multibody_frequencies(TwoLinkParameters(), elbow, locked)
    carried = 4 if locked else 3
    np.testing.assert_allclose(two[:carried], fe[:carried], rtol=1.1e-4)
    # 4 + 4 modes: all four within 1e-4, and Rayleigh-Ritz bounds from above (within the FE's own error)
    four = multibody_frequencies(TwoLinkParameters(n_modes=(4, 4)), elbow, locked)[:4]
    np.testing.assert_allclose(four, fe, rtol=1e-4)
    assert np.all(four[:carried] <= two[:carried] * (1 + 1e-9))


def test_the_frequencies_do_not_depend_on_stiffening_at_rest_and_see_a_stator_inertia():
    base = multibody_frequencies(TwoLinkParameters(), np.pi / 2, False)
    off = multibody_frequencies(TwoLinkParameters(geometric_stiffening=False), np.pi / 2, False)
    np.testing.assert_allclose(off, base, rtol=1e-12)
    p = TwoLinkParameters(stator_inertia=1e-2)
    np.testing.assert_allclose(multibody_frequencies(p, np.pi / 2, False)[:3],
                               two_link_frequencies(p, np.pi / 2, False)[:3], rtol=2e-4)
