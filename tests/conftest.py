"""Shared fixtures: paths to the shared reference files and an ngspice runner."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
DATA = Path(__file__).resolve().parent / "data"
DESIGNS = ROOT / "designs"
#: Verbatim copies of ../shared/reference/ngspice (slip_ac.cir, slip_mc.cir, slip_tran.cir,
#: make_pwl.py), so the suite means the same without ../shared; test_shared_reference_copies
#: checks they still equal the originals when ../shared is present.
REFERENCE_NGSPICE = DATA / "shared_reference"

HAVE_NGSPICE = shutil.which("ngspice") is not None
needs_ngspice = pytest.mark.skipif(not HAVE_NGSPICE, reason="ngspice is not installed")


@pytest.fixture
def shared() -> Path:
    if not SHARED.exists():
        pytest.skip("../shared is not present")
    return SHARED
