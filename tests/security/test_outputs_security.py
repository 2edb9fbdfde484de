"""Outputs land only where they are asked to, as regular files, and never half-written.

Causes (each measured on the code before these checks): ``report -o DIR`` replaced files in
any existing folder (``-o .`` too); a FIFO or ``/dev/null`` given as ``-o`` was replaced by a
regular file; ``slip-compare --netlist d/x.cir -o d`` wrote nine files next to the netlist;
``ac`` wrote into a design folder when given the netlist rather than the design; ``sweep -o
ok.csv --plot nofolder/x.png`` wrote the CSV before refusing the plot; SIGTERM during a write
left the hidden temporary file; numba wrote its cache into the package's ``__pycache__``.
"""

from __future__ import annotations

import ast
import contextlib
import glob
import io
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from circuitlab.cli.main import main
from circuitlab.errors import CircuitlabError
from circuitlab.io.files import (
    OUTPUT_MARKER,
    PACKAGE_FOLDER,
    check_output,
    check_output_folder,
    is_fresh_folder,
    mark_output_folder,
)

ROOT = Path(__file__).resolve().parents[2]
DESIGNS = ROOT / "designs"
RC = "rc\nV1 in 0 dc 1 ac 1\nR1 in out 1k\nC1 out 0 1u\n.end\n"


def run_main(argv: list[str], cwd: Path) -> tuple[int, str]:
    err = io.StringIO()
    previous = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            try:
                status = main(argv)
            except SystemExit as stop:
                status = stop.code
    finally:
        os.chdir(previous)
    return status, err.getvalue()


def refused(status: int, stderr: str, *mentions: str) -> str:
    lines = [line for line in stderr.splitlines() if ": error: " in line]
    assert status == 2 and len(lines) == 1 and "Traceback" not in stderr, stderr
    for text in mentions:
        assert text in lines[0], lines[0]
    return lines[0]


def tree(root: Path) -> dict[str, tuple[str, bytes]]:
    """Every entry under ``root``: its kind and, for regular files, its bytes."""
    found = {}
    for path in sorted(root.rglob("*")):
        kind = "fifo" if path.is_fifo() else "dir" if path.is_dir() else "file"
        found[str(path.relative_to(root))] = (kind, path.read_bytes() if kind == "file" else b"")
    return found


@pytest.fixture
def place(tmp_path: Path) -> Path:
    """A copy of the accelerometer design (small and fast), an RC netlist and a FIFO."""
    shutil.copytree(DESIGNS / "accelerometer_rc", tmp_path / "acc")
    (tmp_path / "rc.cir").write_text(RC)
    os.mkfifo(tmp_path / "pipe")
    return tmp_path


# ------------------------------------------------------------------ report -o / slip-compare -o
@pytest.mark.parametrize("argv", [
    ["report", "acc", "-o", "existing", "-q"],
    ["report", "acc", "-o", ".", "-q"],
    ["slip-compare", "-o", "existing", "--trials", "1"],
    ["slip-compare", "-o", ".", "--trials", "1"],
])
def test_an_existing_folder_circuitlab_did_not_create_is_refused(place: Path, argv) -> None:
    (place / "existing").mkdir()
    (place / "existing" / "report.html").write_text("mine\n")
    before = tree(place)
    status, stderr = run_main(argv, place)
    refused(status, stderr, "circuitlab did not create it", "--force")
    assert tree(place) == before


@pytest.mark.parametrize("argv", [
    ["report", "acc", "-o", "acc", "-q"],
    ["report", "acc", "-o", "acc/sub/report", "-q", "--force"],
    ["slip-compare", "--netlist", "acc/accelerometer_rc.cir", "-o", "acc/out", "--force"],
])
def test_an_output_folder_inside_a_design_folder_is_refused_even_with_force(place: Path, argv) -> None:
    (place / "acc" / "sub").mkdir()
    before = tree(place)
    status, stderr = run_main(argv, place)
    refused(status, stderr, "design folder")
    assert tree(place) == before


def test_slip_compare_never_writes_into_its_netlist_folder(place: Path) -> None:
    (place / "plain").mkdir()
    shutil.copy(DESIGNS / "slip_stage" / "slip_stage.cir", place / "plain" / "stage.cir")
    shutil.copytree(DESIGNS / "lib", place / "lib")
    before = tree(place)
    status, stderr = run_main(["slip-compare", "--netlist", "plain/stage.cir", "-o", "plain",
                               "--force"], place)
    refused(status, stderr, "folder of the input file")
    assert tree(place) == before


def test_a_special_file_is_no_output_folder(place: Path) -> None:
    status, stderr = run_main(["report", "acc", "-o", "pipe", "-q"], place)
    refused(status, stderr, "named pipe", "not a folder")
    assert (place / "pipe").is_fifo()


def test_output_folder_rules(tmp_path: Path) -> None:
    fresh = tmp_path / "new"
    assert is_fresh_folder(fresh) and check_output_folder(fresh) == fresh.resolve()
    fresh.mkdir()
    assert is_fresh_folder(fresh)
    (fresh / "a.csv").write_text("1\n")
    assert not is_fresh_folder(fresh)
    with pytest.raises(CircuitlabError, match="did not create"):
        check_output_folder(fresh)
    assert check_output_folder(fresh, force=True) == fresh.resolve()
    mark_output_folder(fresh, command="report")
    assert (fresh / OUTPUT_MARKER).read_text().startswith("written by circuitlab report")
    assert check_output_folder(fresh) == fresh.resolve()  # circuitlab's folder: written again
    assert mark_output_folder(tmp_path / "never", command="report") is None
    with pytest.raises(CircuitlabError, match="does not exist"):
        check_output_folder(tmp_path / "missing" / "report")
    with pytest.raises(CircuitlabError, match="circuitlab package"):
        check_output_folder(PACKAGE_FOLDER / "report", force=True)


@pytest.mark.slow
def test_report_marks_the_folder_it_creates_and_writes_it_again(place: Path) -> None:
    argv = ["report", "acc", "-o", "out", "-q", "--no-transient", "--no-svg"]
    status, stderr = run_main(argv, place)
    assert status == 0, stderr
    assert (place / "out" / OUTPUT_MARKER).is_file() and (place / "out" / "report.html").is_file()
    status, stderr = run_main(argv, place)  # its own folder: no --force needed
    assert status == 0, stderr


# ------------------------------------------------------------------ files: special, protected, early
FILE_COMMANDS = {
    "ac": ["ac", "rc.cir", "--node", "out", "--ppd", "2", "-o", "{}"],
    "tran": ["tran", "rc.cir", "--stop", "1m", "--step", "0.1m", "-o", "{}"],
    "dc": ["dc", "rc.cir", "--sweep", "V1=0:1:3", "-o", "{}"],
    "mc": ["mc", "rc.cir", "--node", "out", "--freq", "100", "--tol", "R*=1%", "--n", "10", "-o", "{}"],
    "sweep": ["sweep", "rc.cir", "--node", "out", "--param", "R1=1k:2k:2", "-o", "{}"],
    "sweep-plot": ["sweep", "rc.cir", "--node", "out", "--param", "R1=1k:2k:2", "--plot", "{}"],
    "check": ["check", "acc", "-o", "{}"],
    "explore": ["explore", "highpass", "--fc", "1k", "--c", "10n", "--csv", "{}"],
}


@pytest.mark.parametrize("name", sorted(FILE_COMMANDS))
@pytest.mark.parametrize("target, kind", [("pipe", "named pipe"), ("/dev/null", "character device"),
                                          ("acc", "folder"), ("newfolder/", "folder")])
def test_special_files_are_refused_as_outputs(place: Path, name: str, target: str, kind: str) -> None:
    argv = [word.replace("{}", target) for word in FILE_COMMANDS[name]]
    before = tree(place)
    status, stderr = run_main(argv, place)
    refused(status, stderr, kind)
    assert tree(place) == before and (place / "pipe").is_fifo()


@pytest.mark.parametrize("name", ["ac", "tran", "dc", "sweep"])
def test_nothing_is_written_into_a_design_folder_or_the_package(place: Path, name: str) -> None:
    for target, mention in (("acc/out.csv", "design folder"), ("acc/deeper/../out.csv", "design folder"),
                            (str(PACKAGE_FOLDER / "out.csv"), "circuitlab package")):
        argv = [word.replace("{}", target) for word in FILE_COMMANDS[name]]
        before = tree(place)
        status, stderr = run_main(argv, place)
        refused(status, stderr, mention)
        assert tree(place) == before
    assert not (PACKAGE_FOLDER / "out.csv").exists()


def test_every_refusal_comes_before_the_first_output_byte(place: Path) -> None:
    # Cause: sweep wrote its CSV, then refused the --plot path whose folder does not exist.
    for argv in (["sweep", "rc.cir", "--node", "out", "--param", "R1=1k:2k:2", "-o", "ok.csv",
                  "--plot", "nofolder/x.png"],
                 ["sweep", "rc.cir", "--node", "out", "--param", "R1=1k:2k:2", "-o", "ok.csv",
                  "--plot", "pipe"]):
        before = tree(place)
        status, stderr = run_main(argv, place)
        refused(status, stderr)
        assert tree(place) == before


def test_a_read_only_folder_is_refused_before_work(place: Path) -> None:
    locked = place / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.access(locked, os.W_OK):
            pytest.skip("running as a user who may write anywhere")
        status, stderr = run_main(FILE_COMMANDS["ac"][:-1] + ["locked/out.csv"], place)
        refused(status, stderr, "cannot be written")
    finally:
        locked.chmod(0o700)


def test_check_output_names_the_kind(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "fifo")
    with pytest.raises(CircuitlabError, match="named pipe"):
        check_output(tmp_path / "fifo")
    with pytest.raises(CircuitlabError, match="design folder"):
        (tmp_path / "d").mkdir()
        (tmp_path / "d" / "design.toml").write_text("")
        check_output(tmp_path / "d" / "x" / "y.csv")
    assert check_output(tmp_path / "fine.csv") == tmp_path / "fine.csv"


# ------------------------------------------------------------------ interrupted writes
SLOW_WRITER = """\
import os, time
os.fsync = lambda descriptor: time.sleep(60)  # a slow disk: the temporary file exists for a minute
from circuitlab.cli.main import main
raise SystemExit(main(["ac", "rc.cir", "--node", "out", "--ppd", "2", "-o", "out.csv"]))
"""


@pytest.mark.parametrize("signal_number, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
@pytest.mark.parametrize("existing", [False, True])
def test_an_interrupted_write_leaves_no_temporary_file(tmp_path: Path, signal_number, status,
                                                       existing) -> None:
    (tmp_path / "rc.cir").write_text(RC)
    if existing:
        (tmp_path / "out.csv").write_text("previous\n")
    environment = dict(os.environ, PYTHONPATH=str(ROOT))
    process = subprocess.Popen([sys.executable, "-c", SLOW_WRITER], cwd=tmp_path, env=environment,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while not glob.glob(str(tmp_path / ".out.csv.*.tmp")):
            assert process.poll() is None and time.monotonic() < deadline, "no temporary file appeared"
            time.sleep(0.01)
        process.send_signal(signal_number)
        assert process.wait(60) == status
    finally:
        process.kill()
        process.wait()
    assert sorted(p.name for p in tmp_path.iterdir()) == (["out.csv", "rc.cir"] if existing else ["rc.cir"])
    if existing:
        assert (tmp_path / "out.csv").read_text() == "previous\n"


# ------------------------------------------------------------------ numba's cache
NUMBA_MODULES = ["circuitlab.analysis.csv_kernel", "circuitlab.analysis.sparse_kernel",
                 "circuitlab.analysis.tran_kernel",
                 "circuitlab.dsp._kernels", "circuitlab.dsp.envelope", "circuitlab.tolerance.device_batch"]
CACHE_PATHS = f"""\
import numba
for name in {NUMBA_MODULES!r}:
    module = __import__(name, fromlist=["_"])
    for value in vars(module).values():
        cache = getattr(value, "_cache", None)
        if isinstance(value, numba.core.dispatcher.Dispatcher) and hasattr(cache, "_cache_path"):
            print(cache._cache_path)
"""


def test_every_numba_module_configures_the_cache_before_importing_numba() -> None:
    users = []
    for path in sorted(PACKAGE_FOLDER.rglob("*.py")):
        tree_ = ast.parse(path.read_text(encoding="utf-8"))
        order = [node for node in ast.walk(tree_) if isinstance(node, (ast.Import, ast.ImportFrom))]
        names = [(node.lineno, alias.name if isinstance(node, ast.Import) else node.module or "")
                 for node in order for alias in getattr(node, "names", [])]
        numba_lines = [line for line, name in names if name.split(".")[0] == "numba"]
        if not numba_lines:
            continue
        users.append(path.relative_to(PACKAGE_FOLDER.parent).with_suffix("").as_posix().replace("/", "."))
        setup = [line for line, name in names if name == "circuitlab.analysis.jit_cache"]
        assert setup and min(setup) < min(numba_lines), f"{path}: import circuitlab.analysis.jit_cache first"
    assert sorted(users) == sorted(NUMBA_MODULES)


@pytest.mark.slow
@pytest.mark.parametrize("chosen", [False, True])
def test_numba_caches_in_the_user_cache_folder(tmp_path: Path, chosen: bool) -> None:
    environment = {key: value for key, value in os.environ.items()
                   if key not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME")}
    environment.update(HOME=str(tmp_path / "home"), PYTHONPATH=str(ROOT))
    expected = tmp_path / "home" / ".cache" / "circuitlab" / "numba"
    if chosen:
        environment["NUMBA_CACHE_DIR"] = str(tmp_path / "chosen")
        expected = tmp_path / "chosen"
    completed = subprocess.run([sys.executable, "-c", CACHE_PATHS], env=environment, cwd=tmp_path,
                               capture_output=True, text=True, timeout=300)
    assert completed.returncode == 0, completed.stderr
    paths = completed.stdout.split()
    assert len(paths) > 10
    for path in paths:
        assert Path(path).is_relative_to(expected), path
        assert not Path(path).is_relative_to(PACKAGE_FOLDER), path
