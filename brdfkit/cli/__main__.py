"""``python -m brdfkit.cli``: the same command line as ``brdfkit`` and ``python -m brdfkit``."""

from brdfkit.cli import main

raise SystemExit(main())
