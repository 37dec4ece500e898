"""Stand-ins against one truth in the report: the model step, the correctness pair on the truths, the
first screen's table and each stand-in model's local time."""

from __future__ import annotations

import numpy as np
import pytest

from brdfkit.scene import loads

SCENE = """
name = "stand-ins"
[camera]
origin = [0, 0, 5]
target = [0, 0, 0]
fov = 40
width = 48
height = 24
[materials]
truth = { model = "ggx", alpha = 0.2, kd = 0.1, fresnel = { type = "schlick", f0 = 0.5 } }
bp = { model = "blinn-phong", kd = 0.1, ks = 0.5, exponent = 40, truth = "truth" }
ph = { model = "phong", kd = 0.1, ks = 0.5, exponent = 12, truth = "truth" }
[[shapes]]
type = "sphere"
name = "left"
center = [-1.1, 0, 0]
material = "bp"
[[shapes]]
type = "sphere"
name = "right"
center = [1.1, 0, 0]
material = "ph"
[[lights]]
type = "point"
position = [0, 3, 4]
intensity = 30
"""


def test_drawn_by_puts_one_models_stand_in_on_every_truth():
    from brdfkit.report.standins import drawn_by

    scene = loads(SCENE)
    only_phong = drawn_by(scene, "Phong")
    assert [s.material.model for s in only_phong.shapes] == ["phong", "phong"]
    assert all(s.truth is not None for s in only_phong.shapes)
    assert drawn_by(scene, "GGX") is None  # no GGX stand-in in the scene


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from brdfkit.report.suite import SuiteOptions, run_scene

    return run_scene(loads(SCENE), SuiteOptions(ladder=(1, 8), reference_spp=64,
                                                store=tmp_path_factory.mktemp("store"), progress=False))


@pytest.mark.slow
def test_the_model_step_is_each_stand_in_against_its_truth_both_local(run):
    from brdfkit.compare import compare
    from brdfkit.plan import plan
    from brdfkit.render.local import LocalRenderer
    from brdfkit.report.questions import CORRECTNESS_SPP, MODEL_STEP
    from brdfkit.report.suite import LOCAL_SEED

    scene = run.scene
    step = next(s for s in run.questions.steps if s.effect == MODEL_STEP)
    fx = plan(scene).local_effects(form="physical", shading="phong", interpolation="perspective")
    truth = LocalRenderer(scene.with_truths(), effects=fx).render(spp=CORRECTNESS_SPP, seed=LOCAL_SEED).image
    stand_in = LocalRenderer(scene, effects=fx).render(spp=CORRECTNESS_SPP, seed=LOCAL_SEED).image
    want = compare(truth, stand_in, metrics=["flip_ldr"], exposure=run.exposure, mask=run.mask)["flip_ldr"].value
    assert step.value("all") == pytest.approx(want, rel=0.02)
    assert step.value("object:0") > 0.01 and step.value("object:1") > 0.01  # neither stand-in is its truth
    # The correctness pair draws the truths on both sides: the local renderer is right about them.
    assert run.questions.check.agrees("all")


@pytest.mark.slow
def test_first_screen_names_the_closest_stand_in_and_each_models_time(run):
    from brdfkit.report.overview import stand_in_table

    headers, rows, notes = stand_in_table([run])
    assert len(rows) == 1 and notes == []  # one truth: nothing shared to factor out
    assert headers[2:4] == ["Blinn-Phong: model step · gap · time", "Phong: model step · gap · time"]
    (scene, _), (truth, _), bp, ph, (closest, cls), (transport, _) = rows[0]
    assert scene == "stand-ins" and truth.startswith("GGX alpha 0.2")
    step = next(s for s in run.questions.steps if s.effect.startswith("model"))
    values = {o.model: step.value(f"object:{o.index}") for o in run.objects}
    best = min(values, key=values.get)
    assert closest.startswith(f"{best} ({values[best]:.3g})") and cls == "good"
    cell = {"Blinn-Phong": bp, "Phong": ph}
    for m, (text, css) in cell.items():
        assert text.startswith(f"{values[m]:.3g} · ") and text.endswith(" ms")
        assert (css == "good") == (m == best or "ties" in closest)
    assert set(run.stand_in_seconds) == {"Phong", "Blinn-Phong"}
    assert all(t > 0 for t in run.stand_in_seconds.values())
    assert transport.startswith("interreflection") or transport == "none"


def test_truths_that_share_most_parameters_are_told_apart_by_the_rest():
    from brdfkit.report.overview import _parts

    name, parts = _parts("GGX: alpha 0.81, kd 0, Fresnel conductor, F0 [0.952, 0.62, 0.511]")
    assert name == "GGX" and parts == ["alpha 0.81", "kd 0", "Fresnel conductor", "F0 [0.952, 0.62, 0.511]"]
