"""Shared by the sweep tests: tiny sweep files, a `brdfkit sweep` runner, and (from tests/dask_cluster.py) a
real Dask cluster (`dask scheduler` + `dask worker` processes on 127.0.0.1) that the tests can kill."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from terminal import default_sigint

from dask_cluster import (DASK, REPO, START_TIMEOUT_S, Cluster, brdfkit, cluster, env, kill_group,  # noqa: F401
                          wait_for)


def spec_text(*, size: int = 24, exponents=(10, 100), roughness=(0.2, 0.5), ref_spp: int = 16, local_spp: int = 2,
              extra: str = "") -> str:
    """Blinn-Phong exponent × GGX roughness on sphere-point, tiny images."""
    return f"""name = "t"
scenes = ["sphere-point"]
[scene]
"camera.width" = {size}
"camera.height" = {size}
[model]
model = "blinn-phong"
kd = 0.2
ks = 0.8
exponent = 30
[reference_model]
model = "ggx"
kd = 0.2
roughness = 0.3
fresnel = {{ type = "one" }}
[local]
spp = {local_spp}
[reference]
spp = {ref_spp}
max_depth = 2
[compare]
metrics = ["flip_ldr", "ssim", "relmse"]
[grid]
"model.exponent" = {list(exponents)}
"reference_model.roughness" = {list(roughness)}
{extra}
"""


#: The sweep the kill-and-resume tests interrupt: 12 points at 32×32 with references at 256 spp, so that a
#: kill after the first few points leaves most of them to do.
LONG_EXPONENTS, LONG_ROUGHNESS = (5, 10, 20, 50), (0.2, 0.4, 0.8)
LONG_POINTS = len(LONG_EXPONENTS) * len(LONG_ROUGHNESS)


def long_spec(folder: Path) -> Path:
    spec = Path(folder) / "t.toml"
    spec.write_text(spec_text(size=32, exponents=LONG_EXPONENTS, roughness=LONG_ROUGHNESS, ref_spp=256, local_spp=4))
    return spec


def start_sweep(*args, **kw) -> subprocess.Popen:
    """`brdfkit sweep ...` in its own process group (so the test can kill it with its LocalCluster)."""
    return subprocess.Popen([sys.executable, "-m", "brdfkit.cli", "sweep", *map(str, args)], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=default_sigint, env=kw.pop("env", env()), **kw)


def point_files(out: Path) -> dict[str, bytes]:
    d = Path(out) / "points"
    return {p.name: p.read_bytes() for p in d.glob("*.json") if not p.name.startswith(".")} if d.is_dir() else {}


def runs(out: Path) -> list[dict]:
    return [json.loads(line) for line in (Path(out) / "runs.jsonl").read_text().splitlines()]


