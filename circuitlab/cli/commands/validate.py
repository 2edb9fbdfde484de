"""``circuitlab validate DESIGN --bom BOM.csv``: check a PCB's component values against its design.

Exit status 0 when the PCB matches the design and every check passes on its
values; 1 when the BOM causes a failure (a missed specification target, a
check that now fails, a failing check made worse, a wrong part); 2 on a bad
BOM (unknown or duplicate designators, missing parts, unreadable values or
units); 3 when the PCB matches the design but the design itself fails.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("design", help="design folder (or its design.toml)")
    parser.add_argument("--bom", required=True, help="bill of materials CSV: designator,value,tolerance[,package]")
    parser.add_argument("--ignore", action="append", default=[], metavar="PATTERN",
                        help="skip BOM designators matching this glob (repeatable), e.g. 'C10*' for decoupling")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument("-o", "--output", help="write the JSON report to this file")


def run(args: argparse.Namespace) -> int:
    from circuitlab.checks.validate import validate_bom
    from circuitlab.design import load_design
    from circuitlab.io.bom import read_bom

    from circuitlab.io.files import check_output

    design = load_design(args.design)
    inputs = (*design.input_files, args.bom)
    check_output(args.output, inputs, folders=[design.folder])
    bom = read_bom(args.bom)
    report = validate_bom(design, bom, ignore=args.ignore)
    if args.output:
        from circuitlab.io.files import atomic_write_text

        atomic_write_text(args.output, report.to_json() + "\n", inputs=inputs)
    if args.json:
        print(report.to_json())
    else:
        print(report.table())
    return report.exit_code
