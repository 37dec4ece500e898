"""One vocabulary for metrics: every name and alias of the registry (compare/metrics.py) is accepted by every
option that takes a metric, and a wrong name gets one line that lists what is allowed."""

from __future__ import annotations

import re

import numpy as np
import pytest

from brdfkit.cli import main
from brdfkit.compare.metrics import METRICS, MetricSpec, check_metric_names, heading, metric_name, register_metric
from brdfkit.errors import UserError
from brdfkit.plan.decide import parse_target
from brdfkit.plan.predict import PLAN_METRICS

#: (registry name, a spelling of it): every name and alias, in lower and upper case.
SPELLINGS = [(n, s) for n, spec in METRICS.items() for a in (n, *spec.aliases) for s in (a, a.upper())]
WRONG = "flp"
#: The head of a sweep file that varies one parameter (so that it may have [[plots]]).
GRID = 'scenes = ["sphere-point"]\n[grid]\n"local.spp" = [1, 2]\n'


def _one_line_listing(err: str, names) -> None:
    assert "\n" not in err.strip(), err
    for n in names:
        assert n in err, (n, err)
        for a in METRICS[n].aliases:
            assert a in err, (a, err)


def test_the_registry_gives_the_aliases_the_old_tables_disagreed_on():
    assert metric_name("de") == metric_name("deltae") == metric_name("delta_e") == "delta_e2000"
    assert metric_name("flip") == "flip_ldr"
    assert METRICS["flip_ldr"].label == "LDR-FLIP"


@pytest.mark.parametrize("name, text", SPELLINGS)
def test_every_spelling_names_its_metric(name, text):
    assert metric_name(text) == name
    assert check_metric_names([text]) == [name]


@pytest.mark.parametrize("name, text", SPELLINGS)
def test_fail_on_takes_every_spelling(name, text):
    from brdfkit.cli.compare import parse_criterion

    assert parse_criterion(f"{text}>0.5") == (name, ">", 0.5)


@pytest.mark.parametrize("name, text", [(n, s) for n, s in SPELLINGS if n in PLAN_METRICS])
def test_target_takes_every_spelling_of_a_planned_metric(name, text):
    assert parse_target(f"{text}=0.5") == (name, 0.5)


@pytest.mark.parametrize("name, text", [(n, s) for n, s in SPELLINGS if n not in PLAN_METRICS])
def test_target_refuses_a_metric_the_planner_does_not_predict(name, text):
    with pytest.raises(UserError, match=r"^--target: metric .* is not offered here; choose from flip_ldr") as err:
        parse_target(f"{text}=0.5")
    _one_line_listing(str(err.value), PLAN_METRICS)


@pytest.mark.parametrize("name, text", SPELLINGS)
def test_sweep_files_take_every_spelling(name, text):
    from brdfkit.sweep import loads_spec

    s = loads_spec(f'{GRID}[compare]\nmetrics = ["{text}"]\n[[plots]]\nx = "local.spp"\nmetrics = ["{text}"]\n',
                   label="s.toml")
    assert s.points[0].compare["metrics"] == [name]
    assert s.plots[0]["metrics"] == [name]


def test_test_bounds_take_aliases():
    from brdfkit.testing.decision import match_reference

    rng = np.random.default_rng(1)
    ref = rng.uniform(0.2, 0.8, size=(24, 24, 3)).astype(np.float32)
    by_alias = match_reference(ref * 1.01, ref, metrics={"flip": 0.5, "DE": 20.0, "deltae": 20.0})
    assert [c.name for c in by_alias.criteria if c.name != "tolerance"] == ["flip_ldr", "delta_e2000"]
    assert all(c.passed for c in by_alias.criteria if c.name != "tolerance")


def test_a_wrong_name_gets_one_line_listing_what_is_allowed():
    from brdfkit.cli.compare import parse_criterion
    from brdfkit.sweep import loads_spec
    from brdfkit.testing.decision import match_reference

    attempts = {
        "--target": (lambda: parse_target(f"{WRONG}=0.1"), PLAN_METRICS),
        "--fail-on": (lambda: parse_criterion(f"{WRONG}>0.1"), list(METRICS) + ["significant"]),
        "--metrics": (lambda: check_metric_names([WRONG], name="--metrics"), list(METRICS)),
        "compare.metrics": (lambda: loads_spec(f'scenes = ["sphere-point"]\n[compare]\nmetrics = ["{WRONG}"]\n',
                                               label="s.toml"), list(METRICS)),
        "metrics[": (lambda: match_reference(np.ones((4, 4, 3)), np.ones((4, 4, 3)), metrics={WRONG: 0.1}),
                     list(METRICS)),
    }
    for option, (attempt, names) in attempts.items():
        with pytest.raises(UserError) as err:
            attempt()
        text = str(err.value)
        assert option in text and f"'{WRONG}'" in text and "did you mean 'flip'?" in text, text
        _one_line_listing(text, [n for n in names if n in METRICS])


def test_sweep_plots_refuse_a_metric_that_is_not_compared():
    from brdfkit.sweep import loads_spec

    with pytest.raises(UserError, match=r"plots\[0\]\.metrics\[0\]: metric 'ssim' is not offered here; "
                                         r"choose from flip_ldr \(flip\)$"):
        loads_spec(f'{GRID}[compare]\nmetrics = ["flip"]\n[[plots]]\nx = "local.spp"\nmetrics = ["ssim"]\n',
                   label="s.toml")


@pytest.mark.parametrize("argv", [["plan", "sphere-point", "--target", "ssim=0.9"],
                                  ["plan", "sphere-point", "--target", f"{WRONG}=0.02"]])
def test_the_command_line_says_it_in_one_line(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(r"--target: .*choose from flip_ldr \(flip\), delta_e2000", err), err


def test_labels_are_the_registrys_everywhere(tmp_path):
    """The sweep's plots and the report's accuracy chart name each metric by its registry label."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    from brdfkit.report.figures import ERROR_AXES, accuracy_vs_time
    from brdfkit.sweep.plots import draw

    df = pd.DataFrame({"x": [1.0, 2.0, 4.0], "flip_ldr": [0.1, 0.05, 0.02], "psnr": [20.0, 25.0, 30.0]})
    for metric in ("flip_ldr", "psnr"):
        fig, _ = draw(df, {"x": "x", "series": []}, metric, METRICS[metric].higher_is_better)
        assert fig.axes[0].get_ylabel().startswith(heading(metric) + " (")
        assert fig.axes[0].get_title().startswith(heading(metric))
        plt.close(fig)
    rows = pd.DataFrame({"method": ["local", "local"], "seconds": [0.1, 0.2], "flip_ldr": [0.1, 0.05],
                         "ssim": [0.9, 0.95]})
    fig = accuracy_vs_time(rows, title="t")
    assert [ax.get_ylabel() for ax in fig.axes[:len(ERROR_AXES)]] == ["LDR-FLIP", "1 − SSIM"]
    assert [ax.get_ylabel() for ax in fig.axes[:len(ERROR_AXES)]] == [METRICS[m].gap_label for m in ERROR_AXES]
    plt.close(fig)


def test_a_registered_alias_may_not_shadow_another_metric():
    spec = MetricSpec(lambda r, t, *, mask=None: None, False, "linear", "", "X", aliases=("de",))
    with pytest.raises(ValueError, match="'de' already names 'delta_e2000'"):
        register_metric("x_metric", spec)
    assert "x_metric" not in METRICS


def test_fit_metric_reads_the_registry():
    """``brdfkit fit --space image --metric``: a wrong name is refused before anything renders."""
    from brdfkit.brdf import Lambert
    from brdfkit.fit.image_space import problem

    with pytest.raises(UserError, match=rf"^--metric: unknown metric '{WRONG}'; choose from flip_ldr \(flip\), .*"
                                        r"did you mean 'flip'\?$"):
        problem(Lambert(0.5), metric=WRONG)


def test_the_reports_time_to_reach_table_reads_label_and_direction_from_the_registry():
    import pandas as pd

    from brdfkit.report.write import time_to_reach_table

    df = pd.DataFrame({"method": ["a", "a", "b"], "seconds": [1.0, 2.0, 3.0], "flip_ldr": [0.1, 0.04, 0.2],
                       "ssim": [0.9, 0.96, 0.5]})
    t = time_to_reach_table(df).set_index("method")
    assert list(t.columns) == ["time to LDR-FLIP ≤ 0.05 [s]", "time to SSIM ≥ 0.95 [s]", "best LDR-FLIP", "best SSIM"]
    assert t.loc["a"].tolist() == [2.0, 2.0, 0.04, 0.96]  # SSIM is reached from above, FLIP from below
    assert t.loc["b"].isna().tolist() == [True, True, False, False]
