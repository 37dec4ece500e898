"""Stand-ins: the best parameters of a cheaper BRDF model for a truth material (docs/fit.md).

    >>> import brdfkit
    >>> r = brdfkit.fit("blinn-phong", to="ggx:alpha=0.3,kd=0.2")
    >>> r.parameters, r.residual, r.folk, r.folk_residual

:func:`fit` fits one stand-in, :func:`stand_ins` a list of them (:data:`STAND_INS` by default).
``brdfkit.fit`` is this package and calling it calls :func:`fit` (the package is callable), so
``brdfkit.fit(...)`` works whether or not ``brdfkit.fit`` was imported before.
"""

from __future__ import annotations

import sys
import types

from .api import SPACES, FitResult, fit, stand_ins
from .models import STAND_INS

__all__ = ["fit", "stand_ins", "FitResult", "STAND_INS", "SPACES"]


class _CallableModule(types.ModuleType):
    def __call__(self, *args, **kwargs):
        return fit(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
