"""``brdfkit bench regression``: the table's shape; unbiased renders pass and the numpy renderer is unbiased."""

from __future__ import annotations

import json

import numpy as np
import pytest


@pytest.mark.slow
def test_a_small_run_has_every_row(capsys, monkeypatch, tmp_path):
    from brdfkit.cli import main
    from brdfkit.render import references as R
    from brdfkit.scene import load_scene

    # The checkout's references/ is the shipped store (as in an editable install of this checkout).
    monkeypatch.setattr(R, "package_store", lambda: R.REPO_STORE)
    monkeypatch.setenv("BRDFKIT_REFERENCES", str(tmp_path / "store"))
    assert main(["bench", "regression", "--seeds", "3", "--spp", "2,16", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = out["rows"]
    assert {(r["renderer"], r["spp"]) for r in rows} == {(n, s) for n in ("local", "numpy") for s in (2, 16)}
    assert all(r["trials"] == 3 and 0 <= r["false_failures"] <= 3 and 0 <= r["caught"] <= 3 for r in rows)
    local = [r for r in rows if r["renderer"] == "local"]
    shipped = R.direct_reference(load_scene("cornell-box"), render_if_missing=False, progress=False)
    assert all(r["scene"] == "cornell-box" and r["reference_spp"] == int(shipped.meta["spp"]) >= 1024 for r in local)
    assert not (tmp_path / "store").exists(), "the benchmark renders no reference into the user's store"


@pytest.mark.slow
def test_the_numpy_renderer_estimates_what_mitsuba_does():
    """Its mean over many samples against the path tracer's of the same scene: within their noise."""
    from brdfkit.bench.regression import NUMPY_SCENE, numpy_render
    from brdfkit.render.references import render_reference
    from brdfkit.scene import loads

    scene = loads(NUMPY_SCENE, label="numpy scene", source="test")
    ref = render_reference(scene, spp=1024, max_depth=2, seed=0, progress=False)
    image, var = numpy_render(1024, 5)
    z = (image - ref.image) / np.sqrt(var + ref.variance)
    assert abs(float(z.mean())) < 0.1 and 0.8 < float(z.std()) < 1.2
    assert float(np.abs(image.mean() / ref.image.mean() - 1)) < 0.003
