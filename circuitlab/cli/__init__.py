"""Command-line front end: thin wrappers over the public API.

Each sub-command lives in ``circuitlab/cli/commands/<name>.py`` and defines
``add_arguments(parser)`` and ``run(args) -> int``.  Command modules import
only :mod:`argparse` at module level, so ``circuitlab --help`` stays fast; the
heavy analysis modules are imported when a command runs.
"""
