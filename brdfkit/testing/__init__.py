"""Reference regression tests for users: is a render still right, within its noise?

- :func:`assert_matches_reference` — an image (array, EXR file, a render with its variance)
  against a reference; raises :class:`ReferenceMismatch` (an ``AssertionError``) on failure, after
  writing the obtained, reference, signed-difference, z and FLIP maps and one HTML summary page.
  Works in any script, not only in pytest.
- :func:`match_reference` — the decision alone, a :class:`Verdict`: the noise-aware z-test
  (Šidák α = 0.01 over the pixels, pass when ≥ 99.75 % of pixel-channels pass — Mitsuba 3's
  render-test rule, with both images' variances), a plain tolerance for deterministic images,
  optional metric bounds and a closed-form mean (:mod:`brdfkit.testing.decision`).
- :func:`load_image`, :func:`render_scene` — the inputs: arrays, EXR files (their ``variance``
  layer), a brdfkit scene rendered by Mitsuba or the local renderer with its own variance.
- the pytest plugin (:mod:`brdfkit.testing.plugin`, registered through the ``pytest11`` entry
  point): the ``render_regression`` fixture, ``--brdfkit-regen`` / ``--brdfkit-regen-all``, the
  store option ``brdfkit_references`` and the results page.

docs/regression-testing.md walks through it; docs/api.md lists the stable names.
"""

from .check import (DEFAULT_REFERENCE_SPP, RegressionStore, ReferenceMismatch, ReferenceUnavailable,
                    assert_matches_reference)
from .decision import (DEFAULT_ALPHA, DEFAULT_ATOL, DEFAULT_MEAN_RTOL, DEFAULT_PASS_FRACTION, DEFAULT_RTOL, Criterion,
                       UnknownSampleCount, Verdict, match_reference, sidak_level, sidak_threshold)
from .inputs import DEFAULT_TEST_SPP, Rendered, load_image, render_scene

__all__ = [
    "DEFAULT_ALPHA", "DEFAULT_ATOL", "DEFAULT_MEAN_RTOL", "DEFAULT_PASS_FRACTION", "DEFAULT_REFERENCE_SPP",
    "DEFAULT_RTOL", "DEFAULT_TEST_SPP", "Criterion", "ReferenceMismatch", "ReferenceUnavailable", "RegressionStore",
    "Rendered", "Verdict", "assert_matches_reference", "load_image", "match_reference", "render_scene",
    "sidak_level", "sidak_threshold", "UnknownSampleCount",
]
