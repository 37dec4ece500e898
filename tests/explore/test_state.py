"""The explorer's state: the URL query, the controls' ranges (read from brdfkit.params), the exports."""

from __future__ import annotations

import shlex
import tomllib

import numpy as np
import pytest

from brdfkit.brdf import from_spec
from brdfkit.cli import build_parser
from brdfkit.errors import UserError
from brdfkit.explore import state as X
from brdfkit.explore import views as V
from brdfkit.params import check_scalar, recording
from brdfkit.spectra import check_colour
from brdfkit.plot import spec as S
from brdfkit.cli.plot import _primary_model


def test_recording_collects_each_check_with_its_range():
    with recording() as checks:
        check_scalar("alpha", 0.2, 0.0, lo_open=True)
        check_colour("kd", 0.5, 0.0, 1.0)
    assert [(c.name, c.kind, c.lo, c.hi, c.lo_open) for c in checks] == [
        ("alpha", "number", 0.0, float("inf"), True), ("kd", "colour", 0.0, 1.0, False)]
    assert checks[0].allowed == "a number > 0"
    # outside a recording nothing is kept
    check_scalar("alpha", 0.3, 0.0)
    assert len(checks) == 2


def test_controls_take_their_ranges_from_the_models_checks():
    ggx = {c["name"]: c for c in X.model_controls("ggx")}
    assert "distribution" not in ggx  # the alias fixes it
    assert (ggx["alpha"]["kind"], ggx["alpha"]["lo"], ggx["alpha"]["hi"], ggx["alpha"]["lo_open"]) == (
        "number", 0.0, None, True)
    assert (ggx["kd"]["kind"], ggx["kd"]["lo"], ggx["kd"]["hi"]) == ("colour", 0.0, 1.0)
    assert ggx["masking"]["choices"] == ["separable", "height-correlated"]
    assert ggx["multiple_scattering"]["default"] == "none"
    assert ggx["fresnel"]["kind"] == "text" and ggx["fresnel"]["default"] == "type=dielectric,eta=1.5"
    phong = {c["name"]: c for c in X.model_controls("phong")}
    assert phong["exponent"]["lo"] == 0.0 and phong["exponent"]["hi"] is None and not phong["exponent"]["lo_open"]
    assert phong["form"]["choices"] == ["normalized", "classic"]
    # every registered model and alias has controls
    assert set(X.schema()["models"]) == set(S.known_names())


@pytest.mark.parametrize("spec", ["ggx:alpha=0.2", "blinn-phong:exponent=50,form=approx", "lambert:albedo=0.8,0.5,0.2",
                                  "phong:form=classic,ka=0.2", "beckmann:smith=walter-rational",
                                  "ggx:fresnel.type=schlick,fresnel.f0=0.9,kd=0.1",
                                  "ggx:fresnel.type=conductor,fresnel.material=Au,multiple_scattering=kulla-conty"])
def test_spec_text_reads_back_as_the_same_model(spec):
    model = S.parse_spec(spec)
    assert S.parse_spec(S.spec_text(model)) == model
    assert S.parse_spec(S.spec_text(model, only_changed=False)) == model


def test_query_round_trips():
    q = "m=ggx:alpha=0.3&m=phong:exponent=20,kd=0.2&view=30&light=60&light_phi=10&phi_d=80&radius=log&exposure=-1" \
        "&channel=R&cos=1"
    state = X.parse_query(q)
    assert state.view == 30.0 and state.light == 60.0 and state.light_phi == 10.0 and state.phi_d == 80.0
    assert (state.radius, state.exposure, state.channel, state.cos) == ("log", -1.0, "R", True)
    assert X.parse_query(state.query()) == state
    assert X.parse_query("").models == tuple(S.parse_spec(s) for s in X.DEFAULT_SPECS)


@pytest.mark.parametrize("query, message", [
    ("m=ggz", "model 1: unknown model 'ggz'; expected one of beckmann, blinn-phong, ggx, lambert, microfacet, phong"),
    ("m=lambert&m=ggx:alpha=-1", "model 2 (ggx).alpha: expected a number > 0, got -1.0"),
    ("m=ggx:alpha=abc", "model 1 (ggx).alpha: expected a number > 0, got 'abc'"),
    ("m=phong:kd=1.5", "model 1 (phong).kd: expected 3 numbers in [0, 1] (or one, for grey), got 1.5"),
    ("view=95", "view: expected a number in [0, 89.5], got 95.0"),
    ("light=1e", "light: expected a number in [0, 180], got '1e'"),
    ("radius=big", "radius: expected one of auto, linear, log, normalised, got 'big'"),
    ("exposure=x", "exposure='x': expected auto or a number of stops (e.g. 0, -1.5, 2)"),
    ("cos=yes", "cos: expected 0 or 1, got 'yes'"),
    ("zoom=2", "URL key 'zoom': unknown"),
])
def test_bad_queries_name_the_key_and_what_is_allowed(query, message):
    with pytest.raises(UserError) as err:
        X.parse_query(query)
    assert str(err.value).startswith(message)


def test_plot_command_draws_the_same_models_and_settings():
    state = X.parse_query("m=ggx:alpha=0.3,kd=0.2&m=blinn-phong:exponent=80&view=30&light=60&light_phi=10&phi_d=80"
                          "&radius=log")
    words = shlex.split(X.plot_command(state))
    assert words[:2] == ["brdfkit", "plot"]
    args = build_parser().parse_args(words[1:])
    primary = _primary_model(args)
    compared = [S.parse_spec(t) for t in args.compare]
    assert (primary, *compared) == state.models
    assert args.inherit == "none" and args.kind == "all"
    assert (float(args.theta_view), float(args.theta_light), float(args.phi_light), float(args.phi_d)) == (
        30.0, 60.0, 10.0, 80.0)
    assert args.radius == "log" and args.exposure == "auto"


def test_material_snippet_loads_as_the_same_models():
    state = X.parse_query("m=ggx:alpha=0.3,fresnel.type=conductor,fresnel.material=Au&m=lambert:albedo=0.8,0.5,0.2")
    table = tomllib.loads(X.material_snippet(state))["materials"]
    assert [from_spec(table[f"explore-{i + 1}"]) for i in range(2)] == list(state.models)


def _decoded(a: dict) -> np.ndarray:
    import base64

    return np.frombuffer(base64.b64decode(a["f64"]), dtype="<f8").reshape(a["shape"])


def test_views_are_the_plot_data():
    from brdfkit.plot import data as D

    state = X.parse_query("m=ggx:alpha=0.2&m=lambert&radius=linear&view=30")
    polar = V.polar(state)
    d = D.polar_slice_data(state.models[0], theta_view_deg=30.0)
    assert np.allclose(np.radians(_decoded(polar["curves"][0]["theta_deg"])), d.theta, rtol=1e-14, atol=0)
    assert np.array_equal(_decoded(polar["curves"][0]["f"]), d.values) and polar["scale"] == "linear"
    albedo = V.albedo(state)["curves"][1]
    assert np.allclose(albedo["albedo"], 0.5, atol=1e-6)
    assert np.allclose(albedo["lost"], 0.5, atol=1e-6)


def test_stand_ins_offered_are_those_of_another_kind():
    from brdfkit.fit import STAND_INS

    assert X.stand_in_names(S.parse_spec("ggx")) == ("lambert", "phong", "phong:form=classic", "blinn-phong",
                                                     "blinn-phong:form=classic")
    assert X.stand_in_names(S.parse_spec("phong:form=classic")) == ("lambert", "blinn-phong",
                                                                    "blinn-phong:form=classic", "ggx", "beckmann")
    assert X.stand_in_names(S.parse_spec("lambert")) == tuple(n for n in STAND_INS if n != "lambert")


def test_a_stand_in_is_the_model_brdfkit_fit_gives():
    from brdfkit.fit import fit

    truth = X.parse_model("ggx:alpha=0.2,kd=0.5,fresnel.type=schlick,fresnel.f0=0.3", index=0)
    got = X.stand_in(truth, "blinn-phong")
    expected = fit("blinn-phong", to=truth)
    assert got["residual"] == expected.residual and got["parameters"] == expected.parameters
    # the model the page adds (from the spec it shows, 10 significant digits) is the fitted one
    added = X.parse_model(got["spec"], index=0)
    assert added.model == expected.brdf.model == "blinn-phong"
    for key, value in expected.brdf.params().items():
        if isinstance(value, str):
            assert added.params()[key] == value, key
        else:
            np.testing.assert_allclose(added.params()[key], value, rtol=1e-9, atol=0, err_msg=key)
    assert {S.parse_spec(got["name"]).model} == {"blinn-phong"}


@pytest.mark.parametrize("query, message", [
    ("m=ggx&of=2", "of: expected a model number from 1 to 1, got '2'"),
    ("m=ggx&of=x", "of: expected a model number from 1 to 1, got 'x'"),
    ("m=ggx&m=ggx&m=ggx&m=ggx&of=1", "model 1: its 5 stand-ins (lambert, phong, phong:form=classic, blinn-phong, "
     "blinn-phong:form=classic) would make 9 models; at most 8 (remove some first)"),
    ("m=ggx", "of: expected one model number (of=1 for the first model)"),
])
def test_stand_ins_of_a_bad_request_are_one_line(query, message):
    import json

    from brdfkit.explore.server import stand_in_plan

    assert stand_in_plan(query) == (400, json.dumps({"error": message}, separators=(",", ":")))


@pytest.mark.slow  # the full quadrature of six lobes: ~3 s
def test_the_albedo_view_is_within_its_stated_accuracy_of_the_full_quadrature():
    from brdfkit.brdf.hemisphere import directional_albedo
    from brdfkit.plot import data as D

    # ALBEDO_QUADRATURE's stated bound, 1e-5; Beckmann α 0.02 is the worst case measured (8.4e-6)
    for spec in ("ggx:alpha=0.01", "ggx:alpha=0.2,kd=0.5", "blinn-phong:exponent=1000", "phong:exponent=5",
                 "beckmann:alpha=0.02", "lambert"):
        model = S.parse_spec(spec)
        view = V.albedo(X.parse_query(f"m={spec}&channel=R"))["curves"][0]["albedo"]
        full = [directional_albedo(model, np.radians(t))[0] for t in D.ALBEDO_THETAS_DEG]
        assert np.max(np.abs(np.array(view) - full)) <= 1e-5, spec
        assert not np.array_equal(view, full)  # it is a cheaper rule, not the full one


@pytest.mark.parametrize("option, value, message", [
    ("--phi-light", "400", "--phi-light: expected a number in [-360, 360], got 400.0"),
    ("--phi-d", "x", "--phi-d: expected a number in [0, 360], got 'x'"),
])
def test_plot_takes_the_light_phi_and_phi_d_the_page_exports(capsys, tmp_path, option, value, message):
    from brdfkit.cli import main

    out = tmp_path / "x.png"
    assert main(["plot", "lambert", option, value, "--kind", "sphere", "-o", str(out)]) == 2
    assert capsys.readouterr().err == f"brdfkit plot: error: {message}\n"
    assert not out.exists()
