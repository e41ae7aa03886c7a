"""What every flexarm env does with its arguments: a typed configuration in groups, built from
the env's flat keyword arguments, and the env's signature and argument table made from it.

A configuration (:class:`~flexarm_env.envs.config.FlexArmConfig`,
:class:`~flexarm_env.envs.chain_config.ChainConfig`) is a frozen dataclass of groups, each a
frozen dataclass validated once, at construction (``ValueError`` naming the argument):
``physics`` (the arm and its integration), ``task`` (episode, timing, torques, reward weights),
``observation`` and ``rendering``. ``gym.make(id, **kwargs)`` takes the groups' fields as flat
keyword arguments (``max_torque=15.0``, ``observation="sensors"``); :meth:`GroupedConfig.from_arguments`
sorts them into the groups, :meth:`GroupedConfig.arguments` gives them back, and each field's
``metadata`` holds its documentation (``doc``) and, where it differs from the field's name, its
argument's name (``argument``: ``observation`` for ``observation.kind``).
"""

from __future__ import annotations

import dataclasses
import inspect

from ..validation import MAX_SUBSTEPS, integer, real, steps_in

__all__ = ["GroupedConfig", "ObservationConfig", "RenderingConfig", "field", "check_render_mode", "config_from",
           "env_signature", "argument_table", "put", "MAX_NOISE", "MAX_EXAGGERATION", "OBSERVATIONS"]

#: observation_noise [observation units] and sensor_noise [-]: observations are of order
#: one, and a thousand times that is noise only.
MAX_NOISE = 1e3
#: render_exaggeration: 1e4 draws a 10 um vibration 10 cm tall.
MAX_EXAGGERATION = 1e4
#: What an env may observe.
OBSERVATIONS = ("state", "sensors")


def field(default, doc: str, argument: str | None = None):
    """A group's field: its default, its documentation and (if not its name) its argument's name."""
    metadata = {"doc": doc} if argument is None else {"doc": doc, "argument": argument}
    return dataclasses.field(default=default, metadata=metadata)


def put(obj, name: str, value) -> None:
    """Set a field of a frozen group in its own ``__post_init__`` (its checked, normalised value)."""
    object.__setattr__(obj, name, value)


@dataclasses.dataclass(frozen=True)
class ObservationConfig:
    """What the policy observes: the state or the sensors, and their noise."""

    kind: str = field("state", '"state" (full state) or "sensors" (encoders, strain gauges, accelerometers)',
                      "observation")
    noise: float = field(0.0, f"std of Gaussian noise on the state observation, in observation units (at most "
                              f"{MAX_NOISE:g})", "observation_noise")
    sensor_noise: float = field(1.0, f"multiplier of the sensor noise standard deviations (at most {MAX_NOISE:g})")
    observed_modes: int | None = field(None, "modes in the state observation, at most n_modes (None: all); fewer "
                                             "simulate dynamics the policy does not observe")

    def __post_init__(self):
        if self.kind not in OBSERVATIONS:
            raise ValueError(f"observation must be 'state' or 'sensors', got {self.kind!r}")
        put(self, "noise", real("observation_noise", self.noise, 0.0, MAX_NOISE))
        put(self, "sensor_noise", real("sensor_noise", self.sensor_noise, 0.0, MAX_NOISE))
        if self.observed_modes is not None:
            put(self, "observed_modes", integer("observed_modes", self.observed_modes, 1))
        if self.observed_modes is not None and self.kind != "state":
            raise ValueError("observed_modes applies to the state observation (observation='state'); the sensors "
                             "observe the whole beam")


@dataclasses.dataclass(frozen=True)
class RenderingConfig:
    """How ``render`` draws the arm."""

    exaggeration: float = field(5.0, f"factor on the drawn transverse deflection, in (0, {MAX_EXAGGERATION:g}]",
                                "render_exaggeration")

    def __post_init__(self):
        put(self, "exaggeration", real("render_exaggeration", self.exaggeration, 0.0, MAX_EXAGGERATION,
                                       low_open=True))


class GroupedConfig:
    """The groups' flat keyword arguments (see the module docstring), for a frozen dataclass of groups.

    A subclass's fields are its groups (each with a ``default_factory``); its
    :data:`EXTRA_ARGUMENTS` are keyword arguments that are no group's field (name -> (default,
    doc)), which its :meth:`_resolve` turns into fields before the groups are built.
    """

    EXTRA_ARGUMENTS: dict = {}

    @classmethod
    def argument_fields(cls) -> dict:
        """{argument: (group, field name, default, doc)} in the groups' order, then the extra ones."""
        table = {}
        for group in dataclasses.fields(cls):
            for f in dataclasses.fields(group.default_factory):
                name = f.metadata.get("argument", f.name)
                table[name] = (group.name, f.name, f.default, f.metadata["doc"])
        for name, (default, doc) in cls.EXTRA_ARGUMENTS.items():
            table[name] = (None, name, default, doc)
        return table

    @classmethod
    def _resolve(cls, arguments: dict) -> dict:
        """The arguments with the extra ones applied (a subclass's); here: themselves."""
        return arguments

    @classmethod
    def from_arguments(cls, **arguments):
        """The configuration of the flat keyword arguments (``gym.make``'s); TypeError for an unknown one."""
        table = cls.argument_fields()
        unknown = [name for name in arguments if name not in table]
        if unknown:
            raise TypeError(f"unknown argument(s) {unknown}; the arguments are {list(table)}")
        groups = {f.name: {} for f in dataclasses.fields(cls)}
        for name, value in cls._resolve(dict(arguments)).items():
            group, field_name, _, _ = table[name]
            groups[group][field_name] = value
        return cls(**{f.name: f.default_factory(**groups[f.name]) for f in dataclasses.fields(cls)})

    def arguments(self) -> dict:
        """The flat keyword arguments of this configuration (every group's fields, checked values)."""
        out = {}
        for group in dataclasses.fields(self):
            values = getattr(self, group.name)
            for f in dataclasses.fields(values):
                out[f.metadata.get("argument", f.name)] = getattr(values, f.name)
        return out

    def replace(self, **arguments):
        """A copy with the flat keyword ``arguments`` changed (checked as at construction)."""
        return type(self).from_arguments(**{**self.arguments(), **arguments})

    def _check_groups(self) -> None:
        """Each group an instance of its class (its field's ``default_factory``)."""
        for group in dataclasses.fields(self):
            value, kind = getattr(self, group.name), group.default_factory
            if not isinstance(value, kind):
                raise ValueError(f"{group.name} must be a {kind.__name__}, got {value!r}")

    def _check_timing(self, dt: float, control_dt: float, horizon: float) -> None:
        """The whole multiples every step reads (:attr:`substeps`, :attr:`horizon_steps`)."""
        put(self, "_substeps", steps_in(control_dt, dt, "control_dt", "dt", max_steps=MAX_SUBSTEPS))
        put(self, "_horizon_steps", steps_in(horizon, control_dt, "horizon", "control_dt"))

    # -- what every configuration derives ------------------------------------------------
    @property
    def params(self):
        """The arm's parameters (``physics.params``)."""
        return self.physics.params

    @property
    def control_dt(self) -> float:
        """The control period [s] (``task.control_dt``)."""
        return self.task.control_dt

    @property
    def dt(self) -> float:
        """The simulator step [s] (``physics.dt``)."""
        return self.physics.dt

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
    keyword arguments (:meth:`GroupedConfig.from_arguments`), not both."""
    if config is None:
        return config_class.from_arguments(**kwargs)
    if kwargs:
        raise ValueError(f"pass either config or keyword arguments, not both (got {sorted(kwargs)})")
    if not isinstance(config, config_class):
        raise ValueError(f"config must be a {config_class.__name__}, got {config!r}")
    return config


def env_signature(config_class) -> inspect.Signature:
    """An env's ``__init__`` signature: render_mode, then each argument of ``config_class``, then config."""
    kw = inspect.Parameter.KEYWORD_ONLY
    params = [inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD),
              inspect.Parameter("render_mode", inspect.Parameter.POSITIONAL_OR_KEYWORD, default=None)]
    params += [inspect.Parameter(name, kw, default=default)
               for name, (_, _, default, _) in config_class.argument_fields().items()]
    params.append(inspect.Parameter("config", kw, default=None))
    return inspect.Signature(params)


def argument_table(config_class, render_modes: str, shown=None) -> str:
    """The markdown table of an env's arguments (``render_modes``: what render_mode takes), the
    defaults as ``shown(name, default)`` writes them (default: their repr), indented for a docstring."""
    docs = {"render_mode": render_modes, **{name: row[3] for name, row in config_class.argument_fields().items()},
            "config": f"a {config_class.__name__} instead of the keyword arguments above"}
    rows = ["| argument | default | meaning |", "|---|---|---|"]
    for name, p in env_signature(config_class).parameters.items():
        if name == "self":
            continue
        default = shown(name, p.default) if shown is not None else repr(p.default)
        rows.append(f"| `{name}` | `{default}` | {docs[name]} |")
    return "\n    ".join(rows)
