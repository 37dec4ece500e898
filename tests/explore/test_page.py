"""The explorer in real headless Chromium: one server and one browser for the module.

CI sets BRDFKIT_REQUIRE_BROWSER=1, so a missing browser fails these tests there; elsewhere they skip
with the reason (as tests/report does)."""

from __future__ import annotations

import base64
import io
import re
import time
from urllib.parse import urlsplit

import numpy as np
import pytest

from brdfkit.explore import state as X
from brdfkit.explore.server import Explorer
from browsers import need_browser

#: A browser's first load of the page (plotly.js, WebGL) takes a few seconds: the module is slow.
pytestmark = pytest.mark.slow


#: Longest wait for the page to draw a change (the first load compiles plotly's WebGL lobe).
WAIT_S = 30.0


@pytest.fixture(scope="module")
def server():
    with Explorer() as ex:
        yield ex


@pytest.fixture(scope="module")
def browser():
    need_browser()
    from brdfkit.report.browser import _driver

    drv = _driver(1400, 1000)
    yield drv
    drv.quit()


def wait(drv, script: str, what: str):
    end = time.monotonic() + WAIT_S
    while time.monotonic() < end:
        value = drv.execute_script(script)
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}; page error: {drv.execute_script('return explore.error')}")


def open_page(drv, server, query: str = "", *, reload: bool = False):
    """The page at ``query``: loaded as a URL (``reload``, or the first time), else shown by the open
    page's own ``explore.load`` (as a URL does, without reloading plotly.js each time)."""
    here = drv.current_url.startswith(server.url) and drv.execute_script("return !!(window.explore && explore.ready)")
    if reload or not here:
        drv.get(server.url + ("?" + query if query else ""))
        wait(drv, "return window.explore && explore.ready", "the page to start")
    else:
        drv.execute_async_script("const [q, done] = arguments; explore.load(q).then(() => done(true));", query)
    if not drv.execute_script("return explore.error"):
        wait_drawn(drv)


def wait_drawn(drv, views=("polar", "lobe", "slice", "sphere", "albedo")):
    """Until every view has drawn the latest change and the URL holds it (it follows the last change
    by a quarter of a second)."""
    js = ("return %s.every(v => explore.drawn[v] && explore.drawn[v].seq === explore.seq) && !explore.urlTimer"
          % list(views))
    wait(drv, js, f"{', '.join(views)} to draw")


def set_text(drv, element_id: str, value: str):
    drv.execute_script("const e = document.getElementById(arguments[0]); e.value = arguments[1];"
                       "e.dispatchEvent(new Event('change'));", element_id, value)


def polar_curves(drv):
    return drv.execute_script("return explore.polarData.curves"
                              ".map(c => ({theta: Array.from(c.theta), r: Array.from(c.r), f: Array.from(c.f)}))")


def eval_in_plane(model, theta_deg, view_deg):
    from brdfkit.plot.data import channel_values, view_direction

    t = np.radians(theta_deg)
    l = np.stack([np.sin(t), np.zeros_like(t), np.cos(t)], axis=-1)
    return channel_values(model.eval(l=l, v=view_direction(view_deg)), "luminance")


def test_moving_a_control_plots_what_eval_gives(browser, server):
    open_page(browser, server, "m=ggx:alpha=0.2&radius=linear&view=30")
    before = polar_curves(browser)[0]
    # the alpha slider, moved as a user drags it
    browser.execute_script("const s = document.getElementById('m0-alpha-slider'); s.value = '750';"
                           "s.dispatchEvent(new Event('input'));")
    wait_drawn(browser)
    alpha = float(browser.execute_script("return document.getElementById('m0-alpha').value"))
    assert alpha != 0.2
    assert f"alpha={alpha:g}" in urlsplit(browser.current_url).query
    after = polar_curves(browser)[0]
    model = X.parse_model(f"ggx:alpha={alpha}", index=0)
    expected = eval_in_plane(model, np.array(after["theta"]), 30.0)
    np.testing.assert_allclose(after["f"], expected, rtol=1e-12, atol=0)
    np.testing.assert_allclose(after["r"], expected, rtol=1e-12, atol=0)  # a linear radius is f itself
    assert not np.allclose(before["f"], after["f"])
    # typing a value does the same
    set_text(browser, "m0-alpha", "0.05")
    wait_drawn(browser)
    after = polar_curves(browser)[0]
    expected = eval_in_plane(X.parse_model("ggx:alpha=0.05", index=0), np.array(after["theta"]), 30.0)
    np.testing.assert_allclose(after["f"], expected, rtol=1e-12, atol=0)


def test_the_url_round_trips_the_state(browser, server):
    query = ("m=phong:exponent=20,kd=0.2&m=beckmann:alpha=0.3&view=20&light=60&light_phi=10&phi_d=80&radius=log"
             "&exposure=-1&channel=R&cos=1")
    open_page(browser, server, query, reload=True)
    assert urlsplit(browser.current_url).query == X.parse_query(query).query()
    controls = browser.execute_script(
        "return ['m0-exponent', 'm0-kd', 'm1-alpha', 'view-text', 'light-text', 'light_phi-text', 'phi_d-text', "
        "'radius', 'exposure', 'channel'].map(i => document.getElementById(i).value)"
        ".concat([document.getElementById('cos').checked])")
    assert controls == ["20", "0.2", "0.3", "20", "60", "10", "80", "log", "-1", "R", True]
    state = X.parse_query(query)
    assert browser.execute_script("return document.getElementById('plot-command').textContent") == X.plot_command(state)
    assert browser.execute_script("return document.getElementById('materials').textContent") == X.material_snippet(state)
    # a change made on the page is in the URL, and reloading that URL gives the same page
    set_text(browser, "view-text", "35")
    wait_drawn(browser, ("polar", "lobe"))
    changed = urlsplit(browser.current_url).query
    assert "view=35" in changed
    drawn = polar_curves(browser)
    browser.refresh()
    wait(browser, "return window.explore && explore.ready", "the reload")
    wait_drawn(browser)
    assert urlsplit(browser.current_url).query == changed
    assert polar_curves(browser) == drawn
    assert browser.execute_script("return explore.polarData.scale") == "log"


@pytest.mark.parametrize("query, message", [
    ("m=ggz", "model 1: unknown model 'ggz'; expected one of beckmann, blinn-phong, ggx, lambert, microfacet, phong; "
              "did you mean 'ggx'?"),
    ("m=ggx:alpha=-1", "model 1 (ggx).alpha: expected a number > 0, got -1.0"),
    ("m=ggx&view=4x5", "view: expected a number in [0, 89.5], got '4x5'"),
])
def test_bad_input_is_one_message_on_the_page_and_the_server_keeps_serving(browser, server, query, message):
    open_page(browser, server, query, reload=True)
    shown = wait(browser, "return !document.getElementById('error').hidden && "
                 "document.getElementById('error').textContent", "the error message")
    assert shown.splitlines()[0] == message
    # the server still serves: a good page draws
    open_page(browser, server, "m=lambert")
    assert browser.execute_script("return explore.error") is None
    assert len(polar_curves(browser)) == 1


def test_a_bad_value_typed_on_the_page_is_named_and_fixing_it_clears_it(browser, server):
    open_page(browser, server, "m=phong")
    set_text(browser, "m0-kd", "1.5")
    shown = wait(browser, "return explore.error", "the error message")
    assert shown == "model 1 (phong).kd: expected 3 numbers in [0, 1] (or one, for grey), got 1.5"
    assert not browser.execute_script("return document.getElementById('error').hidden")
    set_text(browser, "m0-kd", "0.25")
    wait_drawn(browser)
    assert browser.execute_script("return explore.error") is None
    assert browser.execute_script("return document.getElementById('error').hidden")


def test_two_models_overlaid_and_added_duplicated_removed(browser, server):
    open_page(browser, server, "m=blinn-phong:exponent=50&m=ggx:alpha=0.2&radius=linear")
    curves = polar_curves(browser)
    assert len(curves) == 2
    models = X.parse_query("m=blinn-phong:exponent=50&m=ggx:alpha=0.2").models
    for c, m in zip(curves, models):
        np.testing.assert_allclose(c["f"], eval_in_plane(m, np.array(c["theta"]), 45.0), rtol=1e-12, atol=0)
    assert browser.execute_script("return explore.lobeData.surfaces.length") == 2
    assert browser.execute_script("return document.querySelectorAll('#sphere img').length") == 2
    assert browser.execute_script("return explore.albedoData.curves.length") == 2
    assert browser.execute_script("return explore.sliceData.images.length") == 2
    browser.execute_script("document.querySelectorAll('#models .duplicate')[1].click()")
    wait_drawn(browser)
    assert urlsplit(browser.current_url).query.count("m=ggx:alpha=0.2") == 2
    browser.execute_script("document.querySelectorAll('#models .remove')[0].click()")
    wait_drawn(browser)
    assert urlsplit(browser.current_url).query.startswith("m=ggx:alpha=0.2&m=ggx:alpha=0.2")
    assert len(polar_curves(browser)) == 2


def _sphere_pixels(browser, i: int) -> np.ndarray:
    from PIL import Image

    src = browser.execute_script("return document.querySelectorAll('#sphere img')[arguments[0]].src", i)
    assert src.startswith("data:image/png;base64,")
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1]))).convert("RGB"))


def test_legends_show_whole_labels_and_a_typed_roughness_becomes_alpha(browser, server):
    open_page(browser, server, "m=ggx:alpha=0.2,kd=0.5,fresnel.type=schlick,fresnel.f0=0.3&m=phong:exponent=20")
    labels = browser.execute_script("return explore.lastLabels")
    assert len(labels[0]) > 80  # longer than the 70 characters the legends used to keep
    legend = browser.execute_script("return explore.polarData.legend")
    assert len(legend[0]) > 1  # wrapped, not cut: every character of each label is drawn
    assert ["".join(lines).replace(" ", "") for lines in legend] == [lab.replace(" ", "") for lab in labels]
    captions = browser.execute_script("return Array.from(document.querySelectorAll('#sphere figcaption'), e => e.textContent)")
    assert captions == labels
    # roughness typed: the model's own rule makes it alpha = roughness², and the controls show that
    set_text(browser, "m0-roughness", "0.5")
    wait_drawn(browser)
    assert browser.execute_script("return [document.getElementById('m0-alpha').value, "
                                  "document.getElementById('m0-roughness').value]") == ["0.25", ""]
    query = urlsplit(browser.current_url).query
    assert "alpha=0.25" in query and "roughness" not in query
    after = polar_curves(browser)[0]
    model = X.parse_model("ggx:alpha=0.25,kd=0.5,fresnel.type=schlick,fresnel.f0=0.3", index=0)
    np.testing.assert_allclose(after["f"], eval_in_plane(model, np.array(after["theta"]), 45.0), rtol=1e-12, atol=0)
    # so moving the alpha slider next sends alpha alone (not alpha and roughness: the model refuses both)
    browser.execute_script("const s = document.getElementById('m0-alpha-slider'); s.value = '600';"
                           "s.dispatchEvent(new Event('input'));")
    wait_drawn(browser)
    assert browser.execute_script("return explore.error") is None


def test_the_lit_sphere_updates_with_the_light(browser, server):
    from brdfkit.display import display_u8
    from brdfkit.plot import data as D
    from brdfkit.plot.figures import sphere_exposure

    open_page(browser, server, "m=ggx:alpha=0.2,kd=0.5")
    before = _sphere_pixels(browser, 0)
    browser.execute_script("const s = document.getElementById('light'); s.value = '100';"
                           "s.dispatchEvent(new Event('input'));")
    wait_drawn(browser, ("sphere",))
    assert "light=100" in urlsplit(browser.current_url).query
    after = _sphere_pixels(browser, 0)
    assert not np.array_equal(before, after)
    # the page shows the lit sphere of brdfkit plot at that light, at its auto exposure
    model = X.parse_model("ggx:alpha=0.2,kd=0.5", index=0)
    sphere = D.lit_sphere_data(model, light_theta_deg=100.0, light_phi_deg=135.0, size=after.shape[0])
    exposure, _ = sphere_exposure([sphere], "auto")
    assert np.array_equal(after, display_u8(sphere.radiance, exposure=exposure))
    # dragging on the sphere moves the light to the normal under the pointer (here: its centre, θ = 0)
    from selenium.webdriver.common.action_chains import ActionChains

    img = browser.find_element("css selector", "#sphere img")
    ActionChains(browser).move_to_element(img).click_and_hold().release().perform()
    wait(browser, "return document.getElementById('light-text').value === '0'", "the light to follow the pointer")
    wait_drawn(browser, ("sphere",))


def test_no_request_leaves_the_machine_and_every_view_exports_a_png(browser, server):
    browser.get_log("browser")  # what earlier tests left (their 400s were meant)
    open_page(browser, server, reload=True)
    origin = server.url.rstrip("/")
    urls = browser.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
    assert urls and all(u.startswith(origin) or u.startswith("data:") for u in urls), urls
    for view in ("polar", "lobe", "slice", "sphere", "albedo"):
        png = browser.execute_async_script("const [view, done] = arguments; explore.exportPng(view).then(done);", view)
        assert png.startswith("data:image/png;base64,") and len(png) > 2000, view
    errors = [e["message"] for e in browser.get_log("browser") if e.get("level") == "SEVERE"]
    assert errors == []


def test_dragging_v_on_the_half_disc_sets_the_view(browser, server):
    from selenium.webdriver.common.action_chains import ActionChains

    open_page(browser, server, "m=lambert&view=45")
    pad = browser.find_element("css selector", "#view-pad")
    # straight up from the centre of the half disc: the normal, θ view = 0
    w, h = pad.size["width"], pad.size["height"]
    ActionChains(browser).move_to_element_with_offset(pad, 0, -h // 2 + 8).click_and_hold().release().perform()
    wait(browser, "return document.getElementById('view-text').value === '0'", "the view to follow the pointer")
    wait_drawn(browser, ("polar", "lobe"))
    assert "view=0" in urlsplit(browser.current_url).query
    assert browser.execute_script("return explore.polarData.view") == 0


def test_fitted_stand_ins_one_click_away(browser, server):
    from brdfkit.fit import fit
    from brdfkit.plot import spec as S

    truth_spec = "ggx:alpha=0.2,kd=0.5,fresnel.type=schlick,fresnel.f0=0.3"
    open_page(browser, server, f"m={truth_spec}&radius=linear")
    browser.execute_script("document.querySelector('#models .stand-ins').click()")
    wait(browser, "return explore.models.length === 6", "the stand-ins to be added")
    wait_drawn(browser)
    truth = X.parse_model(truth_spec, index=0)
    names = X.stand_in_names(truth)
    curves = polar_curves(browser)
    assert len(curves) == 1 + len(names)
    notes = browser.execute_script("return Array.from(document.querySelectorAll('#models .fit'), e => e.textContent)")
    labels = browser.execute_script("return explore.lastLabels")
    query = urlsplit(browser.current_url).query
    for i, name in enumerate(names, start=1):
        expected = fit(name, to=truth)
        # labelled as a fit, with its residual, on its card and in the legend
        shown = float(f"{expected.residual:.3g}")  # three significant digits
        note = re.fullmatch(rf"fit \({re.escape(name)}\) to (\S+): residual (\S+) \(relative RMS of f·cos θl\)",
                            notes[i - 1])
        assert note, notes[i - 1]
        assert X.parse_model(note[1], index=0) == truth and float(note[2]) == shown
        assert float(re.fullmatch(r".* — fit, residual (\S+)", labels[i])[1]) == shown
        # plotted: eval of the fit's parameters (as the page holds them: 10 significant digits)
        np.testing.assert_allclose(curves[i]["f"], eval_in_plane(expected.brdf, np.array(curves[i]["theta"]), 45.0),
                                   rtol=1e-8, atol=0)
        assert f"m={S.spec_text(X.parse_model(S.spec_text(expected.brdf), index=0))}" in query
    # editing a stand-in's value makes it a model like any other (no longer labelled a fit)
    set_text(browser, "m1-albedo", "0.3")
    wait_drawn(browser)
    assert len(browser.execute_script("return Array.from(document.querySelectorAll('#models .fit'))")) == len(names) - 1
    # too many: one line on the page, nothing added
    browser.execute_script("document.querySelector('#models .stand-ins').click()")
    wait(browser, "return explore.error", "the error line")
    assert browser.execute_script("return explore.error").startswith("model 1: its 5 stand-ins")
    assert browser.execute_script("return explore.models.length") == 6
