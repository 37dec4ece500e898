"""A scene without a global-illumination counterpart (NPR, issue 12 §3) in the report: its render is
shown, it gets no reference and no metrics, and the report says why."""

from __future__ import annotations

import pandas as pd

from brdfkit.cli import main


def test_npr_scene_is_shown_without_metrics_and_says_so(tmp_path, capsys):
    store = tmp_path / "refs"
    assert main(["report", "--scenes", "npr-gooch", "--store", str(store), "-o", str(tmp_path / "r"),
                 "--no-progress"]) == 0
    assert "no GI counterpart" in capsys.readouterr().out
    assert not store.exists() or not any(store.iterdir())  # no reference was rendered for it
    html = (tmp_path / "r" / "index.html").read_text()
    md = (tmp_path / "r" / "report.md").read_text()
    assert 'id="npr-gooch"' in html and "No metrics" in html and "no global-illumination counterpart" in html
    assert "## npr-gooch" in md and "No metrics" in md
    df = pd.read_csv(tmp_path / "r" / "metrics.csv") if (tmp_path / "r" / "metrics.csv").stat().st_size > 1 else None
    assert df is None or "npr-gooch" not in set(df.get("scene", []))
