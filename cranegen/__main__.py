"""``python -m cranegen``: the command line, :func:`cranegen.cli.main`."""

from .cli import main

raise SystemExit(main())
