"""The explorer's server and command, without a browser."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from brdfkit.cli import main
from brdfkit.explore.server import Explorer
from terminal import default_sigint

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def server():
    with Explorer() as ex:
        yield ex


@pytest.mark.slow  # the server's start: two worker processes import brdfkit
def test_bad_queries_are_400_with_one_line_and_the_server_keeps_serving(server):
    with pytest.raises(urllib.error.HTTPError) as err:
        urllib.request.urlopen(server.url + "api/views?m=ggx:alpha=0")
    assert err.value.code == 400
    assert json.loads(err.value.read()) == {"error": "model 1 (ggx).alpha: expected a number > 0, got 0.0"}
    with urllib.request.urlopen(server.url + "api/views?m=lambert&views=polar") as ok:
        body = json.loads(ok.read())
        timing = ok.headers["Server-Timing"]
    assert ok.status == 200 and body["query"] == "m=lambert" and list(body["views"]) == ["polar"]
    # where the time went, for the page's breakdown: the server's queue, the worker's wall clock and CPU
    parts = dict(p.strip().split(";dur=") for p in timing.split(","))
    assert set(parts) == {"wait", "compute", "cpu"} and all(float(v) >= 0 for v in parts.values())
    assert float(parts["compute"]) > 0


@pytest.mark.slow  # every view of two models, in this process: ~1-3 s
def test_an_answer_is_the_same_whether_the_worker_parsed_its_state_before_or_not():
    from brdfkit.explore.server import answer

    query = "m=ggx:alpha=0.3,kd=0.2&m=phong:exponent=20&view=20&phi_d=70"
    every = "&views=polar,lobe,slice,albedo,sphere"
    fresh = answer(query)  # no views=: parsed whole
    assert answer(query + every) == answer(query + every) == fresh  # parsed once, then kept
    assert json.loads(answer(query + "&views=lobe"))["views"] == {"lobe": json.loads(fresh)["views"]["lobe"]}


@pytest.mark.slow
def test_the_page_and_its_scripts_are_served_from_this_machine(server):
    with urllib.request.urlopen(server.url) as page:
        html = page.read().decode()
    assert "http://" not in html and "https://" not in html
    for src in ("/static/explore.js", "/static/explore.css"):
        assert src in html
        with urllib.request.urlopen(server.url + src.lstrip("/")) as r:
            assert r.status == 200 and len(r.read()) > 1000
    with pytest.raises(urllib.error.HTTPError) as err:
        urllib.request.urlopen(server.url + "nothing-here")
    assert err.value.code == 404


@pytest.mark.parametrize("argv, message", [
    (["explore", "ggz", "--no-browser"], "brdfkit explore: error: model 1: unknown model 'ggz'; expected one of"),
    (["explore", "ggx:alpha=-1", "--no-browser"], "brdfkit explore: error: model 1 (ggx).alpha: expected a number > 0"),
    (["explore", "--port", "70000", "--no-browser"], "brdfkit explore: error: --port: expected an integer in [0, 65535]"),
])
def test_bad_arguments_are_one_line_and_exit_2(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1


def test_a_port_in_use_is_named(capsys):
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert main(["explore", "--port", str(port), "--no-browser"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"brdfkit explore: error: --port: cannot listen on 127.0.0.1:{port}")


@pytest.mark.slow
def test_ctrl_c_ends_it_with_one_line_and_a_public_host_is_warned_about():
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen([sys.executable, "-m", "brdfkit", "explore", "lambert", "--no-browser", "--port", "0",
                             "--host", "0.0.0.0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, cwd=REPO, start_new_session=True, preexec_fn=default_sigint)
    try:
        line = proc.stdout.readline()
        # listening on every interface, the address printed (and opened) is this machine's own
        assert line.startswith("brdfkit explore: http://127.0.0.1:") and line.rstrip().endswith("(Ctrl-C stops it)")
        url = line.split()[2]
        assert url.endswith("/?m=lambert")
        with urllib.request.urlopen(url) as r:
            assert r.status == 200
        with urllib.request.urlopen(url.split("?")[0] + "api/views?m=lambert&views=polar") as r:
            assert r.status == 200
        os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C does: the worker processes get it too
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0
    lines = err.strip().splitlines()
    assert lines[0].startswith("brdfkit explore: warning: listening on 0.0.0.0: anyone who can reach this machine")
    assert lines[1:] == ["brdfkit explore: stopped"]


def test_views_queue_in_the_order_of_their_goals():
    from brdfkit.explore.server import STAND_IN_PRIORITY, view_priority

    order = [view_priority(f"m=ggx&views={v}") for v in ("polar", "lobe", "slice", "albedo", "sphere")]
    assert order == sorted(order) and len(set(order)) == 5
    assert view_priority("m=ggx") == view_priority("m=ggx&views=nope") == 5 < STAND_IN_PRIORITY


@pytest.mark.slow  # the server's start: two worker processes import brdfkit
def test_the_stand_ins_endpoint_answers_the_fits_and_bad_requests_in_one_line(server):
    from brdfkit.explore import state as X
    from brdfkit.fit import fit

    body = json.loads(urllib.request.urlopen(server.url + "api/stand-ins?m=blinn-phong:exponent=50&of=1").read())
    truth = X.parse_model("blinn-phong:exponent=50", index=0)
    assert [s["stand_in"] for s in body["stand_ins"]] == list(X.stand_in_names(truth))
    for s in body["stand_ins"]:
        assert s["parameters"] == json.loads(json.dumps(fit(s["stand_in"], to=truth).parameters))
    with pytest.raises(urllib.error.HTTPError) as err:
        urllib.request.urlopen(server.url + "api/stand-ins?m=blinn-phong&of=2")
    assert err.value.code == 400
    assert json.loads(err.value.read()) == {"error": "of: expected a model number from 1 to 1, got '2'"}
    assert urllib.request.urlopen(server.url + "api/views?m=lambert&views=polar").status == 200
