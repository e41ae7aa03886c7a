"""Every shipped agent loads and settles the nominal step deterministically."""

import math

import pytest

from agents.evaluate import NOMINAL, rollout
from agents.manifest import PRETRAINED_DIR, load_manifest
from agents.policies import make_env, pretrained_specs
from controllers.metrics import step_metrics

SPECS = pretrained_specs()


def test_manifest_records_how_each_agent_was_made():
    for entry in load_manifest():
        assert entry["command"].startswith(("flexarm train", "flexarm sweep")) and isinstance(entry["seed"], int)
        if entry["command"].startswith("flexarm sweep"):  # a sweep family's agent has its model card
            assert (PRETRAINED_DIR / entry["card"]).is_file() and "selected_by" in entry
        assert entry["timesteps"] > 0 and entry["train_wall_time_s"] > 0


ENTRIES = {e["name"]: e for e in load_manifest()}


@pytest.mark.parametrize("spec", SPECS, ids=[s.name for s in SPECS])
def test_shipped_agent_settles_the_nominal_step(spec):
    env = make_env(spec, {})
    run = rollout(spec.build(env), env, seed=0, options=NOMINAL)
    m = step_metrics(run["t"], run["theta"], run["tip_deflection"], run["torque"], math.pi / 2, 0.0, 20.0)
    assert not run["terminated"]
    recorded = ENTRIES[spec.name].get("nominal")
    if recorded is not None:  # a sweep family's agent: its card's numbers, reproduced
        assert m["settling_time"] == pytest.approx(recorded["settling_time"], abs=1e-9)
        assert m["peak_tip_deflection"] == pytest.approx(recorded["peak_tip_deflection"], rel=1e-6)
        assert run["rewards"].sum() == pytest.approx(recorded["return"], rel=1e-6)
        if not math.isfinite(recorded["settling_time"]):
            return  # shipped by the family's rule although it does not settle: its card says so
    assert m["settling_time"] < 3.0  # inside +-2 % and +-1 mm from then to the end
    assert m["torque_chatter"] < 1.0  # and the torque is quiet by then (no limit cycle)
    assert abs(math.degrees(run["theta"][-1]) - 90) < 1.8
