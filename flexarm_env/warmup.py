"""``flexarm warmup``: compile (or load from the cache) the kernels of the common paths.

    flexarm warmup [--all] [--list] [TARGET ...]

Each target runs the real code path for a few steps, so that exactly the signatures a
run needs are compiled into numba's on-disk cache (flexarm's folder,
:func:`flexarm_env._numba_cache.cache_folder`, or ``NUMBA_CACHE_DIR``); a later process loads them in a
fraction of a second instead of compiling for 10-30 s on its first step. Without targets
the default set runs; ``--all`` adds the rest. Run it after installing or editing the
package (any source change keys a new cache folder).

==========  ==========================================================================
target      what runs
==========  ==========================================================================
env         ``FlexArm-v0``: make, reset, two steps, with each MBD integrator (default)
vector      the batched env, ``gym.make_vec(..., vectorization_mode="vector_entry_point")``
            (a ``parallel=True`` kernel; default)
simulate    :func:`flexarm_env.simulation.simulate` of the MBD arm (default)
sensors     ``FlexArm-v0`` with ``observation="sensors"`` (``--all``)
model       the model's read-outs the controllers use: mass matrix, generalized force,
            tip position, energy, linearization (``--all``)
composite   composite control's compiled ``predict`` on the one-link arm and a chain, and
            the chains' compiled sampled-data regulator (default)
==========  ==========================================================================
"""

from __future__ import annotations

import argparse
import contextlib
import subprocess
import sys
import time

from ._jit import silence_compile_notice

__all__ = ["main", "warm", "TARGETS", "DEFAULT_TARGETS", "silence_compile_notice"]

INTEGRATORS = ("hht", "newmark", "generalized-alpha")


def _env() -> str:
    import gymnasium as gym

    for integrator in INTEGRATORS:
        env = gym.make("FlexArm-v0", integrator=integrator)
        env.reset(seed=0)
        env.step(env.action_space.high)  # first step: consistent accelerations
        env.step(env.action_space.low)  # a torque change: the input jump
        env.close()
    return ", ".join(INTEGRATORS)


def _vector() -> str:
    import gymnasium as gym
    import numpy as np

    env = gym.make_vec("FlexArm-v0", num_envs=2, vectorization_mode="vector_entry_point")
    env.reset(seed=0)
    env.step(np.ones((2, 1), dtype=np.float32))
    env.close()
    return "2 arms"


def _simulate() -> str:
    from .simulation import simulate

    simulate(lambda t, state: 1.0 if t < 0.005 else -1.0, 0.01)
    return "MBD, 10 steps"


def _sensors() -> str:
    import gymnasium as gym

    env = gym.make("FlexArm-v0", observation="sensors")
    env.reset(seed=0)
    env.step(env.action_space.high)
    env.close()
    return 'observation="sensors"'


def _model() -> str:
    import numpy as np

    from .model import ArmParameters
    from .model.chain import chain_arm
    from .model.linearize import linearize

    params = ArmParameters()
    system = chain_arm(params)
    q, qd = system.assemble(np.zeros(system.n_coordinates), np.zeros(system.n_coordinates))
    system.mass_matrix(q)
    system.generalized_force(np.ones(system.n_inputs))
    system.point_position(params.chain().links[0], params.length, q)
    system.momentum_and_energy(q, qd)
    linearize(system, q, qd, np.zeros(system.n_inputs))
    return "read-outs, linearize"


def _chain() -> str:
    import gymnasium as gym
    import numpy as np

    env = gym.make("FlexArm2-v0")  # one compile serves every chain (the kernels take any number of links)
    env.reset(seed=0)
    env.step(env.action_space.high)
    env.close()
    venv = gym.make_vec("FlexArm2-v0", num_envs=2, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    venv.step(np.ones((2, 2), dtype=np.float32))
    venv.close()
    return "single and batched"


def _composite() -> str:
    import numpy as np

    from controllers.chain import ChainComposite  # lazy: the controllers are a layer above flexarm_env
    from controllers.composite import CompositeControl  # lazy: as above

    from .model import ArmParameters
    from .tasks.observation import ObservationSpec, ObservationSpec2
    from .tasks.slew import DEFAULT_MAX_TORQUE

    one = CompositeControl(observation_spec=ObservationSpec.for_arm(ArmParameters(), DEFAULT_MAX_TORQUE))
    obs = np.zeros(one.observation_spec.dim, dtype=np.float32)
    one.predict(obs)
    one.predict(np.stack([obs, obs]), state=np.zeros((2, one.state_size)), episode_start=np.ones(2, dtype=bool))
    chain = ChainComposite()  # one compile serves every chain; a state observation of unit scales
    joints, modal = chain.params.joints, [n for n in chain.rigid.system.coordinate_names if ".q" in n]
    names = ([f"{j}_{kind}" for kind in ("error", "rate") for j in joints] + modal + [f"{n}_rate" for n in modal]
             + [f"{j}_target" for j in joints])
    chain.observation_spec = ObservationSpec2(tuple(names), np.ones(len(names)), np.ones(len(names)))
    chain.predict(np.full(len(names), 0.3, dtype=np.float32))  # off the grid: solves the schedule's nodes
    return "CompositeControl and ChainComposite predict, fast gains"


#: name -> (runner, description); the runner returns a short note on what it ran.
TARGETS = {
    "env": (_env, "FlexArm-v0 with each MBD integrator"),
    "vector": (_vector, "the batched FlexArm-v0"),
    "simulate": (_simulate, "flexarm_env.simulation.simulate"),
    "sensors": (_sensors, "FlexArm-v0 with sensor observations"),
    "model": (_model, "model read-outs and linearization (controllers)"),
    "chain": (_chain, "the chain envs (FlexArm2-v0, FlexArm3-v0), single and batched"),
    "composite": (_composite, "composite control's compiled law and fast gains (controllers)"),
}
DEFAULT_TARGETS = ("env", "vector", "simulate", "chain", "composite")


#: Rough cold compile time of each target [s] (this machine), to split them between parallel jobs.
COLD_SECONDS = {"env": 30, "vector": 32, "simulate": 12, "sensors": 10, "model": 8, "chain": 46, "composite": 18}


def split_targets(names, jobs: int) -> list[list[str]]:
    """``names`` in at most ``jobs`` groups of about equal cold compile time (longest first, each to the
    lightest group), each group in the order given; empty groups are dropped."""
    groups = [[] for _ in range(max(1, jobs))]
    load = [0.0] * len(groups)
    for name in sorted(names, key=lambda n: -COLD_SECONDS.get(n, 10)):
        k = load.index(min(load))
        groups[k].append(name)
        load[k] += COLD_SECONDS.get(name, 10)
    return [[n for n in names if n in g] for g in groups if g]


def warm(names=DEFAULT_TARGETS, report=None, lock: bool = True) -> dict:
    """Run the warm-up targets ``names`` under the cache folder's compile lock.

    Concurrent processes on one machine (sweep workers, parallel test runs) compile once: the
    first holds :func:`flexarm_env._numba_cache.compile_lock` while it compiles and saves, the
    others wait and then load the saved kernels. ``report(name, description, seconds,
    compiled, loaded, note)`` is called after each target. Returns ``{"waited_s", "compiled",
    "loaded"}``. ``lock=False``: the caller holds the lock (the parent of parallel jobs).
    """
    from ._jit import compile_counts
    from ._numba_cache import compile_lock

    unknown = [t for t in names if t not in TARGETS]
    if unknown:
        raise ValueError(f"unknown warm-up target(s) {', '.join(map(repr, unknown))}; choose from {', '.join(TARGETS)}")
    compiled_total = loaded_total = 0
    with compile_lock() if lock else contextlib.nullcontext(0.0) as waited:
        for name in names:
            runner, description = TARGETS[name]
            compiled0, loaded0 = compile_counts()
            t0 = time.perf_counter()
            note = runner()
            compiled1, loaded1 = compile_counts()
            compiled, loaded = compiled1 - compiled0, loaded1 - loaded0
            compiled_total += compiled
            loaded_total += loaded
            if report is not None:
                report(name, description, time.perf_counter() - t0, compiled, loaded, note)
    return {"waited_s": waited, "compiled": compiled_total, "loaded": loaded_total}


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flexarm warmup",
        description="Compile (or load from numba's cache) the kernels of the common paths.",
    )
    parser.add_argument("targets", nargs="*", metavar="TARGET",
                        help=f"what to warm up: {', '.join(TARGETS)} (default: {', '.join(DEFAULT_TARGETS)})")
    parser.add_argument("--all", action="store_true", help="every target (default: off)")
    parser.add_argument("--list", action="store_true", help="list the targets and exit (default: off)")
    parser.add_argument("--jobs", type=int, default=1, metavar="N",
                        help="compile the targets in N processes at once, one per core (default: 1)")
    parser.add_argument("--unlocked", action="store_true",
                        help="do not take the cache's compile lock: its holder runs this process (what --jobs "
                             "starts; default: off)")
    return parser


def _parallel(names, jobs: int) -> int:
    """Run ``names`` split between ``jobs`` child processes under this process's compile lock; the
    children print their own lines. Returns the worst exit code."""
    from ._numba_cache import compile_lock

    groups = split_targets(names, jobs)
    print(f"flexarm warmup: {len(groups)} processes: {' | '.join(' '.join(g) for g in groups)}", flush=True)
    with compile_lock():
        children = [subprocess.Popen([sys.executable, "-m", "flexarm_env.warmup", "--unlocked", *group])
                    for group in groups]
        return max(child.wait() for child in children)


def main(argv=None) -> int:
    """Run the warm-up targets; print what compiled, what loaded and how long each took.

    Parameters
    ----------
    argv : command-line arguments (without the program name); ``None`` reads ``sys.argv``.

    Returns
    -------
    int
        0 (a failing target raises).
    """
    parser = _parser()
    args = parser.parse_args(argv)
    unknown = [t for t in args.targets if t not in TARGETS]
    if unknown:
        parser.error(f"unknown target(s) {', '.join(unknown)}; choose from {', '.join(TARGETS)}")
    if args.list:
        for name, (_, description) in TARGETS.items():
            print(f"{name:10s} {description}{'' if name in DEFAULT_TARGETS else '  (--all)'}")
        return 0
    names = list(TARGETS) if args.all else (list(dict.fromkeys(args.targets)) or list(DEFAULT_TARGETS))
    if args.jobs < 1:
        parser.error(f"--jobs must be at least 1, got {args.jobs}")
    start = time.perf_counter()
    if args.jobs > 1 and len(names) > 1:
        code = _parallel(names, args.jobs)
        print(f"flexarm warmup: done in {time.perf_counter() - start:.1f} s")
        return code

    from ._numba_cache import cache_folder

    silence_compile_notice()  # the lines below say what compiles
    folder = cache_folder()
    print(f"flexarm warmup: numba cache {folder or '(none: no writable folder, compiling in memory)'}")

    def report(name, description, seconds, compiled, loaded, note):
        print(f"  {name:10s} {description} {seconds:6.1f} s  compiled {compiled}, loaded {loaded} ({note})",
              flush=True)

    done = warm(names, report, lock=not args.unlocked)
    waited = f" (waited {done['waited_s']:.1f} s for another process compiling)" if done["waited_s"] > 0.5 else ""
    print(f"flexarm warmup: done in {time.perf_counter() - start:.1f} s{waited}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
