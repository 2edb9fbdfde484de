"""Paths and facts the tests share, importable from any folder of tests/.

Each path is computed from this module's own location (tests/), so ``from support
import DATA`` means the same in tests/netlist/ and in tests/. Fixtures live in
conftest.py; ngspice-only tests carry ``@pytest.mark.needs_ngspice``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
DATA = Path(__file__).resolve().parent / "data"
DESIGNS = ROOT / "designs"
#: Verbatim copies of ../shared/reference/ngspice (slip_ac.cir, slip_mc.cir, slip_tran.cir,
#: make_pwl.py), so the suite means the same without ../shared; test_shared_reference_copies
#: checks they still equal the originals when ../shared is present.
REFERENCE_NGSPICE = DATA / "shared_reference"
HAVE_NGSPICE = shutil.which("ngspice") is not None


def assert_export_contract(result, tmp_path: Path, *, plot: bool = True) -> None:
    """The export vocabulary every result shares (docs/architecture.md, "Result export vocabulary").

    ``to_dict`` is strict JSON; ``plot`` returns a Figure with axes; ``to_dataframe`` has the
    CSV's columns, or without pandas raises a one-line error naming it; ``to_csv`` refuses to
    overwrite an input and leaves it as it was.
    """
    import csv
    import io
    import json

    import pytest

    from circuitlab.errors import AnalysisError, CircuitlabError

    data = result.to_dict()
    assert json.loads(json.dumps(data, allow_nan=False)) == data
    if plot:
        from matplotlib.figure import Figure

        figure = result.plot()
        assert isinstance(figure, Figure) and figure.axes
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(AnalysisError) as error:
            result.to_dataframe()
        assert "pandas" in str(error.value) and "\n" not in str(error.value)
    else:
        assert list(result.to_dataframe().columns) == next(csv.reader(io.StringIO(result.to_csv())))
    source = tmp_path / "in.csv"
    source.write_text("x\n")
    with pytest.raises(CircuitlabError):
        result.to_csv(source, inputs=[source])
    assert source.read_text() == "x\n"
