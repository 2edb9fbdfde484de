"""``circuitlab check DESIGN [--json]``: design-rule checks; exit 1 when a check fails."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("design", help="design folder (or its design.toml)")
    parser.add_argument("--json", action="store_true", help="print the findings as JSON")
    parser.add_argument("--only", action="append", metavar="ID",
                        help="run only this check (repeatable): gbw, slew, output-swing, common-mode, "
                             "diode-drop, anti-alias, nyquist, e-series, fsr-current, power, adc-noise, stability, spec")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="check with an element or .param value replaced (repeatable), e.g. R4=1.2k")
    parser.add_argument("--spec", action="store_true", help="also print the specification targets")
    parser.add_argument("-o", "--output", help="write the JSON report to this file")


def run(args: argparse.Namespace) -> int:
    import json

    from circuitlab.checks import run_checks
    from circuitlab.design import load_design
    from circuitlab.values import parse_assignments

    from circuitlab.io.files import check_output

    design = load_design(args.design)
    inputs = design.input_files
    check_output(args.output, inputs, folders=[design.folder])
    values = parse_assignments(args.set, option="--set")
    if values:
        design = design.with_values(values)
    report = run_checks(design, only=args.only)
    spec = design.evaluate_spec() if args.spec else None
    if args.json or args.output:
        data = report.to_dict()
        if spec is not None:
            data["spec"] = spec.to_dict()
        text = json.dumps(data, indent=2, ensure_ascii=False) + "\n"
        if args.output:
            from circuitlab.io.files import atomic_write_text

            atomic_write_text(args.output, text, inputs=inputs)
        if args.json:
            print(text, end="")
    if not args.json:
        if spec is not None:
            print(spec.table())
            print()
        print(report.table())
    return report.exit_code
