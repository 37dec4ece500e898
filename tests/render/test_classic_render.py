"""The lecture's classic equation as a render (issue 12 §1): ``ka`` ≠ ``kd``, coloured point lights at
finite distances with the lecture's attenuation 1/(a + b·d + c·d²), an eye at a finite position, the
classic form chosen in the scene file — worked by hand below, with plain arithmetic, not by brdfkit.

    I = ka·Ia + Σ_l Il/(a + b·d + c·d²) · (kd·(n·l) + ks·(r·v)^n),   r = 2(n·l)n − l
"""

from __future__ import annotations

import math
import re

import numpy as np

from brdfkit.cli import main
from brdfkit.io import read_exr
from brdfkit.plan import plan
from brdfkit.render.local import LocalRenderer
from brdfkit.scene import load_scene, loads

# The point P the camera looks at, on the plane z = 0 (normal +z), and the eye E.
P = (0.25, 0.5, 0.0)
EYE = (1.0, -2.0, 3.0)
KD, KS, KA, EXPONENT = (0.5, 0.3, 0.2), (0.4, 0.4, 0.1), (0.1, 0.6, 0.7), 10
IA = (0.3, 0.2, 0.1)
# (position, Il, [a, b, c]) of each point light; the third is below the plane (n·l < 0: nothing).
LIGHTS = [((2.0, 1.0, 2.0), (4.0, 2.0, 1.0), (1.0, 0.5, 0.25)),
          ((-1.0, 2.0, 1.5), (0.0, 3.0, 3.0), (0.5, 0.0, 1.0)),
          ((0.0, -0.5, 1.0), (1.0, 1.0, 0.0), (0.0, 1.0, 0.0)),
          ((0.25, 0.5, -1.0), (9.0, 9.0, 9.0), (1.0, 0.0, 0.0))]

SCENE = f"""
name = "worked-example"
[local]
form = "classic"
[camera]
type = "perspective"
origin = {list(EYE)}
target = {list(P)}
fov = 0.001        # one pixel that sees (almost) only P: its footprint is ~3e-5 wide
width = 1
height = 1
[[shapes]]
type = "rectangle"
to_world = {{ scale = 4 }}
material = {{ model = "phong", form = "classic", kd = {list(KD)}, ks = {list(KS)}, ka = {list(KA)}, exponent = {EXPONENT} }}
[[lights]]
type = "ambient"
radiance = {list(IA)}
""" + "".join(f"""
[[lights]]
type = "point"
position = {list(pos)}
intensity = {list(il)}
attenuation = {list(att)}
""" for pos, il, att in LIGHTS)


def _by_hand() -> list[float]:
    """The equation, channel by channel, with nothing but arithmetic."""
    n = (0.0, 0.0, 1.0)
    dot = lambda a, b: a[0] * b[0] + a[1] * b[1] + a[2] * b[2]  # noqa: E731
    sub = lambda a, b: (a[0] - b[0], a[1] - b[1], a[2] - b[2])  # noqa: E731
    ev = sub(EYE, P)
    v = tuple(x / math.sqrt(dot(ev, ev)) for x in ev)
    out = [KA[c] * IA[c] for c in range(3)]
    for pos, il, (a, b, c_) in LIGHTS:
        dl = sub(pos, P)
        d = math.sqrt(dot(dl, dl))
        l = tuple(x / d for x in dl)
        nl = dot(n, l)
        if nl <= 0:
            continue
        r = tuple(2 * nl * n[k] - l[k] for k in range(3))
        spec = max(dot(r, v), 0.0) ** EXPONENT
        att = 1.0 / (a + b * d + c_ * d * d)
        for ch in range(3):
            out[ch] += il[ch] * att * (KD[ch] * nl + KS[ch] * spec)
    return out


def test_worked_example_with_ka_attenuation_and_a_finite_eye(tmp_path):
    expect = np.array(_by_hand())
    # Non-trivial: every light that can contributes, and ka ≠ kd matters.
    assert expect.min() > 0.1 and np.all(np.abs(np.multiply(KA, IA) - np.multiply(KD, IA)) > 0.01)
    scene = loads(SCENE, label="worked.toml")
    # The path `brdfkit render` takes: the plan's switches, then the file's [local] form.
    effects = plan(scene).local_effects()
    assert effects.form == "classic"
    img = LocalRenderer(scene, effects=effects).render(spp=4, seed=3).image
    # The pixel's footprint moves l and v by ~1e-5 rad (measured: the pixel is within 1.1e-5 of the
    # hand value): 1e-4 leaves a margin, while a wrong falloff, ka or eye would be off by percents.
    np.testing.assert_allclose(img[0, 0], expect, rtol=1e-4)
    # Through the command line, too (--form physical gives the physical reading instead).
    path = tmp_path / "worked.toml"
    path.write_text(SCENE)
    assert main(["render", str(path), "-o", str(tmp_path / "c.exr"), "--spp", "4"]) == 0
    np.testing.assert_allclose(read_exr(tmp_path / "c.exr")[0, 0], expect, rtol=1e-4)
    assert main(["render", str(path), "-o", str(tmp_path / "p.exr"), "--spp", "4", "--form", "physical"]) == 0
    assert not np.allclose(read_exr(tmp_path / "p.exr")[0, 0], expect, rtol=0.05)


def test_brdfkit_render_classic_equation_gives_the_advertised_value(tmp_path, capsys):
    # classic-equation.toml works it out: direct (0.432, 0.380, 0.288) + ka·Ia with ka = kd = (0.12, 0.08, 0.04).
    by_hand = np.array([0.432 + 0.6 * 0.2, 0.380 + 0.4 * 0.2, 0.288 + 0.2 * 0.2])
    description = load_scene("classic-equation").description
    assert "brdfkit render classic-equation" in description
    stated = [float(x) for x in re.search(r"I = \(([^)]*)\)", description).group(1).split(",")]
    np.testing.assert_allclose(stated, by_hand, atol=5e-4)
    out = tmp_path / "ce.exr"
    assert main(["render", "classic-equation", "-o", str(out)]) == 0
    assert "classic form" in capsys.readouterr().out
    img = read_exr(out).reshape(-1, 3)
    np.testing.assert_allclose(img, np.broadcast_to(by_hand, img.shape), rtol=1e-5)
