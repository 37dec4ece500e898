"""brdfkit: how far local shading models are from physically based light transport.

Importing brdfkit does not import Mitsuba or Dr.Jit; :func:`brdfkit.backend.mitsuba`
chooses the variant and a working libLLVM first (see :mod:`brdfkit.backend`).
"""

__version__ = "0.1.0"


# The stable top-level names (docs/api.md), imported on first use so that ``import brdfkit`` stays cheap
# and never imports Mitsuba.  Subpackages keep their own ``__all__``; underscored names are private.
_EXPORTS = {
    "load_scene": "brdfkit.scene", "loads": "brdfkit.scene", "builtin_names": "brdfkit.scene",
    "scene_hash": "brdfkit.scene", "Scene": "brdfkit.scene",
    "LocalRenderer": "brdfkit.render", "render_local": "brdfkit.render",
    "Reference": "brdfkit.render.references", "get_reference": "brdfkit.render.references",
    "render_reference": "brdfkit.render.references", "suite_reference": "brdfkit.render.references",
    "z_test": "brdfkit.compare", "noise_floor": "brdfkit.compare",
    "read_exr": "brdfkit.io", "write_exr": "brdfkit.io", "read_exr_layers": "brdfkit.io",
    "write_exr_layers": "brdfkit.io", "read_render": "brdfkit.io", "write_render": "brdfkit.io",
    "RenderHeader": "brdfkit.io",
    "assert_matches_reference": "brdfkit.testing", "match_reference": "brdfkit.testing",
    "render_scene": "brdfkit.testing", "load_image": "brdfkit.testing",
    "UserError": "brdfkit.errors",
    "fit": "brdfkit.fit", "stand_ins": "brdfkit.fit", "FitResult": "brdfkit.fit",
}

__all__ = ["__version__", *sorted(_EXPORTS)]


def __getattr__(name: str):
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'brdfkit' has no attribute {name!r}")

