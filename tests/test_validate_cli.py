"""``brdfkit validate``: exit codes, the CSV's columns and statuses, bad arguments."""

import math

import pandas as pd

import pytest

from brdfkit import cli
from brdfkit.brdf import MODELS, Lambert
from brdfkit.validate import cases as cases_mod
from brdfkit.cli.validate import COLUMNS


def test_a_passing_case_exits_0_and_writes_the_csv(tmp_path, capsys):
    out = tmp_path / "sub" / "v.csv"
    rc = cli.main(["validate", "--case", "lambert-white", "-o", str(out)])
    assert rc == 0
    df = pd.read_csv(out)
    assert tuple(df.columns) == COLUMNS
    assert set(df["check"]) == {"plugin_vs_formula", "float32_rounding", "chi2_pvalue", "weight_error",
                                "pdf_integral", "reciprocity", "albedo", "furnace_render", "mitsuba_builtin"}
    assert (df["status"] == "pass").all()
    assert sorted(df.loc[df["check"] == "chi2_pvalue", "view_deg"]) == [0.0, 45.0, 85.0]
    printed = capsys.readouterr().out
    assert "lambert-white" in printed and "furnace_render" in printed and str(out) in printed
    assert not list(out.parent.glob(".v.csv.*"))  # no temporary file left behind


def test_classic_violations_are_reported_not_failed(tmp_path):
    out = tmp_path / "v.csv"
    assert cli.main(["validate", "--case", "phong-classic-n20", "--no-render", "-o", str(out)]) == 0
    df = pd.read_csv(out).set_index("check")
    assert df.loc["reciprocity", "status"] == "not claimed" and df.loc["reciprocity", "value"] > 1e-3
    assert df.loc["albedo", "status"] == "not claimed" and df.loc["albedo", "value"] > 1.0


class _Leaky(Lambert):
    """A deliberately broken model: its pdf is 10 % too small, so samples and pdf disagree."""

    model = "leaky-lambert-test"

    def _pdf(self, ops, l, v):
        return super()._pdf(ops, l, v) * 0.9


def test_a_failing_physically_based_case_exits_1(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(MODELS, _Leaky.model, _Leaky)
    broken = cases_mod.Case("leaky", {"model": _Leaky.model, "albedo": 0.5}, views_deg=(30.0,))
    monkeypatch.setattr(cases_mod, "CASES", cases_mod.CASES + (broken,))
    out = tmp_path / "v.csv"
    assert cli.main(["validate", "--case", "leaky", "--no-render", "-o", str(out)]) == 1
    df = pd.read_csv(out).set_index("check")
    assert df.loc["pdf_integral", "status"] == "FAIL"
    assert math.isclose(df.loc["pdf_integral", "value"], 0.1, abs_tol=1e-3)
    assert df.loc["chi2_pvalue", "status"] == "FAIL"
    assert "FAIL leaky pdf_integral" in capsys.readouterr().err


def test_unknown_case_is_a_user_error(tmp_path, capsys):
    assert cli.main(["validate", "--case", "nope", "-o", str(tmp_path / "v.csv")]) == 2
    err = capsys.readouterr().err
    assert "--case: case 'nope': unknown; allowed:" in err and "lambert-grey" in err
    assert not (tmp_path / "v.csv").exists()


def test_list(capsys):
    assert cli.main(["validate", "--list"]) == 0
    assert "lambert-grey" in capsys.readouterr().out


def test_blinn_phongs_approximate_form_claims_reciprocity_but_not_albedo(tmp_path):
    # (n+8)/(8π) keeps the lobe symmetric in l and v, and overshoots albedo 1: one claimed, one reported.
    out = tmp_path / "v.csv"
    assert cli.main(["validate", "--case", "blinn-approx-n50", "--no-render", "-o", str(out)]) == 0
    df = pd.read_csv(out).set_index("check")
    assert df.loc["reciprocity", "status"] == "pass"
    assert df.loc["albedo", "status"] == "not claimed" and df.loc["albedo", "value"] > 1.0


def test_a_case_whose_model_is_not_registered_is_an_error_not_an_omission(monkeypatch):
    orphan = cases_mod.Case("orphan", {"model": "no-such-model-test"})
    monkeypatch.setattr(cases_mod, "CASES", cases_mod.CASES + (orphan,))
    with pytest.raises(LookupError, match=r"case 'orphan': model 'no-such-model-test' is not registered"):
        cases_mod.select_cases()
    with pytest.raises(LookupError, match="orphan"):
        cases_mod.select_cases(["lambert-grey"])  # even when the orphan is not asked for


@pytest.mark.slow
def test_a_case_name_runs_exactly_that_case(tmp_path):
    out = tmp_path / "v.csv"
    assert cli.main(["validate", "--case", "ggx-a0.3-white", "--no-render", "-o", str(out)]) == 0
    assert set(pd.read_csv(out)["case"]) == {"ggx-a0.3-white"}  # no distribution checks tagging along


@pytest.mark.slow
def test_a_model_spec_is_a_case_of_its_own(tmp_path, capsys):
    import json

    out = tmp_path / "v.csv"
    assert cli.main(["validate", "--case", "ggx:alpha=0.5", "--no-render", "-o", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["cases"] == ["ggx:alpha=0.5"] and result["failed"] == 0
    rows = {r["check"]: r for r in result["rows"]}
    assert rows["reciprocity"]["claimed"] and rows["chi2_pvalue"]["status"] == "pass"
    assert set(pd.read_csv(out)["case"]) == {"ggx:alpha=0.5"}


def test_a_classic_spec_claims_no_reciprocity():
    from brdfkit.validate.cases import case_from_spec

    assert not case_from_spec("phong:form=classic,kd=0.3,ks=0.6").reciprocal
    assert case_from_spec("phong:kd=0.3,ks=0.6").energy_conserving
    assert not case_from_spec("phong:kd=0.6,ks=0.6").energy_conserving
    lossless = case_from_spec("ggx:alpha=0.5,fresnel.type=one")
    assert lossless.lossless and not lossless.furnace_claimed
