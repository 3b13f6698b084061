"""The README's quoted tables and outputs are what their commands print now.

``docs/generate_tables.py`` holds one function per block between ``<!-- generated: NAME -->``
and ``<!-- end: NAME -->``; here every deterministic and fast block is generated again
and compared with the README, character for character (a table that went stale fails
this test; ``python docs/generate_tables.py`` rewrites them). Slow blocks are checked by
``--check --all``; measured blocks (timings) are never compared, but must say where and
when they were measured.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Rows that the README holds as the newest releases print them, and that the lowest
#: releases (.ci/lowest.txt: NumPy 1.26, SciPy 1.15) print otherwise on some CPUs: the
#: Franklin-Powell-Workman drive is a transfer function of degree 10, whose margins at a
#: trial bandwidth differ by up to 0.007 between the two (its automatic bandwidth 909 Hz
#: against 927 Hz, measured on an AMD EPYC core; an older machine gave 909 with both).
#: Under NumPy < 2 every other row of the block is still compared character for character.
ENV_SENSITIVE_ROWS = {"drives": ("(`fpw.toml`)",)}


def _generator():
    spec = importlib.util.spec_from_file_location("generate_tables", ROOT / "docs" / "generate_tables.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclass looks its module up
    spec.loader.exec_module(mod)
    return mod


gen = _generator()
FAST = [n for n, b in gen.BLOCKS.items() if b.kind == "fast"]


def test_every_block_is_in_the_readme_once_and_every_marker_has_a_block():
    have = gen.blocks_in(gen.README.read_text(encoding="utf-8"))
    assert set(have) == set(gen.BLOCKS), (sorted(set(gen.BLOCKS) - set(have)), sorted(set(have) - set(gen.BLOCKS)))
    assert len(FAST) >= 6


def _lowest_releases() -> bool:
    return bool(np.lib.NumpyVersion(np.__version__) < "2.0.0")


@pytest.mark.parametrize("name", FAST)
def test_the_readme_block_is_what_the_command_prints(name):
    if name in ENV_SENSITIVE_ROWS and _lowest_releases():
        keys = ENV_SENSITIVE_ROWS[name]

        def rows(text: str) -> list[str]:
            return [ln for ln in text.splitlines() if not any(k in ln for k in keys)]

        have = gen.blocks_in(gen.README.read_text(encoding="utf-8"))[name]
        now = gen.BLOCKS[name].make()
        assert sum(any(k in ln for k in keys) for ln in have.splitlines()) == len(keys)
        assert rows(have) == rows(now), f"README block {name!r} is stale; run: python docs/generate_tables.py {name}"
        return
    stale = gen.check([name])
    assert not stale, f"README block {name!r} is stale; run: python docs/generate_tables.py {name}\n{stale[name]}"


def test_measured_blocks_say_where_they_were_measured():
    have = gen.blocks_in(gen.README.read_text(encoding="utf-8"))
    for name, b in gen.BLOCKS.items():
        if b.kind == "measured":
            assert "measured on" in have[name] and "not checked by the tests" in have[name], name


def test_the_check_fails_on_a_changed_table():
    text = gen.README.read_text(encoding="utf-8")
    name = "design-error"
    body = gen.blocks_in(text)[name]
    assert not gen.check([name], text)
    changed = gen.replace(text, name, body.replace("sampling_hz", "sampling_khz"))
    assert name in gen.check([name], changed)
    assert "the README has no block" in gen.check([name], text.replace(f"generated: {name} ", "x "))[name]


def test_markers_are_parsed_strictly():
    with pytest.raises(ValueError, match="twice"):
        gen.blocks_in("<!-- generated: a -->\nx\n<!-- end: a -->\n<!-- generated: a -->\ny\n<!-- end: a -->\n")
    with pytest.raises(ValueError, match="without an end marker"):
        gen.blocks_in("<!-- generated: b -->\nx\n")
    assert gen.replace("<!-- generated: c -->\nold\n<!-- end: c -->\n", "c", "new") == \
        "<!-- generated: c -->\nnew\n<!-- end: c -->\n"
