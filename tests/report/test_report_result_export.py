""":class:`ReportResult` exports like every result: ``to_dict`` is strict JSON naming the files written.

The report of ``designs/accelerometer_rc``: every path in the dictionary is a file the build
wrote (the HTML among them), and each figure's PNG and SVG exist.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from support import DESIGNS
from circuitlab.report.build import build_report


@pytest.mark.slow  # builds a whole report (about 9 s of CPU)
def test_to_dict_names_the_written_files(tmp_path):
    result = build_report(DESIGNS / "accelerometer_rc", tmp_path / "out")
    data = result.to_dict()
    assert json.loads(json.dumps(data, allow_nan=False)) == data
    assert data["html"] in data["files"] and Path(data["html"]).is_file()
    assert all(Path(path).is_file() for path in data["files"])
    assert data["figures"] and all(Path(entry["png"]).is_file() and Path(entry["svg"]).is_file()
                                   for entry in data["figures"].values())
    assert data["seconds"] > 0 and Path(data["folder"]) == tmp_path / "out"
