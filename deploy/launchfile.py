"""Launch files: which services a stack runs, where, on which endpoints (TOML).

May touch: the launch file it is given, tomllib, pydantic. No Zenoh, no processes.

A launch file (see ``deploy/launch/*.toml``)::

    run = "hil"                    # run id: the key namespace shipsim/<run>/...
    mode = "realtime"              # lockstep needs a clock entry; `shipsim up` is realtime
    out = "runs"                   # run folders (logs/, services.json) go under it

    [router]                       # the stack's Zenoh router, started first
    listen = "tcp/127.0.0.1:7447"  # where it listens (another host: its reachable address)
    # zenoh_config = "router.json5"   a secure network: the router's own config (TLS, users,
    #                                 access control); then every service gets a
    #                                 `zenoh_config` of its own identity, and
    #                                 observer_config (top level) is what `up` joins with

    [restart]                      # crashed local services (realtime)
    first_delay_s = 0.2
    backoff = 2.0
    max_delay_s = 10.0
    limit = 5

    [[services]]
    service = "world"              # a shipsim service, or `command = [...]` for any program
    args = ["--scenario", "scenario1"]

    [[services]]
    service = "lidar"
    host = "boat"                  # not started here: `up` waits for its liveliness token

For a shipsim service ``up`` adds ``--run``, ``--connect <router>`` and (world, dynamics,
LiDAR, autonomy) ``--mode``; a ``command`` gets the same as environment variables
(``SHIPSIM_RUN``, ``SHIPSIM_CONNECT``). How many vessels there are is the scenario's business
(the world's Fleet: the dynamics simulates them all unless its args name ``--vessel``); an
autonomy entry names the vessels it pilots with ``vessels = [...]``.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from shipsim.common.keys import ID_PATTERN
from shipsim.common.paramfile import validation_problems

from .registry import SERVICES as REGISTRY

Id = Annotated[str, Field(pattern=ID_PATTERN)]
#: The shipsim services a launch file can name, with their entry points (the registry's).
SERVICES = {name: service.module for name, service in REGISTRY.items()}
#: Services that take ``--mode``.
MODED = ("world", "dynamics", "lidar", "autonomy", "ros2")
LOCAL_HOSTS = ("local", "localhost", "127.0.0.1")


class LaunchError(ValueError):
    """A launch file that cannot be used; one line per problem."""

    def __init__(self, problems: list[str]):
        super().__init__("\n".join(problems))
        self.problems = problems


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", use_attribute_docstrings=True)


class RouterSpec(_Strict):
    listen: str = "tcp/127.0.0.1:7447"
    """Endpoint the router listens on, e.g. ``tcp/127.0.0.1:7447`` (``tls/...`` with a secure config)."""
    zenoh_config: str | None = None
    """The router's own Zenoh json5 file, e.g. a copy of ``deploy/zenoh/secure-router.json5``."""


class RestartSpec(_Strict):
    first_delay_s: float = Field(default=0.2, ge=0.0, le=0.5)
    """Delay before the first restart of a crashed service, s (at most 0.5)."""
    backoff: float = Field(default=2.0, ge=1.0, le=10.0)
    """Factor between successive restart delays."""
    max_delay_s: float = Field(default=10.0, gt=0.0, le=600.0)
    """Longest delay between restarts, s."""
    limit: int = Field(default=5, ge=0, le=1000)
    """Restarts per service before the stack gives up on it."""


class ServiceSpec(_Strict):
    service: Literal[tuple(REGISTRY)] | None = None  # type: ignore[valid-type]  (the registry's names)
    """A shipsim service by name."""
    command: list[str] | None = Field(default=None, min_length=1)
    """Any program instead of a shipsim service (argv)."""
    name: Id | None = None
    """Name in logs, services.json and liveliness (default: the service's name)."""
    args: list[str] = []
    """Extra command-line arguments."""
    vessels: list[Id] = []
    """autonomy: the vessels it pilots (``--vessel`` each)."""
    host: str = "local"
    """Where it runs: ``local`` (started here) or another host's name (started there, awaited here)."""
    restart: bool = True
    """Restart it when it crashes (local services); false: its crash stops the stack (exit 3)."""
    zenoh_config: str | None = None
    """Its Zenoh json5 file (``--zenoh-config``): on a secure network, a copy of
    ``deploy/zenoh/secure-client.json5`` with this service's identity."""
    process: Id | None = None
    """Compose it with the other entries of the same ``process`` in one local process of that
    name (``process = "sim"``); default: a process of its own."""

    @model_validator(mode="after")
    def _one_kind(self):
        if (self.service is None) == (self.command is None):
            raise ValueError("give exactly one of `service` (a shipsim service) or `command` (any program)")
        if self.command is not None and self.name is None:
            raise ValueError("a `command` entry needs a `name`")
        if self.vessels and self.service != "autonomy":
            raise ValueError("`vessels` is for an autonomy entry")
        if self.service == "clock" and self.name:
            raise ValueError("the clock has no `name`: it is always `clock`")
        if self.service == "autonomy" and not self.vessels:
            raise ValueError('an autonomy entry names the vessels it pilots: vessels = ["own"]')
        if self.process is not None and (self.service is None or self.service == "viewer"):
            raise ValueError("`process` composes shipsim services (not a `command`, not the viewer)")
        if self.process is not None and not self.local:
            raise ValueError("`process` is for local entries (an entry on another host runs there)")
        return self

    @property
    def label(self) -> str:
        return self.name or self.service or ""

    @property
    def local(self) -> bool:
        return self.host in LOCAL_HOSTS


class LaunchFile(_Strict):
    run: Id
    """Run id: every key is under ``shipsim/<run>/``."""
    mode: Literal["realtime", "lockstep"] = "realtime"
    """Clock mode passed to the services that take one."""
    out: str = "runs"
    """Folder of run folders (relative to the working directory)."""
    router: RouterSpec = RouterSpec()
    observer_config: str | None = None
    """The Zenoh json5 file ``shipsim up`` itself joins with to watch liveliness (on a secure
    network: an identity that may listen, e.g. ``operator``)."""
    restart: RestartSpec = RestartSpec()
    services: list[ServiceSpec] = Field(min_length=1)

    @model_validator(mode="after")
    def _unique(self):
        names = [s.label for s in self.services]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"service names must be unique (give `name`): {', '.join(dup)}")
        if "router" in names:
            raise ValueError("`router` is the stack's router; configure it under [router]")
        for process in {s.process for s in self.services if s.process}:
            group = [s for s in self.services if s.process == process]
            if process in names and not any(s.label == process for s in group):
                raise ValueError(f"process {process!r} has the name of another entry")
            kinds = [s.service for s in group]
            dup = sorted({k for k in kinds if kinds.count(k) > 1})
            if dup:
                raise ValueError(f"process {process!r} holds {', '.join(dup)} twice (one of each per process)")
            if len({s.zenoh_config for s in group}) > 1:
                raise ValueError(
                    f"process {process!r}: its entries name different zenoh_config files (one "
                    "process joins the network once)"
                )
        return self


def load(path: Path | str) -> LaunchFile:
    """Read and validate a launch file; :class:`LaunchError` with one line per problem."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise LaunchError([f"{path}: no such launch file"]) from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise LaunchError([f"{path}: not valid TOML ({exc})"]) from None
    except OSError as exc:
        raise LaunchError([f"{path}: cannot read ({exc.strerror or exc})"]) from None
    try:
        return LaunchFile.model_validate(doc)
    except ValidationError as err:
        raise LaunchError(validation_problems(err, str(path))) from None


def argv_of(spec: ServiceSpec, launch: LaunchFile, router: str, python: str) -> list[str]:
    """The command line of a local entry (``python`` is the interpreter to use)."""
    if spec.command is not None:
        return list(spec.command) + list(spec.args)
    argv = [python, "-m", SERVICES[spec.service], "--run", launch.run, "--connect", router]
    if spec.zenoh_config:
        argv += ["--zenoh-config", spec.zenoh_config]
    return argv + service_args(spec, launch)


def group_argv(process: str, specs: list[ServiceSpec], launch: LaunchFile, router: str, python: str) -> list[str]:
    """The command line of the process that composes the entries of ``process``."""
    argv = [python, "-m", "shipsim.deploy.group", "--run", launch.run, "--connect", router]
    if specs[0].zenoh_config:
        argv += ["--zenoh-config", specs[0].zenoh_config]
    for spec in specs:
        argv += ["--member", json.dumps([spec.service, *service_args(spec, launch)])]
    return argv


def service_args(spec: ServiceSpec, launch: LaunchFile) -> list[str]:
    """A shipsim service entry's own arguments (without ``--run`` and the Zenoh options)."""
    argv: list[str] = []
    if spec.name and spec.service not in ("clock",):
        argv += ["--name", spec.name]
    if spec.service in MODED:
        argv += ["--mode", launch.mode]
    for vid in spec.vessels:
        argv += ["--vessel", vid]
    if spec.service == "dynamics" and "--vessel" not in spec.args:
        argv.append("--from-world")  # the vessels of the world's Fleet
    return argv + list(spec.args)
