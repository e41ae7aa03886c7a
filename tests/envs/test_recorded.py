"""Every registered env replays its recorded rollout to 1e-12 (the CHANGELOG's version policy):
a refactor that changes a number is a new env version, not a new recording. A value added to
``info`` changes none of the recorded ones; a recorded value that is gone fails."""

import numpy as np
import pytest

from tests.envs.recorded import ENV_IDS, FOLDER, flexarm_ids, rollout


def test_every_registered_env_has_a_recording():
    assert sorted(ENV_IDS) == flexarm_ids()
    missing = [i for i in ENV_IDS if not (FOLDER / f"{i}.npz").is_file()]
    assert not missing, f"no recorded rollout for {missing}: python -m tests.envs.recorded"


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_the_env_replays_its_recording(env_id):
    with np.load(FOLDER / f"{env_id}.npz", allow_pickle=False) as data:
        recorded = {k: data[k] for k in data.files}
    replayed = rollout(env_id)
    gone = sorted(set(recorded) - set(replayed))
    assert not gone, f"recorded quantities are gone: {gone}"  # a new info value is no change of the old ones
    for name, want in recorded.items():
        got = replayed[name]
        assert got.shape == want.shape, f"{name}: shape {got.shape}, recorded {want.shape}"
        scale = np.maximum(1.0, np.abs(want))
        worst = float(np.max(np.abs(got - want) / scale, initial=0.0))
        assert worst <= 1e-12, f"{env_id} {name}: differs from its recording by {worst:.3g} (relative)"
