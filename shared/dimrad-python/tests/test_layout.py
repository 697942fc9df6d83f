"""The ctypes mirror matches the Rust StairEvent field for field."""

import copy
import json
import subprocess

from dimrad.layout import layout_problems


def rust_layout(dimrad_bin) -> dict:
    output = subprocess.run(
        [str(dimrad_bin / "dimrad"), "layout"], check=True, capture_output=True, text=True
    )
    return json.loads(output.stdout)


def test_the_mirror_matches_the_rust_layout(dimrad_bin):
    assert layout_problems(rust_layout(dimrad_bin)) == []


def test_a_moved_field_is_found(dimrad_bin):
    rust = rust_layout(dimrad_bin)
    moved = copy.deepcopy(rust)
    moved["fields"][3]["offset"] += 4
    moved["size"] += 8
    problems = layout_problems(moved)
    assert any("first differing field" in problem for problem in problems), problems
    assert any("size" in problem for problem in problems), problems
