"""The report's sections that look across the suite (issue 9 §3–4, issue 12 §2 and §4).

- **What each scene calls for**: the planner's decision (:func:`brdfkit.plan.decide.make_plan`) per
  scene — each effect kept or left out, its predicted contribution ± σ, the evidence, the time it
  saves, the configurations chosen — and beside each prediction the contribution *measured* from the
  report's own renders where the report has both sides; then the proof-by-ablation table of
  ``brdfkit bench planner``, shown from the committed result (:data:`ABLATION_FILE`), never
  recomputed here (it renders the suite at reference quality: minutes).
- **The lecture's shading artefacts**: the committed figures and numbers of
  ``brdfkit lecture artefacts`` (:func:`artefact_folder`), one figure, one sentence and the measured
  figure each.
- **Energy the microfacet model loses**: material-row's rough microfacet spheres, with and without
  multiple-scattering compensation, against full transport (:func:`multiple_scattering_section`).

Each section is a :class:`Section`: HTML (self-contained: images inline as data URIs, every string
escaped) and Markdown (escaped too).  :func:`report_sections` builds them all; ``write.py`` only places
them on the page.
"""

from __future__ import annotations

import base64
import json
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from brdfkit.brdf.multiscatter import MULTIPLE_SCATTERING

from . import html as H
from .markdown import escape as md_escape
from .markdown import table as _md_table

#: The committed proof-by-ablation result (``brdfkit bench planner --json``, with how and when it was made).
ABLATION_FILE = Path(__file__).with_name("data") / "planner-ablation.json"
#: The scene whose rough microfacet spheres the energy-compensation section renders.
MS_SCENE = "material-row"
#: The compensations compared: every ``multiple_scattering`` a Microfacet takes; the first is none.
MS_METHODS = MULTIPLE_SCATTERING
#: What "full transport" is rendered with: path tracing (every depth) of the Kulla–Conty BSDF, the
#: reciprocal compensation, whose albedo matches a random walk on the microsurface (docs/multiple-scattering.md).
MS_TRUTH = "kulla-conty"
#: Samples per pixel of the section's path-traced renders (stored and reused: rendered once).
MS_REFERENCE_SPP = 1024
#: Samples per pixel of its local renders (the report's local variants' count).
MS_LOCAL_SPP = 64
#: The metrics of its table, against the truth over the spheres' pixels.
ENERGY_METRICS = ("flip_ldr", "delta_e2000")
#: The folder of the shipped store (``references/`` of the checkout) that holds the committed path-traced
#: renders of this module's sections — apart from the suite's own references, which ``brdfkit references``
#: checks one by one (``python -m brdfkit.report.sections references`` renders these).
SECTION_STORE = "sections"


@dataclass
class Section:
    """One report section: its anchor, title, HTML and Markdown, and what it cost to build."""

    id: str
    title: str
    html: str
    markdown: str
    seconds: float


def _section(id_: str, title: str, html_parts: list[str], md_parts: list[str], t0: float) -> Section:
    html = H.folded(id_, title, "\n".join(html_parts), cls="suite")
    md = "\n\n".join([f"## {md_escape(title)}", *md_parts]) + "\n"
    return Section(id_, title, html, md, time.perf_counter() - t0)


def report_sections(results, *, store: Path | None = None) -> list[Section]:
    """The sections after the scenes for ``results`` (:class:`~brdfkit.report.suite.SceneResult`); ``store``
    is where the energy-compensation renders are kept (None: the default stores).

    The planner's section is about the run's own scenes. The committed proof by ablation, the lecture's
    artefacts and the energy section belong to the built-in suite: a run of a user's scenes only
    (``--scenes FILE``) leaves them out and says so in one line."""
    if not any(is_builtin(r.scene) for r in results):
        return [planner_section(results, suite=False), _suite_only_note()]
    return [planner_section(results), artefacts_section(), multiple_scattering_section(results, store=store)]


def is_builtin(scene) -> bool:
    """Whether ``scene`` is one of the built-in suite's, unchanged (the same content hash)."""
    from brdfkit.scene import builtin_names, load_scene, scene_hash

    return scene.name in builtin_names() and scene_hash(scene) == scene_hash(load_scene(scene.name))


def _suite_only_note() -> Section:
    msg = ("The built-in suite's own sections — the planner's proof by ablation, the lecture's shading artefacts "
           "and the energy multiple-scattering compensation recovers — are left out: this run has none of the "
           "built-in scenes (brdfkit report without --scenes shows them).")
    return _section("suite", "The built-in suite's sections", [f'<p class="note">{H.escape(msg)}</p>'],
                    [md_escape(msg)], time.perf_counter())


def _common_rungs(r, a: str, b: str):
    """The report's renders of methods ``a`` and ``b`` at the most spp both have (their ladders stop at
    different spp: a rung above 256 spp is rendered only while its ladder still moves), or (None, None)."""
    both = {c.spp for c in r.candidates if c.method == a} & {c.spp for c in r.candidates if c.method == b}
    if not both:
        return None, None
    return _candidate(r, a, max(both)), _candidate(r, b, max(both))


# --- 1. what each scene calls for --------------------------------------------------------------------


def _metric(metric: str, reference: np.ndarray, test: np.ndarray, mask, exposure: float) -> float:
    """The planner's metric between two renders over the report's covered pixels, at its exposure
    (LDR-FLIP at the default pixels per degree, as :func:`brdfkit.plan.predict.metrics` computes it)."""
    from brdfkit.compare import compare

    return float(compare(reference, test, metrics=[metric], exposure=exposure, mask=mask)[metric].value)


def _candidate(r, method: str, spp: int | None = None):
    """The report's render of ``method`` at ``spp`` (None: the most samples it has), or None."""
    found = [c for c in r.candidates if c.method == method and (spp is None or c.spp == spp)]
    return max(found, key=lambda c: c.spp) if found else None


def measured_contribution(r, decision, metric: str) -> tuple[float | None, str]:
    """(the contribution of ``decision``'s effect measured from the report's renders of scene result ``r``,
    or None; how it was measured, or why it was not)."""
    from .suite import BASE_METHOD, LOCAL_VARIANT_SPP

    p = decision.prediction
    name = p.effect
    if p.evidence == "proof":
        return None, "proof: exactly 0, nothing to measure"
    local = lambda method: _candidate(r, method, LOCAL_VARIANT_SPP)  # noqa: E731 - local renders share seed 7
    if name.startswith("bounces beyond depth"):
        depth = p.setting["max_depth"]
        if _candidate(r, "mitsuba depth ∞") is None:
            return None, "the report renders depth 2 only here (nothing interreflects)"
        full, cut = _common_rungs(r, "mitsuba depth ∞", f"mitsuba depth {depth}")
        if full is None:
            return None, f"the report renders no depth {depth}"
        return (_metric(metric, full.image, cut.image, r.mask, r.exposure),
                f"Mitsuba depth {depth} against depth ∞, {full.spp} spp, the same seed (the extra bounces' noise "
                "included)")
    pairs = {"shadows": ("local (no shadows)", "the local renderer with and without shadow rays"),
             "ambient": ("local (no ambient)", "the local renderer with and without ambient light"),
             "shading": ("local (Gouraud shading)", "the local renderer, Gouraud against Phong shading")}
    if name in pairs:
        method, how = pairs[name]
        on, off = local(BASE_METHOD), local(method)
        if on is None or off is None:
            return None, "the report renders no such pair here"
        return _metric(metric, on.image, off.image, r.mask, r.exposure), f"{how}, {LOCAL_VARIANT_SPP} spp"
    if name == "area-light samples":
        n = p.setting.get("area_samples")
        most = local("local (64 area-light samples)")
        if most is None:
            return None, "no area light"
        test = local(f"local ({n} area-light samples)") if n != 16 else local(BASE_METHOD)  # 16: the renderer's default
        if test is None or n >= 64:
            return None, f"the report renders 4, 16 and 64 area-light samples: no pair for the plan's {n} against more"
        return (_metric(metric, most.image, test.image, r.mask, r.exposure),
                f"{n} against 64 area-light samples (the report's most; the planner's reference is 256)")
    if name == "spectral":
        return None, "the report renders no RGB / spectral pair (brdfkit bench planner does)"
    if name == "specular":
        return None, "the report renders no pair without glossy lobes (brdfkit bench planner does)"
    return None, "not rendered by the report"


def _configuration(sp) -> tuple[str, str]:
    ref, loc = sp.reference, sp.local
    depth = "∞" if ref["max_depth"] == -1 else ref["max_depth"]
    reference = (f"Mitsuba path, depth {depth}, {ref['spp']} spp, {'spectral' if ref['spectral'] else 'RGB'}"
                 + ("" if ref["ambient"] else ", no ambient") + ("" if ref["specular"] else ", no glossy lobes")
                 + f" (about {sp.seconds['reference_estimate']:.2f} s; keeping everything: about "
                 f"{sp.seconds['unplanned_estimate']:.2f} s)")
    local = (f"{'shadows' if loc['shadows'] else 'no shadows'}, {'ambient' if loc['ambient'] else 'no ambient'}, "
             f"{'glossy lobes' if loc['specular'] else 'no glossy lobes'}, {loc['area_samples']} area-light samples, "
             f"{loc['shading']} shading")
    return reference, local


PLAN_HEADERS = ("effect", "decision", "predicted ± σ", "evidence", "predicted saving [s]", "measured",
                "measured from", "why")


def plan_rows(r, sp) -> list[list]:
    """The planner's decisions for one scene with the measured contribution beside each prediction."""
    metric = sp.target[0]
    rows = []
    for d in sp.decisions:
        p = d.prediction
        measured, how = measured_contribution(r, d, metric)
        rows.append([p.effect, "kept" if d.kept else ("nothing to simulate" if p.evidence == "proof" else "left out"),
                     f"{H.format_cell(p.value[metric])} ± {H.format_cell(p.sigma[metric])}", p.evidence,
                     p.seconds_saved, measured, how, f"{d.why}; {p.reason}"])
    return rows


def plan_from_json(data: dict):
    """A :class:`~brdfkit.plan.decide.ScenePlan` back from its ``to_json()``."""
    from brdfkit.plan.decide import Decision, ScenePlan
    from brdfkit.plan.predict import Prediction

    decisions = [Decision(Prediction(e["effect"], e["renderer"], e["value"], e["sigma"], e["evidence"], e["reason"],
                                     e.get("seconds_saved", 0.0), e.get("setting", {})), e["kept"], e["why"])
                 for e in data["effects"]]
    return ScenePlan(data["scene"], (data["target"]["metric"], data["target"]["value"]), decisions, data["reference"],
                     data["local"], data["unplanned"], data["seconds"], data.get("noise", {}))


def scene_plan(scene, committed: dict | None):
    """(the planner's decision for ``scene``, where it comes from): the committed run's
    (:data:`ABLATION_FILE`) when it planned this very scene (same content hash), else :func:`make_plan`
    here — its pilots cost seconds per scene (86 s for the default suite, cold, on 2 cores), which is why
    the report reads the committed plans where it can."""
    from brdfkit.plan.decide import make_plan
    from brdfkit.scene import scene_hash

    if committed is not None:
        name = scene.name
        if name in committed.get("plans", {}) and committed["about"].get("scene_hashes", {}).get(name) == scene_hash(scene):
            sp = plan_from_json(committed["plans"][name])
            return sp, (f"planned by the committed run ({committed['about']['date']}, commit "
                        f"{committed['about']['commit']}; {sp.seconds['planner']:.2f} s warm there)")
    t = time.perf_counter()
    sp = make_plan(scene)
    return sp, (f"planned in this run, {time.perf_counter() - t:.2f} s ({sp.seconds['pilots']:.2f} s of Mitsuba "
                f"pilots, {sp.seconds['local_renders']:.2f} s of local renders)")


def planner_section(results, *, suite: bool = True) -> Section:
    """What the planner decides for each scene of ``results``, beside what the report measured; with
    ``suite``, the committed proof by ablation of the built-in suite after it."""
    from brdfkit.compare.metrics import heading
    from brdfkit.plan.decide import DEFAULT_TARGET

    t0 = time.perf_counter()
    metric, target = DEFAULT_TARGET
    committed = load_ablation()
    intro = (f"Per scene, what the planner (brdfkit plan SCENE --json) decides at its default target, {heading(metric)} "
             f"≤ {target:g} over the covered pixels: each effect kept or left out, its predicted contribution ± σ, the "
             "evidence, and the time leaving it out saves. Beside each prediction, the contribution measured from this "
             f"report's own renders where it has both sides, in the same metric ({heading(metric)}, at the scene's "
             "display exposure, over its covered pixels). Planning runs pilot renders (86 s for the default suite, "
             "cold, on 2 cores, measured 2026-12-19: beyond the report's budget), so for a built-in scene unchanged since the committed planner run "
             f"({ABLATION_FILE.name}, below) the report shows that run's plan and says so; any other scene is planned "
             "in this run, its time stated.")
    html = [f"<p>{H.escape(intro)}</p>"]
    md = [md_escape(intro)]
    live = {}
    for r in results:
        sp, source = scene_plan(r.scene, committed)
        if source.startswith("planned in this run"):
            live[r.scene.name] = sp
        rows = plan_rows(r, sp)
        headers = list(PLAN_HEADERS)
        headers[2] = f"predicted {heading(metric)} ± σ"
        headers[5] = f"measured {heading(metric)}"
        reference, local = _configuration(sp)
        name = r.scene.name
        html += [f"<h3>{H.escape(name)}</h3>", H.table(headers, rows, left=2),
                 f'<p class="note">Reference chosen: {H.escape(reference)}. Local renderer: {H.escape(local)}. '
                 f"Plan: {H.escape(source)}.</p>"]
        md += [f"### {md_escape(name)}", _md_table(headers, rows),
               f"Reference chosen: {md_escape(reference)}. Local renderer: {md_escape(local)}. Plan: {md_escape(source)}."]
    html_ab, md_ab = _ablation_parts(current=live) if suite else ([], [])
    return _section("planner", "What each scene calls for", html + html_ab, md + md_ab, t0)


def load_ablation(path: Path = ABLATION_FILE) -> dict | None:
    """The committed proof-by-ablation result, or None when it is absent or unreadable."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


ABLATION_HEADERS = ("scene", "effect", "plan", "predicted ± σ", "measured", "noise floor", "agrees", "evidence")


def _same_decisions(committed: dict, current) -> bool:
    """Whether a committed plan (``ScenePlan.to_json``) keeps and leaves out the effects this run's does."""
    return ({e["effect"]: e["kept"] for e in committed.get("effects", [])}
            == {d.prediction.effect: d.kept for d in current.decisions})


def _ablation_parts(path: Path = ABLATION_FILE, *, current: dict | None = None) -> tuple[list[str], list[str]]:
    """The proof-by-ablation table from the committed result; ``current`` (scene name → ScenePlan of this
    run) is checked against the committed plans, and the page says for how many scenes they agree."""
    data = load_ablation(path)
    title = "Proof by ablation"
    if data is None:
        msg = (f"The committed result ({path.name}) is absent from this installation; "
               "brdfkit bench planner --json computes it (minutes: it renders the suite at reference quality).")
        return [f"<h3>{title}</h3><p>{H.escape(msg)}</p>"], [f"### {title}", md_escape(msg)]
    about = data["about"]
    s = data["summary"]
    target = s["target"]
    why = (f"Not computed by this report: it renders every scene with and without each effect at reference quality "
           f"({about['seconds']:.0f} s on {about['machine']}), beyond the report's budget. Shown from the committed "
           f"result of \"{about['command']}\", made {about['date']} at brdfkit commit {about['commit']}; "
           "python -m brdfkit.report.sections ablation reruns it and records this provenance.")
    if about.get("note"):
        why += f" Note: {about['note']}."
    both = [n for n in (current or {}) if n in data.get("plans", {})]
    if both:
        same = [n for n in both if _same_decisions(data["plans"][n], current[n])]
        differ = [n for n in both if n not in same]
        why += (f" Its plans keep and leave out the same effects as this run's for {len(same)} of {len(both)} scenes"
                + (f" (not for {', '.join(differ)}: the committed table describes an older planner there)." if differ
                   else "."))
    goals = (f"Misses (effects left out whose measured contribution exceeds {target['metric']} {target['value']:g}): "
             f"{s['misses']} (goal 0). Predicted within ×2 of measured, or both below noise: {s['agreeing']}/"
             f"{s['effects_measured']} = {100 * s['agreement_share']:.0f} % (goal ≥ 90 %). Planned / unplanned "
             f"reference time, summed: {s['planned_seconds']:.2f} s / {s['unplanned_seconds']:.2f} s = "
             f"{s['time_ratio']:.2f} (goal ≤ 0.5); at equal noise {s['time_ratio_equal_noise']:.2f}. Pilots: "
             f"{100 * s['pilot_share']:.1f} % of the committed references' render time (goal ≤ 10 %).")
    rows = [[r["scene"], r["effect"], "left out" if r["left_out"] else "kept",
             f"{H.format_cell(r['predicted'])} ± {H.format_cell(r['sigma'])}", r["measured"], r["noise_floor"],
             "yes" if r["agrees"] else "NO", r["evidence"]]
            for r in data["rows"] if not (r["evidence"] == "proof" and r["measured"] == 0)]
    html = [f"<h3>{title}</h3>", f'<p class="note">{H.escape(why)}</p>', f"<p>{H.escape(goals)}</p>",
            H.table(ABLATION_HEADERS, rows, left=3)]
    md = [f"### {title}", md_escape(why), md_escape(goals), _md_table(ABLATION_HEADERS, rows)]
    return html, md


# --- 2. the lecture's shading artefacts ----------------------------------------------------------------


def artefact_folder() -> Path | None:
    """Where the committed artefact figures and ``artefacts.json`` are: the checkout's ``docs/lecture/``, else
    the package ``brdfkit.lecture.figures`` (that folder, mapped in when a wheel is built); None when neither
    has ``artefacts.json``."""
    here = Path(__file__).resolve()
    # This checkout's docs/lecture/, then the installed package's brdfkit/lecture/figures/ (a folder of data,
    # found beside the code: importlib.resources does not give a path for a package without __init__.py).
    candidates = [here.parents[2] / "docs" / "lecture", here.parents[1] / "lecture" / "figures"]
    return next((c for c in candidates if (c / "artefacts.json").is_file()), None)


def _get(numbers, path: str):
    x = numbers
    for part in path.split("."):
        x = x[int(part)] if isinstance(x, list) else x[part]
    return x


#: Height (px) of the smallest text in the committed artefact figures at their natural size: their
#: smallest font, 7 pt (brdfkit/lecture/artefacts.py), at the dpi they are saved with (plot.figures.PNG_DPI).
ARTEFACT_FONT_PT = 7
#: The dpi the artefact figures are saved with (``brdfkit lecture artefacts``: plot.figures.save_figure's default).
ARTEFACT_DPI = 150
#: The measured figure each artefact is summed up by (keys of its numbers in artefacts.json).
HEADLINES = {
    "mach-bands": lambda n: (f"largest jump of d(luminance)/dx at an edge: Gouraud {n['max_abs_jump_gouraud']:.3f}, "
                             f"Phong {n['max_abs_jump_phong']:.3f} ({n['gouraud_over_phong']:.2f}×)"),
    "gouraud-highlights": lambda n: (f"Gouraud's highlight against Phong shading's: peak down to "
                                     f"{100 * n['min_peak_ratio']:.1f} %, energy {100 * n['min_energy_ratio']:.1f} % "
                                     f"to {n['max_energy_ratio']:.2f}×"),
    "affine-swim": lambda n: (f"colour swim at a fixed floor point: {100 * n['max_swim_affine']:.0f} % affine, "
                              f"{100 * n['max_swim_perspective']:.1f} % perspective-correct"),
    "orientation": lambda n: (f"Gouraud colour at the centre: {n['centre_gouraud_0deg']:.3f} at 0°, "
                              f"{n['centre_gouraud_90deg']:.3f} at 90° (largest difference "
                              f"{100 * n['max_difference_gouraud']:.0f} % of the brightest pixel)"),
    "t-junction": lambda n: (f"step along the T-junction: Gouraud {100 * _get(n, 'gouraud.relative_step'):.0f} %, "
                             f"Phong {100 * _get(n, 'phong.relative_step'):.3f} %"),
    "silhouettes": lambda n: (f"mean silhouette error {_get(n, 'levels.0.mean_radial_error_px'):.1f} px with "
                              f"{_get(n, 'levels.0.faces')} faces, {n['levels'][-1]['mean_radial_error_px']:.3f} px "
                              f"with {n['levels'][-1]['faces']}"),
}


def headline(name: str, numbers: dict) -> str:
    """The measured figure of an artefact; for one without a headline (or whose numbers lack its keys),
    its top-level scalar numbers."""
    try:
        return HEADLINES[name](numbers)
    except (KeyError, IndexError, TypeError, ValueError):
        scalars = [(k, v) for k, v in numbers.items() if isinstance(v, (int, float)) and not isinstance(v, bool)]
        return ", ".join(f"{k} {H.format_cell(float(v))}" for k, v in scalars) or "no scalar numbers"


def artefacts_section(folder: Path | None = None) -> Section:
    t0 = time.perf_counter()
    title = "The lecture's shading artefacts"
    folder = artefact_folder() if folder is None else folder
    regen = "brdfkit lecture artefacts -o docs/lecture"
    items = None
    if folder is not None:
        try:
            items = json.loads((folder / "artefacts.json").read_text())
        except (OSError, ValueError):
            items = None
    if not items:
        msg = (f"The committed artefact figures (docs/lecture/artefacts.json) are absent from this installation; "
               f"\"{regen}\" renders them (or brdfkit lecture artefacts -o DIR anywhere).")
        return _section("artefacts", title, [f"<p>{H.escape(msg)}</p>"], [md_escape(msg)], t0)
    where = (f"Figures and numbers from the committed run of \"{regen}\" (docs/lecture/, shipped with brdfkit); "
             "not rendered by this report. Rerun that command to regenerate them.")
    html = [f'<p class="note">{H.escape(where)}</p>', '<div class="grid">']
    md = [md_escape(where)]
    for a in items:
        measured = headline(a.get("name", ""), a.get("numbers", {}))
        png = folder / str(a.get("figure", ""))
        lines = [a["title"], a["explanation"], f"Measured: {measured}.", f"Command: {a.get('command', regen)}"]
        if png.is_file() and png.suffix == ".png":
            uri = "data:image/png;base64," + base64.b64encode(png.read_bytes()).decode("ascii")
            html.append(H.figure(uri, lines, alt=a["title"], wide=True, text_px=ARTEFACT_FONT_PT * ARTEFACT_DPI / 72))
            md.append(f"### {md_escape(a['title'])}\n\n{md_escape(a['explanation'])}\n\nMeasured: {md_escape(measured)}. "
                      f"Figure: {md_escape(png.name)} (inline in index.html).")
        else:
            html.append(f"<p><b>{H.escape(a['title'])}</b>: figure absent. " + " ".join(H.escape(x) for x in lines[1:]) + "</p>")
            md.append(f"### {md_escape(a['title'])}\n\n{md_escape(a['explanation'])}\n\nMeasured: {md_escape(measured)}. "
                      "Figure absent.")
    html.append("</div>")
    return _section("artefacts", title, html, md, t0)


# --- 3. multiple scattering ----------------------------------------------------------------------------


def rough_spheres(scene, multiple_scattering: str):
    """The scene's microfacet spheres alone (the rows of other models removed), each drawing its microfacet
    truth (its material where it names none) with ``multiple_scattering`` set; None when it has none the
    compensation applies to."""
    from brdfkit.brdf import from_spec
    from brdfkit.brdf.multiscatter import ALPHA_TABLE_MAX

    shapes = [s for s in scene.shapes if s.kind == "sphere" and s.material.model == "microfacet"
              and s.reference_material.model == "microfacet" and s.reference_material.alpha <= ALPHA_TABLE_MAX
              and s.reference_material.smith == "exact"]
    if not shapes:
        return None
    shapes = [replace(s, material=from_spec({**s.reference_material.to_spec(), "multiple_scattering": multiple_scattering}),
                      truth=None) for s in shapes]
    return replace(scene, shapes=shapes, name=f"{scene.name}-rough-spheres-{multiple_scattering}", source="")


def sphere_pixels(local_render, index: int) -> np.ndarray:
    """(H, W) bool: the pixels that show sphere ``index`` only, from the local render's shape-index AOV.
    (A stand-in until per-object masks come with the suite results.)"""
    return local_render.object_mask(index)


def _luminance(img: np.ndarray) -> np.ndarray:
    from brdfkit.colour import REC709_LUMINANCE

    return np.asarray(img, dtype=np.float64) @ np.asarray(REC709_LUMINANCE)


def _crop(img: np.ndarray, mask: np.ndarray, pad: int = 4) -> np.ndarray:
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return img
    return img[max(rows[0] - pad, 0):rows[-1] + pad + 1]


@dataclass
class EnergyResult:
    """The rough spheres' energy (mean luminance over each sphere's pixels) per render, against the truth."""

    scene: object  # the derived scene with the truth's compensation
    alphas: list[float]
    masks: list[np.ndarray]
    images: dict[str, np.ndarray]  # label → image
    energy: dict[str, list[float]]  # label → per-sphere mean luminance
    truth_sigma: list[float]  # per sphere: standard error of the truth's mean (its variance image)
    metrics: dict[str, dict[str, float]]  # label → flip_ldr, delta_e2000 over the spheres' pixels
    floor: dict[str, float]  # the same metrics between the truth and another seed
    exposure: float
    seconds: dict[str, float]


def measure_energy(scene, *, store: Path | None = None, reference_spp: int = MS_REFERENCE_SPP,
                   local_spp: int = MS_LOCAL_SPP) -> EnergyResult | None:
    """Render ``scene``'s rough spheres (:func:`rough_spheres`) path-traced with the truth's compensation
    (seeds 0 and 1: the second gives the noise floor) and without any, and locally with each method;
    measure each sphere's energy and the metrics against the truth.  Path-traced renders go through
    the reference store (:func:`brdfkit.render.references.get_reference`): rendered once, then read."""
    from brdfkit.compare import compare
    from brdfkit.display import auto_exposure
    from brdfkit.render.service import Method, render

    from .suite import LOCAL_SEED

    scenes = {m: rough_spheres(scene, m) for m in MS_METHODS}
    if scenes[MS_TRUTH] is None:
        return None
    seconds = {}
    t = time.perf_counter()
    refs = {}
    for label, m, seed in ((f"path traced, {MS_TRUTH} (truth)", MS_TRUTH, 0), ("floor", MS_TRUTH, 1),
                           ("path traced, none", "none", 0)):
        refs[label] = section_reference(scenes[m], spp=reference_spp, seed=seed, store=store)
    seconds["path-traced renders (from the store; rendered only when missing)"] = time.perf_counter() - t
    truth_label = f"path traced, {MS_TRUTH} (truth)"
    t = time.perf_counter()
    images = {truth_label: refs[truth_label].image, "path traced, none": refs["path traced, none"].image}
    masks = None
    for m in MS_METHODS:
        s = scenes[m]
        lr = render(s, Method.local(), spp=local_spp, seed=LOCAL_SEED)  # the plan's effects
        images[f"local, {m}"] = lr.image
        if masks is None:
            masks = [sphere_pixels(lr, k) for k in range(len(s.shapes))]
    seconds["local renders"] = time.perf_counter() - t
    union = np.any(masks, axis=0)
    truth = refs[truth_label]
    exposure = auto_exposure(truth.image, union)
    energy = {label: [float(_luminance(img)[mk].mean()) for mk in masks] for label, img in images.items()}
    # The luminance's standard error per pixel, bounded above by taking the channels as fully correlated
    # (one path carries all three): Σ w_c σ_c.
    lum_sd = np.sqrt(np.maximum(truth.variance.astype(np.float64), 0.0)) @ np.asarray(_lum_weights())
    sigma = [float(math.sqrt(np.square(lum_sd[mk]).sum()) / mk.sum()) for mk in masks]
    names = ENERGY_METRICS
    metrics = {}
    for label, img in images.items():
        if label == truth_label:
            continue
        res = compare(truth.image, img, metrics=names, exposure=exposure, mask=union)
        metrics[label] = {k: float(res[k].value) for k in names}
    res = compare(truth.image, refs["floor"].image, metrics=names, exposure=exposure, mask=union)
    floor = {k: float(res[k].value) for k in names}
    return EnergyResult(scenes[MS_TRUTH], [float(s.material.alpha) for s in scenes[MS_TRUTH].shapes], masks, images,
                        energy, sigma, metrics, floor, exposure, seconds)


def section_store() -> Path | None:
    """The folder of this module's committed path-traced renders: in this checkout's ``references/``, else in
    the shipped store (a wheel); None where neither has it."""
    from brdfkit.render.references import REPO_STORE, package_store

    for base in (REPO_STORE, package_store()):
        if base is not None and (base / SECTION_STORE).is_dir():
            return base / SECTION_STORE
    return None


def section_reference(scene, *, spp: int, seed: int, store: Path | None = None):
    """A full-depth path-traced render of ``scene`` through the reference store: with ``store`` None, the
    committed one (:func:`section_store`) when it is current, else the default stores (rendered once,
    then read); otherwise ``store`` (read and written)."""
    from brdfkit.errors import UserError
    from brdfkit.render.references import get_reference

    if store is None and section_store() is not None:
        try:
            return get_reference(scene, spp=spp, max_depth=-1, seed=seed, store=section_store(),
                                 render_if_missing=False, progress=False)
        except UserError:
            pass  # missing or stale (the code changed since it was committed): the user's store renders it
    return get_reference(scene, spp=spp, max_depth=-1, seed=seed, store=store, progress=False)


def _lum_weights():
    from brdfkit.colour import REC709_LUMINANCE

    return REC709_LUMINANCE


def _store_of(results) -> Path | None:
    """Where the section keeps its renders: the folder the report's own references came from when the
    user named one (``--store``), else the default stores."""
    from brdfkit.render.references import package_store, user_store

    for r in results:
        path = getattr(r.reference, "path", None)
        if path is None:
            continue
        folder = Path(path).parent.resolve()
        defaults = {p.resolve() for p in (package_store(), user_store()) if p is not None}
        return None if folder in defaults else folder
    return None


def multiple_scattering_section(results, *, store: Path | None = None) -> Section:
    t0 = time.perf_counter()
    title = "Energy the microfacet model loses: multiple-scattering compensation"
    result = next((r for r in results if r.scene.name == MS_SCENE), None)
    scene = None if result is None else result.scene
    if scene is None:
        msg = f"{MS_SCENE} is not in this run (--scenes): this section renders its rough microfacet spheres."
        return _section("energy", title, [f"<p>{H.escape(msg)}</p>"], [md_escape(msg)], t0)
    e = measure_energy(scene, store=store if store is not None else _store_of(results))
    if e is None:
        msg = f"{MS_SCENE} has no microfacet sphere the compensation tables cover (alpha ≤ 1, exact Smith Λ)."
        return _section("energy", title, [f"<p>{H.escape(msg)}</p>"], [md_escape(msg)], t0)
    html, md = energy_parts(e, MS_SCENE, interreflected=interreflected_share(result, e))
    return _section("energy", title, html, md, t0)


def interreflected_share(r, e: EnergyResult) -> tuple[float, int] | None:
    """(the share of the spheres' light, in the report's own renders of the whole scene, that arrives after
    more than one bounce: Mitsuba depth ∞ against depth 2 over the spheres' pixels; its spp), or None where
    the report has no such pair.  What removing the scene's other shapes leaves out, at most."""
    full, direct = _common_rungs(r, "mitsuba depth ∞", "mitsuba depth 2")
    if full is None:
        return None
    union = np.any(e.masks, axis=0)
    total = float(_luminance(full.image)[union].mean())
    return (total - float(_luminance(direct.image)[union].mean())) / total if total > 0 else None, full.spp


def energy_parts(e: EnergyResult, scene_name: str, *, interreflected=None) -> tuple[list[str], list[str]]:
    """The HTML and Markdown parts of the energy-compensation section for a measured :class:`EnergyResult`;
    ``interreflected``: :func:`interreflected_share` of the whole scene, stated beside the removal."""
    from brdfkit.compare.metrics import heading
    from brdfkit.display import display_u8

    truth_label = f"path traced, {MS_TRUTH} (truth)"
    n_px = [int(m.sum()) for m in e.masks]
    roughest = int(np.argmax(e.alphas))
    kept = e.energy["path traced, none"][roughest] / e.energy[truth_label][roughest]
    intro = (f"{scene_name}'s rough microfacet spheres, alone (its other shapes removed, so that the path-traced "
             f"renders cost seconds), with multiple_scattering = {', '.join(MS_METHODS)}. Full transport here is "
             f"Mitsuba path tracing at every depth ({MS_REFERENCE_SPP} spp, brdfkit's BSDF plugin) of the "
             f"{MS_TRUTH}-compensated model. Path tracing the single-scattering model loses the energy too (on the "
             f"roughest sphere, α {e.alphas[roughest]:g}, it keeps {100 * kept:.1f} % of the truth's): the light "
             "lost bounces among the microfacets, which a one-bounce BRDF never returns at any path depth. The "
             "compensated albedo agrees with a brute-force random walk on the microsurface (docs/multiple-scattering.md: "
             "within 2e-5 with F = 1; with a conductor's Fresnel both compensations are approximations, Kulla–Conty "
             "low by up to 0.044 in albedo for gold), and that walk models height-correlated masking: for spheres "
             "with another masking the truth is the best model available, not an exact one. Energy is the mean "
             "luminance over each sphere's pixels (those that show that sphere only, from the local render's shape "
             f"index: {', '.join(map(str, n_px))} pixels), relative to the truth's; ± is the truth's standard error "
             "from its variance image (an upper bound: its colour channels taken as fully correlated).")
    sharpest = int(np.argmin(e.alphas))
    pt_none = e.energy["path traced, none"][sharpest] / e.energy[truth_label][sharpest]
    local_kc = e.energy[f"local, {MS_TRUTH}"][sharpest] / e.energy[truth_label][sharpest]
    intro += (f" The local renderer draws direct light only: on the sharpest sphere (α {e.alphas[sharpest]:g}), where "
              f"compensation changes little (path traced without it: {100 * pt_none:.1f} % of the truth's), local "
              f"{MS_TRUTH} has {100 * local_kc:.1f} % — the rest is light the spheres reflect onto each other.")
    if interreflected is not None and interreflected[0] is not None:
        intro += (f" In the whole scene, light reflected more than once is {100 * interreflected[0]:.1f} % of these "
                  f"spheres' light (the report's Mitsuba depth ∞ against depth 2, {interreflected[1]} spp): at most that "
                  "is left out by removing the other shapes.")
    headers = ["render"] + [f"α {a:g}" for a in e.alphas] + [heading(m) for m in ENERGY_METRICS]
    rows = [[truth_label] + [f"{v:.4g} ± {s:.1g}" for v, s in zip(e.energy[truth_label], e.truth_sigma)]
            + [e.floor[m] for m in ENERGY_METRICS]]
    for label in [k for k in e.images if k != truth_label]:
        rows.append([label] + [f"{100 * v / t:.1f} %" for v, t in zip(e.energy[label], e.energy[truth_label])]
                    + [e.metrics[label][m] for m in ENERGY_METRICS])
    note = (f"The truth's row gives its mean luminance per sphere and, in the metric columns, its noise floor (the "
            f"metrics against another seed at {MS_REFERENCE_SPP} spp); the other rows give each sphere's energy as a "
            "share of the truth's and the metrics against the truth over the spheres' pixels.")
    union = np.any(e.masks, axis=0)
    figs = [H.figure(H.data_uri_png(display_u8(_crop(img, union), exposure=e.exposure)), [label], alt=label,
                     wide=True) for label, img in e.images.items()]
    cost = "; ".join(f"{k} {v:.1f} s" for k, v in e.seconds.items())
    html = [f"<p>{H.escape(intro)}</p>", H.table(headers, rows), f'<p class="note">{H.escape(note)} Display exposure '
            f"{e.exposure:+.2f} stops. Cost: {H.escape(cost)}.</p>", '<div class="grid">' + "".join(figs) + "</div>"]
    md = [md_escape(intro), _md_table(headers, rows), md_escape(note), f"Cost: {md_escape(cost)}."]
    return html, md


def section_links(sections: list[Section]) -> str:
    """A line of links to the sections, for the top of the page."""
    return ("<p>Across the suite: " + ", ".join(f'<a href="#{H.escape(s.id)}">{H.escape(s.title)}</a>' for s in sections)
            + ".</p>")


__all__ = ["Section", "report_sections", "planner_section", "artefacts_section", "multiple_scattering_section",
           "measured_contribution", "plan_rows", "measure_energy", "rough_spheres", "sphere_pixels", "md_escape",
           "artefact_folder", "headline", "load_ablation", "energy_parts", "section_links"]



def write_ablation(path: Path = ABLATION_FILE) -> Path:
    """Run ``brdfkit bench planner --json`` (minutes) and store its output at ``path`` with how, when and
    where it was made — what :func:`planner_section` shows.  ``python -m brdfkit.report.sections ablation``."""
    import datetime
    import os
    import platform
    import subprocess
    import sys

    from brdfkit.io import write_text

    command = ["brdfkit", "bench", "planner", "--json", "--no-progress"]
    repo = Path(__file__).resolve().parents[2]
    try:  # the commit whose code runs: read before the run, which takes minutes
        commit = subprocess.run(["git", "-C", str(repo), "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "brdfkit.cli", *command[1:]], capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"{' '.join(command)} failed (exit {proc.returncode}):\n{proc.stderr[-3000:]}")
    seconds = time.perf_counter() - t0
    data = json.loads(proc.stdout)
    from brdfkit.scene import load_scene, scene_hash

    data["about"] = {"scene_hashes": {n: scene_hash(load_scene(n)) for n in data.get("plans", {})},
                     "command": " ".join(command[:4]), "date": datetime.datetime.now(datetime.timezone.utc)
                     .strftime("%Y-%m-%d %H:%M UTC"), "commit": commit, "seconds": round(seconds, 1),
                     "machine": f"{os.cpu_count()} cores, {platform.machine()}, {platform.python_implementation()} "
                                f"{platform.python_version()}"}
    write_text(path, json.dumps(data, indent=1, ensure_ascii=False) + "\n")
    return path


def write_section_references() -> list[Path]:
    """Render the energy section's path-traced renders of the built-in scene into the checkout's
    ``references/sections/`` (to be committed), removing the stale ones they replace."""
    from brdfkit.errors import UserError
    from brdfkit.render.references import REPO_STORE, get_reference, remove_reference, stored_references
    from brdfkit.scene import load_scene

    if not REPO_STORE.is_dir():
        raise UserError("no checkout: the committed references are written into its references/ folder")
    folder = REPO_STORE / SECTION_STORE
    folder.mkdir(exist_ok=True)
    scene = load_scene(MS_SCENE)
    keep = []
    for m, seed in ((MS_TRUTH, 0), (MS_TRUTH, 1), ("none", 0)):
        ref = get_reference(rough_spheres(scene, m), spp=MS_REFERENCE_SPP, max_depth=-1, seed=seed, store=folder,
                            progress=False)
        keep.append(ref.path)
    for sidecar in stored_references(folder):
        if sidecar not in keep:
            remove_reference(sidecar)
    return keep


if __name__ == "__main__":
    import sys

    jobs = {"ablation": write_ablation, "references": write_section_references}
    if len(sys.argv) != 2 or sys.argv[1] not in jobs:
        sys.exit("usage: python -m brdfkit.report.sections ablation|references   (ablation reruns brdfkit bench "
                 "planner: minutes; references renders the energy section's path-traced renders)")
    print(jobs[sys.argv[1]]())
