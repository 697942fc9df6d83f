"""Checks the ctypes mirror of StairEvent against the Rust type.

Usage: python check_layout.py LAYOUT_JSON   (the output of `dimrad layout`)
"""

import ctypes
import json
import sys

from stair_event import LAYOUT_VERSION, StairEvent, leaf_fields


def main() -> int:
    with open(sys.argv[1], encoding="utf-8") as file:
        rust = json.load(file)
    mirror = [
        {"name": name, "offset": offset, "size": size}
        for name, offset, size in leaf_fields(StairEvent)
    ]
    expected = [
        {"name": f["name"], "offset": f["offset"], "size": f["size"]} for f in rust["fields"]
    ]
    problems = []
    if rust["type_name"] != StairEvent.type_name():
        problems.append(f"type name {rust['type_name']} != {StairEvent.type_name()}")
    if rust["layout_version"] != LAYOUT_VERSION:
        problems.append(f"layout version {rust['layout_version']} != {LAYOUT_VERSION}")
    if rust["size"] != ctypes.sizeof(StairEvent):
        problems.append(f"size {rust['size']} != {ctypes.sizeof(StairEvent)}")
    if rust["alignment"] != ctypes.alignment(StairEvent):
        problems.append(f"alignment {rust['alignment']} != {ctypes.alignment(StairEvent)}")
    if mirror != expected:
        for rust_field, mirror_field in zip(expected, mirror):
            if rust_field != mirror_field:
                problems.append(f"first differing field: Rust {rust_field}, Python {mirror_field}")
                break
        if len(mirror) != len(expected):
            problems.append(f"{len(expected)} fields in Rust, {len(mirror)} in Python")
    for problem in problems:
        print(f"layout mismatch: {problem}", file=sys.stderr)
    if not problems:
        print(f"StairEvent mirror matches: {len(mirror)} fields, {rust['size']} bytes")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
