"""Where the tests find the command-line tool they compare with."""

import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def cli_binary():
    """The binary: $SHEARFREE_BIN, else target/release or target/debug."""
    env = os.environ.get("SHEARFREE_BIN")
    if env:
        return env
    for profile in ("release", "debug"):
        p = ROOT / "target" / profile / "shearfree"
        if p.exists():
            return str(p)
    pytest.skip("no shearfree binary: build it with `cargo build --release` or set SHEARFREE_BIN")
