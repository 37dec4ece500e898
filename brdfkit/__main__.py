"""``python -m brdfkit``: the same command line as the installed ``brdfkit`` executable."""

from brdfkit.cli import main

raise SystemExit(main())
