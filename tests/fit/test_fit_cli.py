"""``brdfkit fit`` on the command line, the conversion table, the plot hook and the image space."""

from __future__ import annotations

import csv
import json
from dataclasses import replace

import numpy as np
import pytest

from brdfkit.cli import main
from brdfkit.fit import fit


def test_json_output(capsys):
    assert main(["fit", "blinn-phong", "--to", "ggx:alpha=0.3,kd=0.2", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["space"] == "brdf" and data["model"] == "blinn-phong"
    assert data["parameters"]["model"] == "blinn-phong"
    assert data["folk"]["exponent"] == pytest.approx(2 / 0.09 - 2)
    assert data["residual"] <= data["folk_residual"]


def test_text_output(capsys):
    assert main(["fit", "beckmann", "--to", "ggx:alpha=0.3"]) == 0
    out = capsys.readouterr().out
    assert "alpha" in out and "folk rule: alpha 0.3" in out


@pytest.mark.parametrize("argv, words", [
    (["fit", "nope", "--to", "ggx"], "unknown model"),
    (["fit", "ggx", "--to", "ggx:alpha=x"], "alpha"),
    (["fit", "ggx", "--to", "ggx", "--table", "alpha=0.1:1"], "KEY=FIRST:LAST:COUNT"),
    (["fit", "ggx", "--to", "ggx", "--table", "alpha=0.1:1:1"], "COUNT"),
    (["fit", "ggx", "--to", "ggx", "--table", "beta=0.1:1:3"], "beta"),
    (["fit", "ggx", "--to", "ggx", "--scene", "x.toml"], "--space image"),
    (["fit", "ggx", "--to", "ggx", "-o", "d"], "--table"),
])
def test_bad_input_is_one_line_exit_2(argv, words, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not any(tmp_path.iterdir())  # nothing written


@pytest.mark.slow
def test_table_writes_csv_and_png(tmp_path, capsys):
    out = tmp_path / "t"
    assert main(["fit", "blinn-phong", "--to", "ggx:kd=0.2", "--table", "alpha=0.1:0.5:3", "-o", str(out)]) == 0
    rows = list(csv.DictReader((out / "table.csv").open()))
    assert [float(r["truth.alpha"]) for r in rows] == [0.1, 0.3, 0.5]
    assert float(rows[1]["fit.exponent"]) == pytest.approx(fit("blinn-phong", to="ggx:alpha=0.3,kd=0.2")
                                                            .fitted["exponent"], rel=1e-6)
    assert float(rows[0]["folk.exponent"]) == pytest.approx(2 / 0.01 - 2)
    assert (out / "table.png").read_bytes()[:4] == b"\x89PNG"
    assert sorted(p.name for p in out.iterdir()) == ["table.csv", "table.png"]  # no temporary left


def test_plot_compare_fit_is_the_fitted_stand_in():
    from brdfkit.plot.spec import parse_compare, parse_spec

    truth = parse_spec("ggx:alpha=0.3,kd=0.2")
    assert parse_compare("fit:blinn-phong", first=truth, like=truth) == fit("blinn-phong", to=truth).brdf


@pytest.mark.slow
def test_image_space_agrees_with_a_grid_of_renders():
    """A small version of docs/fit.md's sweep check: the exponent minimising the image MSE against a
    grid of local renders of the same scene (32×32 sphere-point), within one grid step."""
    from brdfkit.fit.image_space import problem
    from brdfkit.fit.models import stand_in
    from brdfkit.scene import load_scene

    base = load_scene("sphere-point")
    scene = replace(base, camera=replace(base.camera, width=32, height=32))
    model, truth = "blinn-phong:kd=0.2,ks=0.8", "ggx:roughness=0.3,kd=0.2,fresnel.type=one"
    r = fit(model, to=truth, space="image", scene=scene)
    from brdfkit.fit.api import truth_model

    prob, _ = problem(truth_model(truth), scene=scene)
    s = stand_in(model)
    grid = np.exp(np.linspace(np.log(5), np.log(1000), 24))
    errors = [prob.residual(prob.predict(s.build({"exponent": float(n)}))) for n in grid]
    best = grid[int(np.argmin(errors))]
    step = grid[1] / grid[0]
    assert best / step <= r.fitted["exponent"] <= best * step
    assert r.residual <= min(errors) + 1e-9
    assert r.renders == r.evaluations + 1  # every evaluation is a render, plus the truth's
