"""Regenerate the ngspice reference outputs of tests/data/tran (see README.md here).

Run from the repository root: ``python tests/data/tran/make_reference.py``.  Needs ngspice
(Debian's ngspice 39 made the checked-in files).  Each deck is the netlist as circuitlab
writes it (``Circuit.to_spice()``: library op-amp subcircuits appended) plus a control block.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[2]))

from circuitlab.netlist.circuit import Circuit  # noqa: E402

#: name -> (stop, step, method, output grid points, nodes)
TRANSIENTS = {
    "slip_chain": (0.8, 10e-6, "trap", 8001, ["env", "out"]),
    "rectifier_rc": (60e-3, 20e-6, "trap", 3001, ["out"]),
    "clipper": (3e-3, 1e-6, "trap", 3001, ["out"]),
    "bridge": (40e-3, 10e-6, "trap", 4001, ["p", "n"]),
    "zener_clamp": (4e-3, 2e-6, "trap", 2001, ["out"]),
    "tl074_clip": (3e-3, 1e-6, "trap", 3001, ["out"]),
    "tl074_slew": (80e-6, 0.05e-6, "gear", 4001, ["out"]),
}
OPERATING_POINTS = ("dc_diodes", "dc_precision_rectifier")
TIGHT = ".options reltol=1e-9 vntol=1e-12 abstol=1e-18"


def run_ngspice(deck: str, folder: Path) -> str:
    path = folder / "deck.cir"
    path.write_text(deck)
    done = subprocess.run(["ngspice", "-b", "-n", str(path)], capture_output=True, text=True,
                          timeout=600)
    if done.returncode:
        raise SystemExit(f"ngspice failed:\n{done.stdout}\n{done.stderr}")
    return done.stdout


def deck(circuit: Circuit, lines: list[str]) -> str:
    text = circuit.to_spice()
    assert text.rstrip().endswith(".end")
    return text.rstrip()[: -len(".end")] + "\n".join(lines) + "\n.end\n"


def transient_reference(name: str, folder: Path) -> None:
    stop, step, method, points, nodes = TRANSIENTS[name]
    circuit = Circuit.from_spice(HERE / f"{name}.cir")
    out = folder / "tran.txt"
    vectors = " ".join(f"v({n})" for n in nodes)
    lines = [f".options method={method}", ".control", "set wr_singlescale", "set numdgt=15",
             f"tran {step:.12g} {stop:.12g}", f"wrdata {out} {vectors}", "quit", ".endc"]
    run_ngspice(deck(circuit, lines), folder)
    data = np.loadtxt(out)
    grid = np.linspace(0.0, stop, points)
    columns = [grid] + [np.interp(grid, data[:, 0], data[:, k + 1]) for k in range(len(nodes))]
    header = "time_s " + " ".join(f"v({n})" for n in nodes)
    np.savetxt(HERE / f"{name}.ngspice.txt", np.column_stack(columns), fmt="%.10g", header=header,
               comments="")
    print(f"{name}: {data.shape[0]} ngspice points -> {points} grid points")


def operating_point_reference(name: str, folder: Path) -> dict[str, float]:
    circuit = Circuit.from_spice(HERE / f"{name}.cir")
    flat = circuit.flatten()
    lines = [TIGHT, ".control", "set numdgt=15", "op"]
    lines += [f"print v({node})" for node in flat.nodes]
    lines += ["quit", ".endc"]
    output = run_ngspice(deck(circuit, lines), folder)
    values: dict[str, float] = {}
    for line in output.splitlines():
        if line.strip().lower().startswith("v(") and "=" in line:
            key, _, number = line.partition("=")
            values[key.strip().lower()[2:-1]] = float(number)
    missing = [n for n in flat.nodes if n.lower() not in values]
    if missing:
        raise SystemExit(f"{name}: ngspice printed no value for {missing}")
    return values


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name in TRANSIENTS:
            transient_reference(name, folder)
        reference = {name: operating_point_reference(name, folder) for name in OPERATING_POINTS}
    (HERE / "dc_reference.json").write_text(json.dumps(reference, indent=1, sort_keys=True) + "\n")
    version = subprocess.run(["ngspice", "-v"], capture_output=True, text=True).stdout
    print(" ".join(version.split()[:4]))


if __name__ == "__main__":
    main()
