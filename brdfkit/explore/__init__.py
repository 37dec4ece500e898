"""``brdfkit explore``: the BRDF plots of :mod:`brdfkit.plot`, interactive in the browser.

- :mod:`.state` — what the page shows (models, directions, radius, exposure) to and from the URL's
  query, each value checked by the check that guards it elsewhere (:mod:`brdfkit.params`, the
  models' constructors, :mod:`brdfkit.plot.data`); the page's controls and their ranges, read from
  those checks; the state as a ``brdfkit plot`` command and as scene-file materials;
- :mod:`.views` — the numbers behind each view, from :mod:`brdfkit.plot.data` (the models' own
  ``eval``, the same radius and exposure rules as ``brdfkit plot``), as JSON;
- :mod:`.server` — a small tornado server: the page, plotly.js from the plotly wheel, the views;
- :mod:`.cli` — the command.

The page (``static/``) only lays out what the server computed: no BRDF formula runs in JavaScript.
docs/explore.md shows it.
"""
