"""``python -m circuitlab`` runs the command-line interface."""

from circuitlab.cli.main import main

raise SystemExit(main())
