"""Any brdfkit model as a Mitsuba 3 BSDF plugin, evaluated by the model's own kernels.

Mitsuba's names differ from ours (DESIGN.md): ``si.wi`` points to the viewer
(our ``v``), ``eval(ctx, si, wo)`` takes the light direction (our ``l``) and
returns f·cosθ, and ``sample`` returns the weight f·cosθ/pdf.  This module is
the one place that converts; ``tests/brdf/test_mitsuba_plugin.py`` checks it.

Usage::

    scene = mi.load_dict({..., "bsdf": to_mitsuba(Lambert(0.5))})
"""

from __future__ import annotations

import json

from . import BRDF, from_spec
from .ops import drjit_ops

PLUGIN_NAME = "brdfkit"
_registered: set[str] = set()


def to_mitsuba(model: BRDF) -> dict:
    """The ``mi.load_dict`` entry for ``model`` (registers the plugin on first use)."""
    register()
    return {"type": PLUGIN_NAME, "spec": json.dumps(model.to_spec(), sort_keys=True)}


def register() -> None:
    """Register the ``brdfkit`` BSDF with Mitsuba for the current variant (idempotent)."""
    ops = drjit_ops()
    mi = ops.mi
    if mi.variant() in _registered:
        return
    cls = _plugin_class(ops)
    mi.register_bsdf(PLUGIN_NAME, lambda props: cls(props))
    _registered.add(mi.variant())


def _plugin_class(ops):
    mi, dr = ops.mi, ops.dr

    class BrdfkitBSDF(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.model = from_spec(json.loads(props["spec"]), where="brdfkit plugin spec")
            flags = mi.BSDFFlags.FrontSide
            if "diffuse" in self.model.lobes:
                flags |= mi.BSDFFlags.DiffuseReflection
            if "glossy" in self.model.lobes:
                flags |= mi.BSDFFlags.GlossyReflection
            self.m_components = [flags]
            self.m_flags = flags
            main = mi.BSDFFlags.GlossyReflection if "glossy" in self.model.lobes else mi.BSDFFlags.DiffuseReflection
            self._sampled_type = int(main)

        def sample(self, ctx, si, sample1, sample2, active=True):
            # sample1 chooses the lobe, sample2 the direction (Mitsuba's own split).
            l, weight, pdf = self.model.sample_f(ops, si.wi, sample1, sample2.x, sample2.y)
            bs = dr.zeros(mi.BSDFSample3f)
            ok = active & (pdf > 0)
            bs.wo = l
            bs.pdf = dr.select(ok, pdf, 0.0)
            bs.eta = 1.0
            bs.sampled_type = mi.UInt32(self._sampled_type)
            bs.sampled_component = mi.UInt32(0)
            return bs, dr.select(ok, weight, 0.0)

        def eval(self, ctx, si, wo, active=True):
            return dr.select(active, self.model.f_cos(ops, wo, si.wi), 0.0)

        def pdf(self, ctx, si, wo, active=True):
            return dr.select(active, self.model.density(ops, wo, si.wi), 0.0)

        def eval_pdf(self, ctx, si, wo, active=True):
            return self.eval(ctx, si, wo, active), self.pdf(ctx, si, wo, active)

        def traverse(self, callback):
            pass

        def to_string(self):
            return f"BrdfkitBSDF[{self.model!r}]"

    return BrdfkitBSDF
