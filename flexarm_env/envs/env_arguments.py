"""What every flexarm env does with its arguments: one frozen configuration dataclass per env,
its fields as the env's keyword arguments (signature, argument table in the docstring), and the
episode timing every configuration derives (control period and horizon as whole multiples).

Used by :class:`~flexarm_env.envs.flexarm.FlexArmEnv` (FlexArm-v0) and
:class:`~flexarm_env.envs.chain.ChainEnv` (FlexArm2-v0, FlexArm3-v0).
"""

from __future__ import annotations

import dataclasses
import inspect

from ..validation import MAX_SUBSTEPS, duration, real, steps_in, time_step

__all__ = ["EpisodeTiming", "check_render_mode", "check_observation", "config_from", "env_signature",
           "argument_table", "MAX_NOISE"]

#: observation_noise [observation units] and sensor_noise [-]: observations are of order
#: one, and a thousand times that is noise only.
MAX_NOISE = 1e3


def check_observation(config) -> None:
    """A configuration's ``observation`` ("state" or "sensors") and its noise levels, checked
    (``observation_noise`` and ``sensor_noise`` kept as floats)."""
    if config.observation not in ("state", "sensors"):
        raise ValueError(f"observation must be 'state' or 'sensors', got {config.observation!r}")
    for name in ("observation_noise", "sensor_noise"):
        object.__setattr__(config, name, real(name, getattr(config, name), 0.0, MAX_NOISE))


class EpisodeTiming:
    """The timing of a configuration with fields ``dt``, ``control_dt`` and ``horizon`` [s]:
    :meth:`_check_timing` checks them (a ValueError naming the field) and keeps the whole
    multiples every step reads, :attr:`substeps` and :attr:`horizon_steps`."""

    def _check_timing(self) -> None:
        put = object.__setattr__  # the configurations are frozen dataclasses
        put(self, "dt", time_step(self.dt, "dt"))
        put(self, "control_dt", time_step(self.control_dt, "control_dt"))
        put(self, "horizon", duration(self.horizon, "horizon"))
        put(self, "_substeps", steps_in(self.control_dt, self.dt, "control_dt", "dt", max_steps=MAX_SUBSTEPS))
        put(self, "_horizon_steps", steps_in(self.horizon, self.control_dt, "horizon", "control_dt"))

    @property
    def substeps(self) -> int:
        """Simulator steps per control period."""
        return self._substeps

    @property
    def horizon_steps(self) -> int:
        """Control steps per episode."""
        return self._horizon_steps


def check_render_mode(render_mode, modes) -> None:
    if render_mode is not None and render_mode not in modes:
        raise ValueError(f"render_mode must be None or one of {modes}, got {render_mode!r}")


def config_from(config_class, config, kwargs: dict):
    """The env's configuration: ``config`` (an instance of ``config_class``) or one built from the
    keyword arguments, not both."""
    if config is None:
        return config_class(**kwargs)
    if kwargs:
        raise ValueError(f"pass either config or keyword arguments, not both (got {sorted(kwargs)})")
    if not isinstance(config, config_class):
        raise ValueError(f"config must be a {config_class.__name__}, got {config!r}")
    return config


def env_signature(config_class) -> inspect.Signature:
    """An env's ``__init__`` signature: render_mode, then each field of ``config_class``, then config."""
    kw = inspect.Parameter.KEYWORD_ONLY
    params = [inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD),
              inspect.Parameter("render_mode", inspect.Parameter.POSITIONAL_OR_KEYWORD, default=None)]
    params += [inspect.Parameter(f.name, kw, default=f.default) for f in dataclasses.fields(config_class)]
    params.append(inspect.Parameter("config", kw, default=None))
    return inspect.Signature(params)


def argument_table(config_class, render_modes: str, shown=None) -> str:
    """The markdown table of an env's arguments (``render_modes``: what render_mode takes), the
    defaults as ``shown(name, default)`` writes them (default: their repr), indented for a docstring."""
    docs = {"render_mode": render_modes, **{f.name: f.metadata["doc"] for f in dataclasses.fields(config_class)},
            "config": f"a {config_class.__name__} instead of the keyword arguments above"}
    rows = ["| argument | default | meaning |", "|---|---|---|"]
    for name, p in env_signature(config_class).parameters.items():
        if name == "self":
            continue
        default = shown(name, p.default) if shown is not None else repr(p.default)
        rows.append(f"| `{name}` | `{default}` | {docs[name]} |")
    return "\n    ".join(rows)
