"""Any brdfkit model as a Mitsuba 3 BSDF plugin, evaluated by the model's own kernels.

Mitsuba's names differ from ours (DESIGN.md): ``si.wi`` points to the viewer
(our ``v``), ``eval(ctx, si, wo)`` takes the light direction (our ``l``) and
returns f·cosθ, and ``sample`` returns the weight f·cosθ/pdf.  This module is
the one place that converts; ``tests/brdf/test_mitsuba_plugin.py`` checks it.

In a spectral variant the plugin evaluates every colour parameter at the sampled wavelengths: an
RGB value upsampled as Mitsuba's own ``srgb`` texture does (Jakob & Hanika 2019; unbounded above
1, as Mitsuba does for indices), a spectrum through Mitsuba's ``irregular`` spectrum — the model's
kernels are the same code over ``mi.Spectrum`` (:class:`brdfkit.brdf.ops.SpectralOps`).

Usage::

    scene = mi.load_dict({..., "bsdf": to_mitsuba(Lambert(0.5))})
"""

from __future__ import annotations

import json

from ..colour import Spectrum
from . import BRDF, from_spec
from .ops import SpectralOps, drjit_ops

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


def colour_texture(mi, c):
    """The Mitsuba texture that gives colour parameter ``c`` (RGB or :class:`Spectrum`) at any
    wavelength, in a spectral variant."""
    if isinstance(c, Spectrum):
        return mi.load_dict({"type": "irregular", "wavelengths": ", ".join(f"{w:.6g}" for w in c.wavelengths),
                             "values": ", ".join(f"{v:.9g}" for v in c.values)})
    rgb = [float(x) for x in c]
    return mi.load_dict({"type": "srgb", "color": rgb, "unbounded": any(x > 1.0 for x in rgb)})


def _colour_key(c):
    return ("s", c.kind, repr(c.spec)) if isinstance(c, Spectrum) else ("rgb", tuple(float(x) for x in c))


def _spectra_of(obj, depth: int = 0) -> list[Spectrum]:
    """The Spectrum-valued parameters of a model and of the objects it holds (its Fresnel term)."""
    found = []
    for value in vars(obj).values():
        if isinstance(value, Spectrum):
            found.append(value)
        elif depth < 2 and hasattr(value, "__dict__") and not isinstance(value, type):
            found += _spectra_of(value, depth + 1)
    return found


def _plugin_class(ops):
    mi, dr = ops.mi, ops.dr
    spectral = mi.is_spectral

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
            self._textures: dict = {}
            if spectral:
                # Spectra carry data arrays: make their textures now, not while Mitsuba traces a
                # symbolic loop (arrays created inside one break Dr.Jit's kernel).
                for c in _spectra_of(self.model):
                    self._textures[_colour_key(c)] = colour_texture(mi, c)

        def _ops(self, si):
            """The namespace the kernels see at ``si``: RGB as is, or colours at its wavelengths."""
            if not spectral:
                return ops

            def colour_at(c):
                key = _colour_key(c)
                if key not in self._textures:
                    self._textures[key] = colour_texture(mi, c)
                return self._textures[key].eval(si)

            return SpectralOps(ops, colour_at)

        def sample(self, ctx, si, sample1, sample2, active=True):
            # sample1 chooses the lobe, sample2 the direction (Mitsuba's own split).
            l, weight, pdf = self.model.sample_f(self._ops(si), si.wi, sample1, sample2.x, sample2.y)
            bs = dr.zeros(mi.BSDFSample3f)
            ok = active & (pdf > 0)
            bs.wo = l
            bs.pdf = dr.select(ok, pdf, 0.0)
            bs.eta = 1.0
            bs.sampled_type = mi.UInt32(self._sampled_type)
            bs.sampled_component = mi.UInt32(0)
            return bs, dr.select(ok, weight, 0.0)

        def eval(self, ctx, si, wo, active=True):
            return dr.select(active, self.model.f_cos(self._ops(si), wo, si.wi), 0.0)

        def pdf(self, ctx, si, wo, active=True):
            return dr.select(active, self.model.density(ops, wo, si.wi), 0.0)

        def eval_pdf(self, ctx, si, wo, active=True):
            return self.eval(ctx, si, wo, active), self.pdf(ctx, si, wo, active)

        def traverse(self, callback):
            pass

        def to_string(self):
            return f"BrdfkitBSDF[{self.model!r}]"

    return BrdfkitBSDF
