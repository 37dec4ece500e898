"""brdfkit: how far local shading models are from physically based light transport.

Importing brdfkit does not import Mitsuba or Dr.Jit; :func:`brdfkit.backend.mitsuba`
chooses the variant and a working libLLVM first (see :mod:`brdfkit.backend`).
"""

__version__ = "0.1.0"
