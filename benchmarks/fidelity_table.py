"""Write docs/fidelity.md: every thesis figure in scope, the toolkit's figure, and whether it is reproduced.

Cheap figures are computed here from the toolkit (the slip stage's corners,
the 497 Hz RC, Table 2.2.1, the Rw ranking per calibration row, tilt, the
199 Hz refusal); the slip tables are read from the recorded output of
``benchmarks/reproduce_slip.py`` (``benchmarks/results/slip_reproduction.json``,
about 5 minutes to regenerate); the pitch estimation (§3.5) and grasp
simulation (§4.4.4) rows point to docs/pitch.md and docs/grasp.md and quote
their "Fidelity:" line when those documents have one.  Run::

    python benchmarks/fidelity_table.py            # writes docs/fidelity.md
    python benchmarks/fidelity_table.py --check    # exit 1 if docs/fidelity.md is stale
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

RECORD = ROOT / "benchmarks" / "results" / "slip_reproduction.json"
REPRODUCED, NOT_REPRODUCED, NO_DATA, PARTLY = ("reproduced", "not reproduced", "not reproducible (no data)",
                                               "partly reproduced")


def _row(figure: str, thesis: str, toolkit: str, command: str, status: str, reason: str) -> dict:
    return dict(figure=figure, thesis=thesis, toolkit=toolkit, command=command, status=status, reason=reason)


def slip_stage_rows() -> list[dict]:
    from circuitlab.dsp.blocks import slip_stage

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ideal = slip_stage().block  # TL074 model: its closed-loop poles sit at 44 kHz and 3 MHz
    sections = [s for s in ideal.pole_sections() if s["f_hz"] < 5e3]
    real = min(sections, key=lambda s: abs(s["f_hz"] - 1060.0))
    pair = min(sections, key=lambda s: abs(s["f_hz"] - 670.0))
    gain = ideal.passband_gain()  # with the TL074's finite loop gain
    ok_fc1 = abs(real["f_hz"] / 1060.0 - 1) < 0.01
    ok_fc2 = abs(pair["f_hz"] / 670.0 - 1) < 0.01
    ok_zeta = abs(pair["zeta"] - 0.5) < 0.01
    netlist = "designs/slip_stage/slip_stage.cir"
    command = f"circuitlab c2d {netlist} --node out --fs 100000 --band 1:10000"
    return [
        _row("slip stage f_c1 (eq. 4.17)", "1.06 kHz", f"{real['f_hz']:.1f} Hz", command,
             REPRODUCED if ok_fc1 else NOT_REPRODUCED,
             "R1 = 15 k, C1 = 10 n; the resistor values are derived from the corners with C = 10 nF; "
             "the thesis prints only C1 = C2 = C3 = 0.01 uF and the corners"),
        _row("slip stage f_c2 (eq. 4.18)", "0.67 kHz", f"{pair['f_hz']:.1f} Hz", command,
             REPRODUCED if ok_fc2 else NOT_REPRODUCED,
             "R2 = 12 k, R3 = 47 k derived from f_c2 and zeta (E12 values), not printed in the thesis"),
        _row("slip stage zeta (eq. 4.19)", "0.5", f"{pair['zeta']:.3f}", command,
             REPRODUCED if ok_zeta else NOT_REPRODUCED, "sqrt(R2/R3) with the derived E12 values"),
        _row("slip stage gain G (eq. 4.16)", "1 + R5/R4 = 66.7", f"{gain:.1f} V/V pass band",
             command, PARTLY,
             "R4 = 1.5 k, R5 = 100 k (derived) give R5/R4 = 66.7 and 1 + R5/R4 = 67.7: eq. 4.16's 66.7 is "
             "R5/R4, not 1 + R5/R4"),
    ]


def rc_row() -> dict:
    from circuitlab.dsp.blocks import analog_block

    block = analog_block(str(ROOT / "designs" / "accelerometer_rc" / "accelerometer_rc.cir"), "out")
    corner = block.corners_hz()[0]  # the pole (the -3.0 dB crossing is 0.2 % lower)
    return _row("accelerometer anti-alias RC (§2.3.4)", "1/(2 pi 32k 10n) = 497 Hz", f"{corner:.1f} Hz",
                "circuitlab c2d designs/accelerometer_rc/accelerometer_rc.cir --node out --fs 2000",
                REPRODUCED if abs(corner - 497.4) < 0.5 else NOT_REPRODUCED,
                "and it gives only 7.0 dB at the 1 kHz Nyquist frequency (docs/designs.md)")


def table_2_2_1_rows() -> list[dict]:
    from circuitlab.explore.rw import BridgeLaw, explore_rw
    from circuitlab.sensors.fsr import table_2_2_1_agreement

    agreement = table_2_2_1_agreement()
    within = [a for a in agreement if abs(a.absolute_error) <= 0.0054]
    worst = max(agreement, key=lambda a: abs(a.relative_error))
    rows = [_row("Table 2.2.1 S_mean (8 rows)", "published V/N per row",
                 f"{len(within)} of 8 within the table's rounding; worst {worst.row.object} {worst.row.sensor} "
                 f"{worst.s_mean:.3f} vs {worst.row.s_mean:.2f} V/N ({100 * worst.relative_error:+.0f} %)",
                 "python -c \"from circuitlab.sensors.fsr import table_2_2_1_agreement as t; print(t())\"",
                 PARTLY, "the thesis does not define S_mean; the secant over 0.2-8 N is used, no definition "
                         "matches all rows (docs/sensors.md)")]
    ranks = []
    for a in agreement:
        law = BridgeLaw.from_table_row(a.row.object, a.row.sensor)
        exploration = explore_rw(series="E24", law=law)
        rank = next(c.rank for c in exploration.candidates if abs(c.rw - 2200.0) < 1e-6)
        ranks.append((f"{a.row.object} {a.row.sensor}", rank, len(exploration.candidates)))
    top = [name for name, rank, _ in ranks if rank <= 2]
    rows.append(_row("Rw = 2.2 k as the trade-off (Fig. 2.10)", "best sensitivity/resolution trade-off",
                     "rank of 2.2 k in E24 per Table 2.2.1 row: "
                     + ", ".join(f"{name} {rank}" for name, rank, _ in ranks),
                     "circuitlab explore rw --series E24 --row 'tripod (human)/thumb'",
                     PARTLY,
                     f"holds (rank <= 2) for {len(top)} of 8 calibration rows ({'; '.join(top)}), the default "
                     "row among them; with the other rows' constants other values win (span figure of merit)"))
    return rows


def tilt_row() -> dict:
    import numpy as np

    from circuitlab.sensors import accelerometer as acc

    rng = np.random.default_rng(0)
    worst = 0.0
    # X-Y-Z: roll is four-quadrant, pitch within +-90 deg; Y-X-Z the other way round
    for order, (pitch_span, roll_span) in (("xyz", (1.4, 3.0)), ("yxz", (3.0, 1.4))):
        pitch = rng.uniform(-pitch_span, pitch_span, 1000)
        roll = rng.uniform(-roll_span, roll_span, 1000)
        g = acc.gravity_from_angles(pitch, roll, order=order)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            angles = acc.pitch_roll(g[:, 0], g[:, 1], g[:, 2], order=order)
        regular = ~np.asarray(angles.singular)
        worst = max(worst, float(np.max(np.abs(angles.pitch - pitch)[regular])),
                    float(np.max(np.abs(angles.roll - roll)[regular])))
    return _row("tilt (eq. 2.10-2.15)", "pitch/roll from gravity, X-Y-Z and Y-X-Z",
                f"round trip error {worst:.1e} rad over 1000 random attitudes per order (singular ones flagged)",
                "python -m pytest tests/sensors/test_sensors_accelerometer.py", REPRODUCED if worst < 1e-9 else NOT_REPRODUCED,
                "formulas as printed (four-quadrant atan for the 95 deg rolls of Fig. 2.26b)")


def nyquist_row() -> dict:
    from circuitlab.dsp.filters import BandStop
    from circuitlab.dsp.presets import preset
    from circuitlab.errors import SpecificationError

    try:
        preset("mems", band_stops=(BandStop(1.0, 11.0), BandStop(45.0, 199.0)))
        text, status = "accepted", NOT_REPRODUCED
    except SpecificationError as error:
        text, status = str(error).split(";")[0], REPRODUCED
    return _row("MEMS high band-stop 45-199 Hz (L1381)", "199 Hz at fs = 380 Hz", f"refused: {text}",
                "circuitlab slip IN.csv --preset mems --stop 1:11 --stop 45:199 -o out.csv", status,
                "199 Hz is above the 190 Hz Nyquist frequency; the presets use 0.98 Nyquist = 186.2 Hz")


def slip_rows() -> list[dict]:
    if not RECORD.exists():
        return [_row("slip tables", "Table 4.2, §4.4.2", "not run", "python benchmarks/reproduce_slip.py",
                     NOT_REPRODUCED, f"{RECORD.relative_to(ROOT)} missing: run the benchmark")]
    record = json.loads(RECORD.read_text())
    rows = []
    for key, label, command in (("mems_seed0", "seed 0", "circuitlab slip-compare --preset mems-thesis -o DIR"),
                                ("mems_seed1", "seed 1", "circuitlab slip-compare --preset mems-thesis --seed 1 -o DIR")):
        sets = record["main"][key]["sets"]
        delays = " / ".join(f"{s['channel_delay_ms']:.1f}" for s in sets)
        combined = " / ".join(f"{s['combined_delay_ms']:.1f}" for s in sets)
        within = [abs(s["channel_delay_ms"] - s["thesis_delay_ms"]) <= 10.0 for s in sets]
        rows.append(_row(f"MEMS mean delays, eq. 4.12 (Table 4.2), {label}", "36.02 / 41.78 / 48.90 ms",
                         f"{delays} ms (combined decision {combined} ms), 10 trials per grating",
                         command, REPRODUCED if all(within) else (PARTLY if any(within) else NOT_REPRODUCED),
                         "deviation " + ", ".join(f"{s['label']} {s['channel_delay_ms'] - s['thesis_delay_ms']:+.1f} ms"
                                                  for s in sets)
                         + f" ({sum(within)} of 3 within +-10 ms); the grating amplitude is assumed (the thesis "
                           "gives no MEMS sensitivity); 95 % intervals in docs/slip_reproduction.md"))
        fp = " / ".join(f"{s['false_positive_percent']:.2f}" for s in sets)
        tail = " / ".join(f"{s['false_positive_after_slip_percent']:.2f}" for s in sets)
        ok = all(s["false_positive_percent"] <= 1.5 for s in sets)
        rows.append(_row(f"MEMS false positives, % of t_fp, {label}", "1.01 / 0.11 / 0.88 %",
                         f"{fp} % (of which in the 0.15 s after the slip: {tail})", command,
                         REPRODUCED if ok else NOT_REPRODUCED,
                         "t_fp = T - 2.5 s as defined (L1447); the tail after the slip end alone exceeds the "
                         "thesis' 0.11 % (4.4 ms), which no causal 40 ms window can stay under; the rest is the "
                         "assumed contact/release ringing (docs/slip.md)"))
        detected = sum(s["detected"] for s in sets)
        n = sum(s["n_trials"] for s in sets)
        under = sum(s["within_50ms"] for s in sets)
        rows.append(_row(f"MEMS slips detected, {label}", "30/30; 25 of 30 trials <= 50 ms",
                         f"{detected}/{n}; {under} of {n} eq. 4.12 delays <= 50 ms", command,
                         REPRODUCED if detected == n else NOT_REPRODUCED,
                         "misses come from trials where every AND group holds a poorly contacted channel "
                         "(25 % per channel, as Fig. 4.12's three of four groups OFF suggests)"))
    sets = record["main"]["fsr_seed0"]["sets"]
    delays = " / ".join(f"{s['combined_delay_ms']:.1f}" for s in sets)
    fp = " / ".join(f"{s['false_positive_percent']:.2f}" for s in sets)
    rows.append(_row("FSR hardware chain delays (§4.4.2, L1531)", "35.44 / 31.89 / 25.71 ms",
                     f"{delays} ms (9 trials per surface, seed 0)",
                     "circuitlab slip-compare --preset fsr-thesis -o DIR", NO_DATA,
                     "the thesis gives no FSR slip spectrum or level; under the vibration model argued from "
                     "§4.4.2 (content where the stage passes) the delay is set by the assumed amplitude "
                     "(docs/slip_reproduction.md, sensitivity)"))
    rows.append(_row("FSR hardware chain false positives", "none", f"{fp} %",
                     "circuitlab slip-compare --preset fsr-thesis -o DIR",
                     REPRODUCED if all(s["false_positive_percent"] == 0 for s in sets) else NOT_REPRODUCED,
                     "t_fp counts the 40 ms window's tail after the slip end; the thesis' figures show none"))
    return rows


def _fidelity_line(doc: str) -> str | None:
    path = ROOT / "docs" / doc
    if not path.exists():
        return None
    for line in path.read_text().splitlines():
        if line.strip().lower().startswith(("fidelity:", "**fidelity:**", "**fidelity**")):
            return line.split(":", 1)[1].strip(" *")
    return ""


def other_rows() -> list[dict]:
    rows = []
    for figure, thesis, doc, command in (
        ("tactile-array pitch estimation (§3.5, Fig. 3.14-3.17)", "Δp from three phases; MC errors",
         "pitch.md", "circuitlab pitch estimate / circuitlab pitch mc"),
        ("closed-loop slip prevention (§4.4.4, Table 4.3)", "failure rates with/without control",
         "grasp.md", "circuitlab grasp-sim"),
    ):
        line = _fidelity_line(doc)
        if line is None:
            toolkit, status, reason = "not built in this tree", NOT_REPRODUCED, f"docs/{doc} does not exist yet"
        elif line == "":
            toolkit, status, reason = f"see docs/{doc}", "see docs/" + doc, f"docs/{doc} has no 'Fidelity:' line"
        elif " -- " in line:  # "Fidelity: <status> -- <the toolkit's figures>"
            status, toolkit = (part.strip() for part in line.split(" -- ", 1))
            reason = f"quoted from docs/{doc}"
        else:
            toolkit, status, reason = f"see docs/{doc}", line, f"quoted from docs/{doc}"
        rows.append(_row(figure, thesis, toolkit, command, status, reason))
    return rows


def render(rows: list[dict]) -> str:
    lines = [
        "# Fidelity to the thesis",
        "",
        "Every figure of R. A. Romeo's 2017 thesis within the toolkit's scope, the toolkit's figure, the "
        "command that shows it, and whether it is reproduced. Generated by `python benchmarks/fidelity_table.py` "
        "(do not edit by hand): the circuit-level figures are computed when the script runs, the slip tables "
        "are read from `benchmarks/results/slip_reproduction.json` (regenerate with "
        "`python benchmarks/reproduce_slip.py`, about 5 minutes).",
        "",
        "| thesis figure | thesis | toolkit | command | status | reason |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = [r[k].replace("|", "\\|") for k in ("figure", "thesis", "toolkit", "command", "status", "reason")]
        cells[3] = f"`{cells[3]}`"
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        "Disclosures:",
        "",
        "- **Rw = 2.2 k** is the best trade-off (Fig. 2.10) only with the constants of some calibration rows, "
        "the default *tripod (human) thumb* among them; the row above gives the rank of 2.2 k for each.",
        "- **The slip-stage resistor values** (R1 = 15 k, R2 = 12 k, R3 = 47 k, R4 = 1.5 k, R5 = 100 k, "
        "R6 = 100 k, C6 = 100 n) are derived from the printed corners, damping and gain with C1 = C2 = C3 = "
        "10 nF; the thesis does not print them.",
        "- **The slip readings**: the thesis' slip method admits several readings (filter order, windows, "
        "decision rule, threshold units, delay definition); docs/slip.md argues the ones the `mems-thesis` and "
        "`fsr-thesis` presets take, and docs/slip_reproduction.md shows what every other reading gives.",
    ]
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", default=str(ROOT / "docs" / "fidelity.md"))
    parser.add_argument("--check", action="store_true", help="exit 1 if the output file is not up to date")
    args = parser.parse_args()
    rows = slip_stage_rows() + [rc_row()] + table_2_2_1_rows() + [tilt_row(), nyquist_row()] + slip_rows() \
        + other_rows()
    text = render(rows)
    path = Path(args.output)
    if args.check:
        current = path.read_text() if path.exists() else ""
        if current != text:
            print(f"{path} is stale: run python benchmarks/fidelity_table.py", file=sys.stderr)
            return 1
        return 0
    path.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
