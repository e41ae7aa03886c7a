"""Ray: checking an address, starting an embedded Ray or joining a cluster (the ``sweep`` extra).

Used by ``flexarm sweep`` (its trials on Ray Tune) and ``flexarm evaluate --address`` (its
(policy, case group) pairs as Ray tasks).
"""

from __future__ import annotations

import logging
import os
import pathlib
import re
import socket

from .config import ConfigError

__all__ = ["check_address", "connect", "default_runtime_env", "PROJECT_ROOT", "EXCLUDES"]

#: The checkout a cluster's workers run (their working directory), and what they need not get of it.
PROJECT_ROOT = pathlib.Path(__file__).resolve().parents[1]
EXCLUDES = [".venv", ".git", "runs", "out", "*.egg-info", "__pycache__", ".pytest_cache", ".ruff_cache"]


def check_address(address: str | None) -> str | None:
    """``None``/``local``: an embedded Ray; ``auto``; ``host:port`` or ``ray://host:port``, which
    must answer a TCP connection within 5 s (a clear error instead of Ray's minute of retries)."""
    if address in (None, "", "local"):
        return None
    if address == "auto":
        return address
    m = re.fullmatch(r"(ray://)?(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.-]+):(\d{1,5})", address)
    if not m:
        raise ConfigError(f"--address {address!r}: give host:port (a cluster's GCS, e.g. 10.0.0.5:6379), "
                          "ray://host:port (Ray Client), auto, or local")
    host, port = m.group(2).strip("[]"), int(m.group(3))
    try:
        socket.create_connection((host, port), timeout=5).close()
    except OSError as e:
        raise ConfigError(f"no Ray cluster answers at {address!r}: {e.strerror or e} (start one with "
                          "'ray start --head', or run without --address for a local Ray)") from None
    return address


def _merged(env: dict, extra: dict | None) -> dict:
    """``env`` with ``extra``'s entries; its ``env_vars`` are added to ``env``'s, not put in their place."""
    for k, v in (extra or {}).items():
        if k == "env_vars":
            env["env_vars"].update(v)
        else:
            env[k] = v
    return env


def default_runtime_env(extra: dict | None = None) -> dict:
    """What a cluster's workers need: this checkout as their working directory (so they run the
    driver's flexarm), one thread per library; ``extra`` (e.g. ``pip``) merged in."""
    env = {"env_vars": {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PYTHONHASHSEED": "0"}}
    if (PROJECT_ROOT / "pyproject.toml").is_file() and (PROJECT_ROOT / "agents").is_dir():
        env["working_dir"] = str(PROJECT_ROOT)
        env["excludes"] = list(EXCLUDES)
    return _merged(env, extra)


def connect(address: str | None, num_cpus: int | None = None, runtime_env: dict | None = None) -> dict:
    """Start (or join) Ray; returns its resources. ``address`` as :func:`check_address` returns it."""
    try:
        import ray
    except ImportError:
        raise ConfigError('Ray is not installed: pip install "flexarm[sweep]" (Ray Tune, Optuna, rliable)') from None
    if ray.is_initialized():
        return ray.cluster_resources()
    if address is None:
        os.environ.pop("RAY_ADDRESS", None)  # "local" means local, whatever the shell says
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # an embedded Ray reports nowhere
        os.environ.setdefault("OMP_NUM_THREADS", "1")  # inherited by the local workers
        env = _merged({"env_vars": {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}}, runtime_env)
        ray.init(num_cpus=num_cpus or os.cpu_count(), include_dashboard=False, logging_level=logging.WARNING,
                 runtime_env=env)
    else:
        try:
            ray.init(address=address, runtime_env=default_runtime_env(runtime_env), logging_level=logging.WARNING)
        except (ConnectionError, RuntimeError, ValueError) as e:
            raise ConfigError(f"cannot join the Ray cluster at {address!r}: {e}") from None
    return ray.cluster_resources()
