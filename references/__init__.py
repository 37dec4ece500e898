"""The built-in suite's committed references, shipped inside brdfkit as ``brdfkit.references``.

pyproject.toml maps this top-level folder into the package at build time, so a wheel carries the
references and ``importlib.resources.files("brdfkit.references")`` finds them in an editable and
a non-editable install alike (:func:`brdfkit.render.references.package_store`).  See README.md.
"""
