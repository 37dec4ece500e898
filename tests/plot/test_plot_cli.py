"""``brdfkit plot`` end to end, its model specs, and its error messages."""

from __future__ import annotations

import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from brdfkit.brdf import BlinnPhong, Microfacet
from brdfkit.brdf.fresnel import Schlick
from brdfkit.cli import main
from brdfkit.errors import UserError
from brdfkit.plot import spec as S

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


# --- specs ------------------------------------------------------------------------------------------

def test_split_spec_keeps_colour_commas_with_their_key():
    assert S.split_spec("ggx:alpha=0.2,kd=0.8,0.2,0.1:masking=height-correlated") == (
        "ggx", ["alpha=0.2", "kd=0.8,0.2,0.1", "masking=height-correlated"])
    assert S.split_spec("lambert") == ("lambert", [])


def test_parse_values_and_dotted_tables():
    assert S.parse_value("50") == 50.0
    assert S.parse_value("0.8, 0.2,0.1") == [0.8, 0.2, 0.1]
    assert S.parse_value("True") is True
    assert S.parse_value("classic") == "classic"
    got = S.parse_pairs(["alpha=0.3", "fresnel.type=schlick", "fresnel.f0=0.9"], where="x")
    assert got == {"alpha": 0.3, "fresnel": {"type": "schlick", "f0": 0.9}}
    assert S.parse_option_value("type=schlick,f0=0.9,0.5,0.1", where="--fresnel") == {
        "type": "schlick", "f0": [0.9, 0.5, 0.1]}


def test_aliases_build_the_microfacet_model():
    m = S.parse_spec("ggx:alpha=0.2,fresnel.type=schlick,fresnel.f0=0.5")
    assert m == Microfacet(distribution="ggx", alpha=0.2, fresnel=Schlick(0.5))
    assert S.parse_spec("beckmann:alpha=0.4").distribution == "beckmann"
    assert S.parse_spec("Blinn-Phong:exponent=50") == BlinnPhong(exponent=50.0)


@pytest.mark.parametrize("text, message", [
    ("gxx:alpha=0.2", r"--compare: unknown model 'gxx'; expected one of .*\bggx, lambert, microfacet\b"),
    ("ggx:alpha", r"--compare ggx:alpha: expected key=value"),
    ("ggx:alpha=0.2,alpha=0.3", r"parameter 'alpha' given twice"),
    ("ggx:distribution=beckmann", r"--compare ggx\.distribution: 'beckmann' contradicts the alias 'ggx'"),
    ("ggx:alpha=-1", r"--compare ggx\.alpha: expected .*got -1"),
    ("phong:alpha=0.1", r"--compare phong\.alpha: unknown parameter for model 'phong'; allowed: .*exponent"),
    ("phong:form=fancy", r"--compare phong\.form: expected one of .*'classic'.*, got 'fancy'"),
    (":alpha=1", r"--compare: expected MODEL\[:key=value,...\], got ':alpha=1'"),
])
def test_bad_specs_name_the_option_the_value_and_what_is_allowed(text, message):
    with pytest.raises(UserError, match=message):
        S.parse_spec(text, where="--compare")


# --- the command -------------------------------------------------------------------------------------

def test_the_call_a_user_expects(tmp_path, capsys):
    out = tmp_path / "lobes.png"
    rc = main(["plot", "blinn-phong", "--exponent", "50", "--compare", "ggx:alpha=0.2", "--out", str(out)])
    assert rc == 0
    assert out.read_bytes().startswith(PNG_SIGNATURE)
    assert capsys.readouterr().out.strip() == str(out)


@pytest.mark.parametrize("argv, name, check", [
    (["lambert", "albedo=0.8,0.5,0.2", "--kind", "albedo", "--channel", "r"], "a.svg",
     lambda b: ET.fromstring(b).tag.endswith("svg")),
    (["phong:exponent=20,form=classic", "--kind", "lobe3d", "--log", "--cos", "--theta-view", "60"], "l.pdf",
     lambda b: b.startswith(b"%PDF-")),
    (["beckmann", "--alpha", "0.3", "--fresnel", "type=conductor,eta=0.2,k=3", "--kind", "slice"], "s.png",
     lambda b: b.startswith(PNG_SIGNATURE)),
    (["ggx", "alpha=0.1", "--compare", "lambert", "--kind", "sphere", "--exposure", "-1"], "sp.png",
     lambda b: b.startswith(PNG_SIGNATURE)),
])
def test_each_kind_writes_its_file(tmp_path, argv, name, check):
    out = tmp_path / name
    assert main(["plot", *argv, "--out", str(out)]) == 0
    assert check(out.read_bytes())


@pytest.mark.parametrize("argv, message", [
    (["nope"], r"MODEL: unknown model 'nope'; expected one of .*lambert"),
    (["blinn-phong", "--exponent", "-3"], r"blinn-phong\.exponent: expected a number ≥ 0, got -3"),
    (["blinn-phong", "--alpha", "0.2"], r"blinn-phong\.alpha: unknown parameter for model 'blinn-phong'"),
    (["phong", "exponent=3", "--exponent", "4"], r"--exponent: parameter 'exponent' of phong given twice"),
    (["lambert", "--out", "x.jpg"],
     r"-o/--out x\.jpg: expected a file name ending in \.png or \.svg or \.pdf, got '\.jpg'"),
    (["lambert", "--channel", "alpha"], r"--channel: expected one of luminance, R, G, B, got 'alpha'"),
    (["lambert", "--theta-view", "90"], r"--theta-view: expected a number in \[0, 89\.5\], got 90"),
    (["lambert", "--theta-view", "steep"], r"--theta-view: expected a number in \[0, 89\.5\], got 'steep'"),
    (["lambert", "--theta-in", "90"], r"--theta-in: expected a number in \[0, 89\.5\], got 90"),
    (["lambert", "--theta-in", "30", "--theta-view", "30"],
     r"--theta-in: deprecated name of --theta-view; give only --theta-view"),
    (["lambert", "--kind", "sphere", "--theta-light", "200"],
     r"--theta-light: expected a number in \[0, 180\], got 200"),
    (["lambert", "--kind", "sphere", "--exposure", "lots"],
     r"--exposure='lots': expected auto or a number of stops"),
    (["lambert", "--kind", "sphere", "--exposure", "1e9"],
     r"--exposure='1e9': expected auto or a number of stops"),
    (["lambert", "--dpi", "5"], r"--dpi: expected a number in \[20, 600\], got 5"),
    (["lambert", "--radius", "sqrt"], r"--radius: expected one of auto, linear, log, normalised, got 'sqrt'"),
    (["lambert", "--radius", "linear", "--log"],
     r"--log: the same as --radius log, but --radius is 'linear'; give one of the two"),
    (["lambert", "--compare", "ggx", "--inherit", "some"],
     r"argument --inherit: invalid choice: 'some' \(choose from '?shared'?, '?none'?\)"),
    (["lambert", "--compare", "ggx:alpha=oops"], r"--compare ggx\.alpha: expected .*got 'oops'"),
])
def test_bad_calls_exit_2_with_one_line_and_write_nothing(tmp_path, capsys, argv, message):
    if "--out" not in argv:
        argv = [*argv, "--out", str(tmp_path / "p.png")]
    assert main(["plot", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("brdfkit plot: error: ") and err.count("\n") == 1
    assert re.search(message, err), err
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_a_user_error_has_no_traceback_from_the_installed_command(tmp_path):
    # The real entry point, in a fresh process: exit 2, one line, no traceback.
    proc = subprocess.run([sys.executable, "-m", "brdfkit.cli", "plot", "ggx", "--alpha", "x",
                           "--out", str(tmp_path / "p.png")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.startswith("brdfkit plot: error: ggx.alpha: expected")
    assert not list(tmp_path.iterdir())


@pytest.mark.slow  # ~1.7 s CPU (--cost-report): two figures saved at two resolutions
def test_dpi_sets_the_png_resolution(tmp_path):
    import struct

    sizes = []
    for dpi in ("50", "100"):
        out = tmp_path / f"p{dpi}.png"
        assert main(["plot", "lambert", "--kind", "albedo", "--dpi", dpi, "--out", str(out)]) == 0
        data = out.read_bytes()
        sizes.append(struct.unpack(">II", data[16:24]))  # the IHDR chunk's width and height
    assert sizes[1][0] == pytest.approx(2 * sizes[0][0], abs=2) and sizes[1][1] == pytest.approx(2 * sizes[0][1], abs=2)
