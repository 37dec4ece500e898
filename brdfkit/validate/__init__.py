"""The evidence layer: measurements that apply to every BRDF, the cases they run on, and ``brdfkit validate``.

Each measurement *measures* and returns numbers; nothing here asserts.  ``brdfkit validate``
runs them at :data:`~brdfkit.validate.tolerances.QUICK` size and judges them against
:data:`~brdfkit.validate.tolerances.TOLERANCES`; the tests in ``tests/brdf/`` call the very same
functions, mostly at :data:`~brdfkit.validate.tolerances.FULL` size, and assert the same bounds.

==========================  ====================================================================
:mod:`.tolerances`          every bound and every size, stated once; the Šidák level of the χ² tests
:mod:`.cases`               the named parameter sets, and what each claims
:mod:`.pairs`               the (l, v) pairs the pointwise checks evaluate at
:mod:`.mitsuba_calls`       a Mitsuba BSDF, or a model's kernels in float32, called on numpy arrays
:mod:`.plugin`              plugin = formula, with float32 rounding estimated and set apart
:mod:`.builtin`             agreement with Mitsuba's ``diffuse``/``roughconductor``; the weak white furnace
:mod:`.sampling`            χ² (``mitsuba.chi2``), weight = f·cosθ/pdf, ∫pdf + P(rejected) = 1
:mod:`.physics`             reciprocity, directional albedo, the white-furnace render
:mod:`.relative`            relative errors, one definition
:mod:`.cli`                 the ``brdfkit validate`` command
==========================  ====================================================================

Every function takes the model first, then keyword options (a
:class:`~brdfkit.validate.tolerances.Size`, a view angle, a seed, a replacement plugin).
"""
