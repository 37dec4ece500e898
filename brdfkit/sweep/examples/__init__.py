"""Built-in example sweeps (``brdfkit sweep NAME``, ``brdfkit sweep --list``): each ``NAME.toml`` here."""
