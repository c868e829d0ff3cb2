"""``python -m cagegrasp`` is the ``cagegrasp`` command line."""

from cagegrasp.planner.cli import main

raise SystemExit(main())
