"""``python -m cagegrasp`` is the ``cagegrasp`` command line."""

from cagegrasp.entry import main

raise SystemExit(main())
