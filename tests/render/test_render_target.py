"""``brdfkit render SCENE --target METRIC=VALUE [--verify]`` (issue 20 §3): the planner's cheapest
configuration rendered, its predicted error printed, and with --verify the measured one."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from brdfkit.cli import main
from scenes import tiny_scene_toml


@pytest.fixture
def scene_file(tmp_path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(tiny_scene_toml(width=24, height=16))
    return path


@pytest.mark.slow  # plans (pilots, local renders) and verifies against a 1024-spp truth: ~15 s on 2 cores
def test_render_to_a_target_prints_the_predicted_and_the_verified_error(scene_file, tmp_path, capsys):
    out = tmp_path / "chosen.exr"
    assert main(["render", str(scene_file), "--target", "flip=0.05", "--verify", "--json", "-o", str(out)]) == 0
    r = json.loads(capsys.readouterr().out)
    t, v = r["target"], r["verify"]
    assert t["metric"] == "flip_ldr" and t["target"] == 0.05
    assert r["renderer"] == t["renderer"] in ("local", "mitsuba") and r["spp"] == t["settings"]["spp"]
    # The chosen configuration meets the target by its bound, and is the cheaper one that does.
    assert 0 <= t["predicted"] <= t["bound"] <= 0.05
    alt = t["alternative"]
    assert alt["bound"] > 0.05 or t["seconds"] <= alt["seconds"]
    # A scene file has no committed reference: the truth is rendered here, and says so.
    assert v["truth"]["kind"] == "reference rendered here" and v["truth"]["spp"] >= 1024
    assert math.isfinite(v["measured"]) and v["measured"] > 0 and v["noise"]["measured"] > 0
    assert v["ratio"] == pytest.approx(v["measured"] / v["predicted"])
    assert out.is_file()


@pytest.mark.slow  # plans the tiny scene: seconds (kernel compilation when run alone)
def test_render_to_a_target_says_what_it_chose(scene_file, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["render", str(scene_file), "--target", "flip=0.05"]) == 0
    text = capsys.readouterr().out
    assert "target flip_ldr ≤ 0.05: chose " in text and "predicted flip_ldr: " in text
    renderer = "local" if "chose local" in text else "mitsuba"
    assert (tmp_path / f"tiny-{renderer}.exr").is_file()  # the default name says the renderer chosen


@pytest.mark.parametrize("argv, message", [
    (["--target", "ssim=0.9"], "--target: metric 'ssim' is not offered here; choose from flip_ldr (flip)"),
    (["--target", "flip"], "--target: expected METRIC=VALUE"),
    (["--target", "flip=-1"], "--target: expected a finite number > 0 after 'flip=', got '-1'"),
    (["--target", "flip=0.02x"], "--target: expected a finite number > 0"),
    (["--verify"], "--verify: only meaningful with --target"),
    (["--target", "flip=0.02", "--spp", "8"], "--spp: --target alone lets the planner choose the configuration"),
    (["--target", "flip=0.02", "--max-depth", "3"], "--max-depth: --target alone lets the planner choose"),
    (["--target", "flip=0.02", "--rgb"], "--rgb: --target alone lets the planner choose"),
    (["--target", "flip=0.02", "--reference"], "--reference: --target alone lets the planner choose"),
    (["--target", "flip=0.02", "--renderer", "local", "--verify"],
     "--verify: measures the configuration --target alone chooses"),
    (["--plan", "--verify"], "--verify: only meaningful with --target"),
])
def test_bad_targets_are_one_line_with_exit_2(argv, message, scene_file, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in tmp_path.rglob("*"))
    assert main(["render", str(scene_file), *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("brdfkit render: error: ") and message in err, err
    assert err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.rglob("*")) == before, "an error must write nothing"


def test_a_planned_render_says_which_options_it_took_as_given(scene_file, tmp_path, capsys):
    # --renderer with --target renders that renderer's planned configuration, except what an option fixes
    out = tmp_path / "x.exr"
    assert main(["render", str(scene_file), "--target", "flip=0.05", "--renderer", "local", "--spp", "8",
                 "-o", str(out)]) == 0
    line = capsys.readouterr().out
    assert "as planned for flip_ldr ≤ 0.05 (but --spp as given)" in line and "8 spp" in line, line
