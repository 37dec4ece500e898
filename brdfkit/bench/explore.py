"""``brdfkit bench explore``: how long the explorer takes from a control change to the updated view.

In headless Chromium, on the explorer's first page (Blinn-Phong and GGX overlaid), each control is
moved as a user drags it — one change at a time, after a few untimed ones (warm) — and the page
records, per view, the time from the input event to the frame after the view was redrawn
(``explore.drawn``).  Goals: ≤ 100 ms for the numpy views (polar, lobe, slice, albedo), ≤ 300 ms
for the lit sphere.  The peer, timed in the same run: what a change cost before, redrawing that
view's figure with ``brdfkit plot``'s own code (:func:`brdfkit.plot.figures.plot` to a PNG, in
process and warm, so without the command's start-up).

Where the time goes, per view (the medians): queued in the page's script, waiting in the server's
queue, the worker computing (both from the answer's ``Server-Timing`` header), the network stack,
JSON.parse, drawing, the next frame; and the CPU each part of the explorer (its server thread, its
worker processes, Chromium) and the rest of the machine used per change, with the load average: on
a shared machine the latency follows the load.
"""

from __future__ import annotations

import io
import time

import numpy as np

#: Latency goals, ms: the numpy views, and the lit sphere (the issue's).
GOAL_MS = {"polar": 100.0, "lobe": 100.0, "slice": 100.0, "albedo": 100.0, "sphere": 300.0}

#: (what is moved, its element, the views it changes); slider positions are 0..1000 for a model's
#: parameter and degrees for the settings.
SCENARIOS = (
    ("GGX alpha slider", "m1-alpha-slider", ("polar", "lobe", "slice", "sphere", "albedo")),
    ("θ view slider", "view", ("polar", "lobe")),
    ("φd slider", "phi_d", ("slice",)),
    ("θ light slider", "light", ("sphere",)),
)

#: The stages of a change's latency, as the page records them (``explore.drawn[view].stages``), and
#: their column names: the page's script until the request leaves (queued), the server's queue
#: (wait), the worker computing the answer (compute), the browser's network stack and the server's
#: event loop (net), JSON.parse, drawing (decoding the arrays, the canvas), the next frame.
STAGES = {"wait": "queued", "server_wait": "wait", "compute": "compute", "network": "net", "parse": "parse",
          "draw": "draw", "frame": "frame"}

#: ``brdfkit plot --kind`` of each view (the peer).
PLOT_KIND = {"polar": "polar", "lobe": "lobe3d", "slice": "slice", "sphere": "sphere", "albedo": "albedo"}

_MOVE_JS = """
const [id, value, views, event, done] = arguments;
const s = document.getElementById(id);
let seq = null;
explore.watch = () => {  // called by the page after each view it draws, and on an error: no polling
  if (explore.error) { explore.watch = null; done({error: explore.error}); return; }
  if (seq !== null && views.every(v => explore.drawn[v] && explore.drawn[v].seq === seq)) {
    explore.watch = null;
    done({ms: views.map(v => explore.drawn[v].ms), stages: views.map(v => explore.drawn[v].stages)});
  }
};
s.value = String(value);
s.dispatchEvent(new Event(event));
seq = explore.seq;
"""


def configure(parser) -> None:
    from brdfkit.cli import add_json

    parser.add_argument("--repeat", default="20", help="timed changes per control (default 20)")
    parser.add_argument("--warmup", default="3", help="untimed changes before them (default 3)")
    parser.add_argument("--peer-repeat", default="3", help="timed static redraws per view (default 3)")
    add_json(parser)


def _positions(element: str, n: int) -> list[float]:
    """``n`` distinct slider positions (so no cached albedo is reused)."""
    if element.startswith("m"):
        return [520.0 + 7.0 * i for i in range(n)]
    lo, hi = {"view": (5.0, 80.0), "phi_d": (30.0, 150.0), "light": (10.0, 170.0)}[element]
    return [lo + (hi - lo) * ((0.37 * i) % 1.0) for i in range(n)]


#: Who spends the CPU during a control's timed changes (:func:`cpu_seconds`).
CPU_PARTS = ("server", "workers", "chromium", "elsewhere")


def cpu_seconds(drv) -> dict[str, float]:
    """CPU seconds used so far by this process (the explorer's server thread and the benchmark's
    WebDriver client), the server's worker processes, Chromium (chromedriver and every process
    under it) and everything else on the machine (the load the benchmark shares it with)."""
    import psutil

    from brdfkit.explore import server as SV

    def used(p) -> float:
        try:
            t = p.cpu_times()
            return t.user + t.system
        except psutil.Error:  # a process that ended meanwhile
            return 0.0

    me = psutil.Process()
    workers = [psutil.Process(pid) for pid in (SV._POOL._processes if SV._POOL is not None else {})]
    driver = psutil.Process(drv.service.process.pid)
    chromium = [driver] + driver.children(recursive=True)
    total = psutil.cpu_times()
    out = {"server": used(me), "workers": sum(map(used, workers)), "chromium": sum(map(used, chromium))}
    out["elsewhere"] = total.user + total.system + total.nice - sum(out.values())
    return out


def measure_page(repeat: int, warmup: int) -> tuple[dict, dict, dict]:
    """control → view → the latencies (ms) of ``repeat`` changes, after ``warmup`` untimed ones; the
    stages of each (ms, the page's ``explore.drawn[view].stages``); control → CPU ms per change by
    :data:`CPU_PARTS` during its timed changes."""
    from brdfkit.errors import UserError
    from brdfkit.explore.server import Explorer
    from brdfkit.report.browser import _driver, find_chromium

    if find_chromium() is None:
        raise UserError("brdfkit bench explore needs headless Chromium: install Debian's chromium and chromium-driver")
    out: dict[str, dict[str, list[float]]] = {}
    stages: dict = {}
    cpu: dict[str, dict[str, float]] = {}
    with Explorer() as server:
        drv = _driver(1400, 1000)
        try:
            drv.set_script_timeout(60)
            drv.get(server.url)
            _wait_page(drv)
            for label, element, views in SCENARIOS:
                times: dict[str, list[float]] = {v: [] for v in views}
                for i, pos in enumerate(_positions(element, warmup + repeat)):
                    if i == warmup:
                        before = cpu_seconds(drv)
                    got = drv.execute_async_script(_MOVE_JS, element, pos, list(views), "input")
                    if "error" in got:
                        raise RuntimeError(f"the page reported an error during the benchmark: {got['error']}")
                    if i >= warmup:
                        for v, ms, st in zip(views, got["ms"], got["stages"]):
                            times[v].append(float(ms))
                            stages.setdefault(label, {}).setdefault(v, []).append(st)
                after = cpu_seconds(drv)
                cpu[label] = {k: 1e3 * (after[k] - before[k]) / repeat for k in CPU_PARTS}
                out[label] = times
        finally:
            drv.quit()
    return out, stages, cpu


#: The library peer: the same update — one GGX model's polar slice after its alpha slider moves — in the
#: explorer (that view alone) and in a minimal Bokeh server app (Bokeh's JavaScript ships in its wheel).
LIBRARY_SPEC = "ggx:alpha=0.2"

_BOKEH_MOVE_JS = """
const [value, done] = arguments;
const doc = Bokeh.documents[0];
const src = doc.get_model_by_name('src'), slider = doc.get_model_by_name('alpha');
const t0 = performance.now();
const changed = () => { src.change.disconnect(changed); requestAnimationFrame(() => done(performance.now() - t0)); };
src.change.connect(changed);
slider.value = value;
"""


def _bokeh_app(doc):
    """One slider (GGX alpha) and the polar slice as a line, recomputed by brdfkit.plot.data on change."""
    from bokeh.layouts import column
    from bokeh.models import ColumnDataSource, Slider
    from bokeh.plotting import figure

    from brdfkit.plot import data as D
    from brdfkit.plot import spec as S

    def xy(alpha):
        s = D.polar_slice_data(S.parse_spec(f"ggx:alpha={alpha}"), theta_view_deg=45.0)
        return {"x": s.values * np.sin(s.theta), "y": s.values * np.cos(s.theta)}

    src = ColumnDataSource(xy(0.2), name="src")
    fig = figure(width=500, height=320)
    fig.line("x", "y", source=src)
    slider = Slider(start=0.01, end=1.0, value=0.2, step=0.001, name="alpha")
    slider.on_change("value", lambda attr, old, new: setattr(src, "data", xy(new)))
    doc.add_root(column(slider, fig))


def measure_library(repeat: int, warmup: int) -> dict[str, list[float] | str]:
    """The library peer's latencies (ms) — explorer and Bokeh, the same update — or why not measured."""
    import asyncio
    import threading

    from brdfkit.explore.server import Explorer
    from brdfkit.report.browser import _driver

    out: dict[str, list[float] | str] = {}
    alphas = [0.3 + 0.01 * i for i in range(warmup + repeat)]
    with Explorer() as server:
        drv = _driver(1400, 1000)
        try:
            drv.set_script_timeout(60)
            drv.get(server.url + "?m=" + LIBRARY_SPEC)
            _wait_page(drv)
            drv.execute_script("explore.only = ['polar']")
            times = []
            for i, a in enumerate(alphas):
                got = drv.execute_async_script(_MOVE_JS, "m0-alpha", f"{a:g}", ["polar"], "change")
                if i >= warmup:
                    times.append(float(got["ms"][0]))
            out["explore (tornado + canvas)"] = times
        finally:
            drv.quit()
    try:
        from bokeh.server.server import Server
    except ImportError:
        out["bokeh server"] = "not measured: bokeh is not installed (pip install 'brdfkit[bench]')"
        return out
    port: list[int] = []
    loop = asyncio.new_event_loop()

    def serve():
        from tornado.ioloop import IOLoop

        asyncio.set_event_loop(loop)
        bokeh = Server({"/": _bokeh_app}, port=0, address="127.0.0.1", io_loop=IOLoop.current())
        bokeh.start()
        port.append(bokeh.port)
        loop.run_forever()

    threading.Thread(target=serve, daemon=True).start()
    while not port:
        time.sleep(0.05)
    drv = _driver(1400, 1000)
    try:
        drv.set_script_timeout(60)
        drv.get(f"http://127.0.0.1:{port[0]}/")
        for _ in range(600):
            if drv.execute_script("return !!(window.Bokeh && Bokeh.documents.length && "
                                  "Bokeh.documents[0].get_model_by_name('src'))"):
                break
            time.sleep(0.1)
        times = []
        for i, a in enumerate(alphas):
            ms = drv.execute_async_script(_BOKEH_MOVE_JS, a)
            if i >= warmup:
                times.append(float(ms))
        out["bokeh server"] = times
    finally:
        drv.quit()
        loop.call_soon_threadsafe(loop.stop)
    return out


def _wait_page(drv) -> None:
    for _ in range(600):
        if drv.execute_script("return window.explore && explore.ready && explore.seq > 0 && "
                              "['polar','lobe','slice','sphere','albedo'].every(v => explore.drawn[v])"):
            return
        time.sleep(0.1)
    raise RuntimeError("the explorer's page did not draw within 60 s")


def measure_peer(repeat: int) -> dict[str, list[float]]:
    """view → ms to redraw its ``brdfkit plot`` figure as a PNG for the same two models (warm)."""
    from brdfkit.explore import state as X
    from brdfkit.plot import figures as F

    models = list(X.parse_query("").models)
    out = {}
    for view, kind in PLOT_KIND.items():
        times = []
        for i in range(repeat + 1):  # the first is the warm-up
            t = time.perf_counter()
            fig = F.plot(models, kind, theta_view_deg=30.0 + i)
            fig.savefig(io.BytesIO(), format="png", dpi=F.PNG_DPI)
            if i:
                times.append((time.perf_counter() - t) * 1e3)
        out[view] = times
    return out


def run(args) -> int:
    from brdfkit.bench import positive_ints
    from brdfkit.cli import print_json
    from brdfkit.errors import UserError
    from brdfkit.params import parse_int

    n = positive_ints(args, "repeat", "peer_repeat")
    try:
        warmup = parse_int("--warmup", args.warmup, 0)
    except ValueError as err:
        raise UserError(str(err)) from None
    import os

    load_before = os.getloadavg()
    page, stages, cpu = measure_page(n["repeat"], warmup)
    peer = measure_peer(n["peer_repeat"])
    library = measure_library(n["repeat"], warmup)
    load_after = os.getloadavg()
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    rows = []
    for label, views in page.items():
        for view, times in views.items():
            a = np.array(times)
            parts = {k: float(np.median([st[k] if st.get(k) is not None else np.nan for st in stages[label][view]]))
                     for k in STAGES}
            rows.append({"control": label, "view": view, "median_ms": float(np.median(a)), "stages_median_ms": parts,
                         "p95_ms": float(np.percentile(a, 95)), "goal_ms": GOAL_MS[view],
                         "meets_goal": bool(np.percentile(a, 95) <= GOAL_MS[view]), "changes": len(times),
                         "peer_median_ms": float(np.median(peer[view]))})
    if args.json:
        print_json({"rows": rows, "peer": peer, "page": page, "library": library, "warmup": warmup,
                    "cpu_ms_per_change": cpu, "load_average": {"before": load_before, "after": load_after},
                    "cores": cores})
        return 0
    print("brdfkit explore: control change → updated view, headless Chromium, warm "
          f"({n['repeat']} changes each after {warmup} untimed); peer: the view's brdfkit plot figure as PNG")
    print(f"{'control':18} {'view':7} {'median ms':>10} {'p95 ms':>8} {'goal ms':>8}  {'p95 ≤ goal':10} "
          f"{'brdfkit plot ms':>16} {'ratio':>6}   median ms: {' · '.join(STAGES.values())}")
    for r in rows:
        st = r["stages_median_ms"]
        print(f"{r['control']:18} {r['view']:7} {r['median_ms']:10.1f} {r['p95_ms']:8.1f} {r['goal_ms']:8.0f}  "
              f"{'yes' if r['meets_goal'] else 'NO':10} {r['peer_median_ms']:16.0f} "
              f"{r['peer_median_ms'] / r['median_ms']:5.0f}x   " + " · ".join(f"{st[k]:.0f}" for k in STAGES))
    print(f"\nCPU ms per change: the explorer's server thread, its workers, Chromium, and elsewhere: the rest "
          f"of the machine's work meanwhile ({cores} cores; load average {' '.join(f'{x:.2f}' for x in load_before)} "
          f"before, {' '.join(f'{x:.2f}' for x in load_after)} after)")
    for label, parts in cpu.items():
        print(f"  {label:18} " + "   ".join(f"{k} {parts[k]:5.0f}" for k in CPU_PARTS))
    print(f"\nlibrary peer: one {LIBRARY_SPEC} polar slice after its alpha changes, that view alone")
    for name, times in library.items():
        if isinstance(times, str):
            print(f"  {name:32} {times}")
        else:
            print(f"  {name:32} median {np.median(times):6.1f} ms   p95 {np.percentile(times, 95):6.1f} ms")
    return 0
