"""``shipsim schema --out DIR``: the JSON Schema of every message and of scenario files."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from shipsim.common.exit_status import ExitStatus

from ._util import error

HELP = "write the JSON Schema of every message and of scenario files"
DESCRIPTION = (
    "Write one JSON Schema file per message (for users of other languages) and one for the scenario file format."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder to write into (created)")


def run(args: argparse.Namespace) -> int:
    from shipsim.common.schema import write_schemas
    from shipsim.services.world.scenario import json_schema

    try:
        paths = write_schemas(args.out)
        path = args.out / "shipsim.ScenarioFile.schema.json"
        path.write_text(json.dumps(json_schema(), indent=2) + "\n")
    except OSError as exc:
        return error("schema", f"cannot write {exc.filename}: {exc.strerror or exc}")
    for p in [*paths, path]:
        print(p)
    return ExitStatus.OK
