"""Zenoh session configuration: safe local defaults, or the user's json5 file.

May touch: zenoh (Config only), the environment (``ZENOH_CONFIG``), argparse.

Where the configuration comes from, first match wins:

1. ``--zenoh-config FILE`` (a json5 file in Zenoh's own format), used as written;
2. the ``ZENOH_CONFIG`` environment variable naming such a file;
3. shipsim's defaults: multicast scouting off, listen only on ``127.0.0.1`` (an ephemeral
   port for peers), connect to the explicit endpoints given (``--connect``).

``--zenoh-mode``, ``--listen`` and ``--connect`` override the same keys of 1 and 2 as well;
without ``--zenoh-mode`` a config file keeps its own mode (a ``secure-client.json5`` service
is a client), and without a file the service's default mode applies.
Nothing listens on ``0.0.0.0`` unless the user writes it.
"""

from __future__ import annotations

import argparse
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

MODES = ("peer", "client", "router")
DEFAULT_ROUTER_ENDPOINT = "tcp/127.0.0.1:7447"
#: Peers listen on an ephemeral loopback port so that other peers can link to them directly.
PEER_LISTEN = "tcp/127.0.0.1:0"


class ConfigError(ValueError):
    """A Zenoh configuration that cannot be used (bad file, bad mode, bad endpoint)."""


@dataclass
class BusConfig:
    """How one process joins the Zenoh network.

    Parameters
    ----------
    mode : {"peer", "client", "router"} or None
        Zenoh session mode; None: the config file's own (``peer`` without a file).
    connect : list of str
        Endpoints to connect to, e.g. ``tcp/127.0.0.1:7447``.
    listen : list of str or None
        Endpoints to listen on; None picks the default of the mode (peer: an ephemeral
        loopback port; client: none; router: the default router endpoint).
    config_file : str or None
        A Zenoh json5 file to start from instead of the defaults.
    """

    mode: str | None = "peer"
    connect: list[str] = field(default_factory=list)
    listen: list[str] | None = None
    config_file: str | None = None

    def __post_init__(self) -> None:
        if self.mode is not None and self.mode not in MODES:
            raise ConfigError(f"zenoh mode {self.mode!r} is not one of {', '.join(MODES)}")
        for ep in [*self.connect, *(self.listen or [])]:
            if not isinstance(ep, str) or "/" not in ep:
                raise ConfigError(f"endpoint {ep!r} is not of the form proto/host:port")

    @classmethod
    def joining(cls, connect: str | None, config_file: str | None = None) -> BusConfig:
        """A tool's session to ``connect``: with ``config_file`` (a secure identity, say) in
        that file's own mode, else a plain loopback peer. ``connect`` None: where the file
        connects (without a file: the default router endpoint)."""
        if config_file:
            return cls(mode=None, connect=[connect] if connect else [], config_file=config_file)
        return cls(connect=[connect or DEFAULT_ROUTER_ENDPOINT])

    def to_args(self) -> list[str]:
        """Command-line arguments that rebuild this configuration in a child process."""
        args = [] if self.mode is None else ["--zenoh-mode", self.mode]
        for ep in self.connect:
            args += ["--connect", ep]
        for ep in self.listen or []:
            args += ["--listen", ep]
        if self.config_file:
            args += ["--zenoh-config", self.config_file]
        return args

    def build(self) -> zenoh.Config:
        """The :class:`zenoh.Config` for this process."""
        source = self.config_file or os.environ.get("ZENOH_CONFIG")
        if source:
            path = Path(source)
            if not path.is_file():
                raise ConfigError(f"zenoh config file {source} does not exist")
            try:
                conf = zenoh.Config.from_file(str(path))
            except Exception as exc:
                raise ConfigError(f"zenoh config file {source}: {exc}") from None
        else:
            conf = zenoh.Config()
            _insert(conf, "scouting/multicast/enabled", False)
        if self.mode is not None or not source:
            _insert(conf, "mode", self.mode or "peer")
        listen = self.listen
        if listen is None and not source:
            listen = {"peer": [PEER_LISTEN], "client": [], "router": [DEFAULT_ROUTER_ENDPOINT]}[self.mode or "peer"]
        if listen is not None:
            _insert(conf, "listen/endpoints", list(listen))
        if self.connect or not source:
            _insert(conf, "connect/endpoints", list(self.connect))
        return conf


def file_endpoints(config_file: str) -> list[str]:
    """The ``connect/endpoints`` of a Zenoh json5 file (an empty list if it names none).

    Raises
    ------
    ConfigError
        If the file does not exist or Zenoh cannot read it.
    """
    if not Path(config_file).is_file():
        raise ConfigError(f"zenoh config file {config_file} does not exist")
    try:
        endpoints = json.loads(zenoh.Config.from_file(str(config_file)).get_json("connect/endpoints"))
    except Exception as exc:
        raise ConfigError(f"zenoh config file {config_file}: {exc}") from None
    if isinstance(endpoints, dict):  # a per-mode value: {router: [...], peer: [...], client: [...]}
        endpoints = [e for v in endpoints.values() for e in (v if isinstance(v, list) else [v])]
    return [str(e) for e in endpoints] if isinstance(endpoints, list) else []


def _insert(conf: zenoh.Config, key: str, value) -> None:
    try:
        conf.insert_json5(key, json.dumps(value))
    except Exception as exc:
        raise ConfigError(f"zenoh config {key} = {value!r}: {exc}") from None


def add_bus_arguments(parser: argparse.ArgumentParser, *, default_mode: str = "peer") -> None:
    """Add ``--zenoh-mode --connect --listen --zenoh-config`` to a service's argument parser."""
    g = parser.add_argument_group("zenoh")
    g.add_argument(
        "--zenoh-mode",
        choices=MODES,
        default=None,
        help=f"zenoh session mode (default: the config file's, else {default_mode})",
    )
    parser.set_defaults(zenoh_default_mode=default_mode)
    g.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help=f"endpoint to connect to, repeatable (e.g. {DEFAULT_ROUTER_ENDPOINT})",
    )
    g.add_argument(
        "--listen",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="endpoint to listen on, repeatable (default: loopback only)",
    )
    g.add_argument(
        "--zenoh-config",
        metavar="FILE",
        default=None,
        help="zenoh json5 config file (default: $ZENOH_CONFIG, else loopback-only defaults)",
    )


def bus_config_from_args(args: argparse.Namespace) -> BusConfig:
    """The :class:`BusConfig` described by :func:`add_bus_arguments` options."""
    from_file = args.zenoh_config or os.environ.get("ZENOH_CONFIG")
    mode = args.zenoh_mode or (None if from_file else getattr(args, "zenoh_default_mode", "peer"))
    return BusConfig(mode=mode, connect=list(args.connect), listen=args.listen, config_file=args.zenoh_config)
