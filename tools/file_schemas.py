"""Writes (or, with --check, compares) the JSON schemas of phri's scenario and robot files.

    python tools/file_schemas.py          # docs/schema/scenario.schema.json, robot.schema.json
    python tools/file_schemas.py --check  # exit 1 when a committed schema is stale

The schemas describe the files' structure (tables, keys, types, defaults) for editors: a TOML
file starting with ``#:schema <url>`` gets completion and type checks in editors that read
JSON schemas (taplo, Even Better TOML). They are generated from the dataclasses the files are
read into (`phri.sim.config.Scenario`, `phri.io.robot.RobotConfig`) by pydantic's JSON schema
generator (the ``docs`` extra); the ranges and the checks across fields stay in
`phri.sim.validation`, which reads every file.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "schema"


def schemas() -> dict[str, dict]:
    """{file name: schema} of every file format phri documents."""
    from phri.io.robot import RobotConfig
    from phri.sim.config import Scenario
    from pydantic import TypeAdapter

    scenario = TypeAdapter(Scenario).json_schema()
    scenario["title"] = "phri scenario file"
    robot_def = TypeAdapter(RobotConfig).json_schema(ref_template="#/$defs/{model}")
    defs = robot_def.pop("$defs", {})
    robot = {
        "title": "phri robot description (TOML)",
        "type": "object",
        "properties": {"robot": {"$ref": "#/$defs/RobotConfig"}},
        "required": ["robot"],
        "$defs": {**defs, "RobotConfig": robot_def},
    }
    for s in (scenario, robot):
        s["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    return {"scenario.schema.json": scenario, "robot.schema.json": robot}


def render(schema: dict) -> str:
    return json.dumps(schema, indent=1, sort_keys=True, ensure_ascii=False) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="compare instead of writing")
    args = p.parse_args(argv)
    stale = []
    for name, schema in schemas().items():
        path = OUT / name
        text = render(schema)
        if args.check:
            if not path.exists() or path.read_text("utf-8") != text:
                stale.append(str(path.relative_to(ROOT)))
        else:
            OUT.mkdir(parents=True, exist_ok=True)
            path.write_text(text, "utf-8")
    if stale:
        print(f"stale: {', '.join(stale)}: run python tools/file_schemas.py", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
