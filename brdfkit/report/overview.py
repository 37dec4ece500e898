"""The first screen: one row per (scene, model) answering the report's questions, and its charts.

For each model group of each scene (:mod:`brdfkit.report.objects`):

- **correct?** the local renderer against Mitsuba's direct-only render on the same samples
  (:mod:`brdfkit.report.questions`);
- **how far** from full transport: LDR-FLIP (and ΔE2000) of the local render against the reference,
  beside the noise floor;
- **which effect** accounts for most of that: the largest step of the approximation chain;
- **what it costs**: the local renderer at its knee, path tracing (full depth) at its knee and at
  the cheapest rung that matches local's error, and the cheapest method of all for a FLIP target
  (:mod:`brdfkit.report.cost`).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd

from brdfkit.render.references import converged

from .cost import SUMMARY_TARGET, knee, ladder, tied, to_match
from .objects import MIN_OBJECT_PIXELS
from .questions import MODEL_STEP
from .suite import BASE_METHOD


def method_ladders(candidates, key: str) -> dict:
    """Every method's ladder in region ``key``: the local Phong-shading ladder and each path depth."""
    methods = [BASE_METHOD] + list(dict.fromkeys(c.method for c in candidates if c.renderer == "mitsuba"))
    return {m: ladder(candidates, m, key) for m in methods}


def deepest_method(candidates) -> str | None:
    """The Mitsuba method with the largest depth (−1, unbounded, counts as deepest)."""
    depths = {c.max_depth: c.method for c in candidates if c.renderer == "mitsuba"}
    if not depths:
        return None
    return depths[-1] if -1 in depths else depths[max(depths)]


def group_correct(check, group) -> tuple[bool | None, str]:
    """Whether the local renderer is right on a (scene, model) row, and the objects it is wrong on.

    A row is correct only when its pooled region *and* each of its scored objects agree: a few wrong
    pixels along one object's edge are diluted in the union of all the model's objects. ``None`` where
    the pair was not checked."""
    agrees = check.agrees(group.key)
    if agrees is None:
        return None, ""
    wrong = [o for o in group.objects if o.scored and check.agrees(f"object:{o.index}") is False]
    text = "; ".join(f"{o.name} {100 * check.significant[f'object:{o.index}']:.2g} %" for o in wrong)
    return bool(agrees) and not wrong, text


def summary_rows(results) -> pd.DataFrame:
    """One row per (scene, model group): the numbers of the first screen (CSV: summary.csv)."""
    rows = []
    for r in results:
        q = r.questions
        deep = deepest_method(r.candidates)
        base = next(c for c in r.candidates if c.method == BASE_METHOD and c.spp == max(
            cc.spp for cc in r.candidates if cc.method == BASE_METHOD))
        for g in r.groups:
            row = {"scene": r.scene.name, "model": g.model, "objects": len(g.objects), "pixels": g.pixels,
                   "scored": g.scored}
            if not g.scored:
                rows.append(row)
                continue
            key = g.key
            floor = r.region_floors[key]["flip_ldr"]
            correct, wrong = group_correct(q.check, g)
            # False where the reference the gap is measured against ran out of budget before its convergence
            # criterion held (its sidecar says so); None for a reference stored before references converged
            row["reference_converged"] = converged(r.reference.meta)
            row.update({"correct_significant_fraction": q.check.significant.get(key, math.nan),
                        "correct": correct, "correct_wrong_objects": wrong,
                        "correct_flip": q.check.metrics.get(key, {}).get("flip_ldr", math.nan),
                        "gap_flip": base.by_region[key]["flip_ldr"], "flip_floor": floor,
                        "gap_delta_e2000": base.by_region[key]["delta_e2000"]})
            big = q.largest(key)
            row["largest_effect"] = big.effect if big is not None else None
            row["largest_effect_flip"] = big.value(key) if big is not None else math.nan
            for s in q.steps:
                row[f"effect_flip[{s.effect}]"] = s.value(key)
            ladders = method_ladders(r.candidates, key)
            k_local = knee(ladders[BASE_METHOD], floor)
            row.update(_rung("local_knee", k_local.rung if k_local else None))
            if deep is not None:
                k_path = knee(ladders[deep], floor)
                row["path_method"] = deep
                row.update(_rung("path_knee", k_path.rung if k_path else None))
                row.update(_rung("path_match_local", to_match(ladders[deep], k_local.rung.error) if k_local else None))
            # the cheapest, or a tie of methods within timing noise of it in an order no timing decides
            # (cost.tied): the first is "cheapest", the others "method N spp SECONDS s (LOW–HIGH s)", "; "-separated
            group = tied(ladders, SUMMARY_TARGET)
            best = group[0] if group else None
            row["cheapest_method"] = best.method if best else None
            row.update(_rung("cheapest", best))
            row["cheapest_seconds_low"], row["cheapest_seconds_high"] = best.spread if best else (math.nan, math.nan)
            row["cheapest_tied_with"] = "; ".join(
                f"{r.method} {r.spp} spp {r.seconds:.6g} s ({r.spread[0]:.6g}–{r.spread[1]:.6g} s)" for r in group[1:]) or None
            rows.append(row)
    return pd.DataFrame(rows)


def _rung(prefix: str, rung) -> dict:
    if rung is None:
        return {f"{prefix}_spp": None, f"{prefix}_seconds": math.nan, f"{prefix}_rays": math.nan,
                f"{prefix}_flip": math.nan}
    return {f"{prefix}_spp": rung.spp, f"{prefix}_seconds": rung.seconds, f"{prefix}_rays": rung.rays,
            f"{prefix}_flip": rung.error}


# --- the first screen as text ------------------------------------------------------------------------

#: Colour bands of the gap to full transport (LDR-FLIP): within noise (≤ 1.5 × the floor), small, visible, large.
GAP_BANDS = (("ok", 0.05), ("warn", 0.15))


def _sig(x: float, digits: int) -> str:
    """``x`` to about ``digits`` significant digits, never in exponent form (x < 10^6)."""
    if x >= 10 ** (digits - 1):
        return f"{x:.0f}"
    return f"{x:.{digits}g}"


def fmt_seconds(s: float, digits: int = 3) -> str:
    if s != s:
        return "–"
    return f"{_sig(s * 1e3, digits)} ms" if s < 1.0 else f"{_sig(s, digits)} s"


def fmt_count(n: float, digits: int = 3) -> str:
    if n != n:
        return "–"
    for div, unit in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if n >= div:
            return f"{_sig(n / div, digits)} {unit}"
    return _sig(n, digits)


def _rung_text(row, prefix: str) -> str:
    def get(name):
        return getattr(row, f"{prefix}_{name}")

    return f"{int(get('spp'))} spp · {fmt_seconds(get('seconds'), 2)} · {fmt_count(get('rays'), 2)}"


#: Short effect names for the summary (the scene sections use the full ones).
SHORT_EFFECT = {"classic form (normalisation)": "classic form", "spectral transport": "spectral",
                "ambient occlusion": "ambient occl.", MODEL_STEP: "model"}


def _short_method(method: str) -> str:
    """``mitsuba depth ∞`` → ``path ∞``; ``local (Phong shading)`` → ``local``."""
    return "local" if method.startswith("local") else method.replace("mitsuba depth ", "path ")


def _given(v) -> bool:
    return v is not None and v == v


def summary_cells(row, ladder_spp: tuple[int, int]) -> list[tuple[str, str]]:
    """(text, css class) per column of the summary table for one summary row."""
    scene_model = [(row.scene, ""), (f"{row.model} ({int(row.objects)})", "")]
    if not row.scored:
        why = f"not scored: {int(row.pixels)} px < {MIN_PIXELS_TEXT}"
        scene_model[1] = (f"{row.model} ({int(row.objects)})", "")
        return scene_model + [(why, "na")] * 6
    if not isinstance(row.correct, (bool, np.bool_)):
        correct = ("not checked", "na")
    elif row.correct:
        correct = (f"yes · {100 * row.correct_significant_fraction:.2g} %", "good")
    elif getattr(row, "correct_wrong_objects", ""):
        correct = (f"NO · {row.correct_wrong_objects}", "bad")
    else:
        correct = (f"NO · {100 * row.correct_significant_fraction:.2g} %", "bad")
    gap, floor = row.gap_flip, row.flip_floor
    cls = "good" if gap <= 1.5 * floor else next((c for c, t in GAP_BANDS if gap < t), "bad")
    gap_text = f"{gap:.3g} (noise {floor:.2g})"
    converged = getattr(row, "reference_converged", None)
    if isinstance(converged, (bool, np.bool_)) and not converged:
        # the truth itself has not converged: its own error is in this figure (the scene's section says how much)
        gap_text += " · reference not converged"
        cls = "warn" if cls in ("good", "ok") else cls
    if not isinstance(row.largest_effect, str):
        largest = ("none (all 0 by proof)", "good")
    else:
        v = row.largest_effect_flip
        name = SHORT_EFFECT.get(row.largest_effect, row.largest_effect)
        largest = (f"{name} {v:.2g}{' (≈ noise)' if v <= floor else ''}",
                   "good" if v <= floor else "")
    local = (_rung_text(row, "local_knee"), "") if _given(row.local_knee_spp) else ("no knee: no scored rung", "na")
    lo, hi = ladder_spp
    if not isinstance(getattr(row, "path_method", None), str):
        match = ("no path ladder", "na")
    elif not _given(row.path_match_local_spp):
        match = (f"not reached ≤ {hi} spp", "warn")
    else:
        match = (f"{_short_method(row.path_method)}: {_rung_text(row, 'path_match_local')}", "")
    if not isinstance(row.cheapest_method, str):
        best = ("none reaches it", "na")
    else:
        text = f"{_short_method(row.cheapest_method)} {int(row.cheapest_spp)} spp · {fmt_seconds(row.cheapest_seconds, 2)}"
        ties = getattr(row, "cheapest_tied_with", None)
        if isinstance(ties, str) and ties:
            # within timing noise of each other (or the same work): no method is the cheapest. Each with its
            # timings' spread, the reason they are not ranked; "~", not "=": their medians may differ.
            first = (f"{_short_method(row.cheapest_method)} {int(row.cheapest_spp)} spp · "
                     f"{_spread_text(row.cheapest_seconds_low, row.cheapest_seconds_high)}")
            text = "tie: " + " ~ ".join([first] + [_tie_text(t) for t in ties.split("; ")])
        best = (text, "good" if str(row.cheapest_method).startswith("local") else "")
    return scene_model + [correct, (gap_text, cls), largest, local, match, best]


def _spread_text(low: float, high: float) -> str:
    """A timing spread as the summary's tie cell writes it: ``"2.8–7.9 ms"``."""
    if high < 1.0:
        return f"{_sig(low * 1e3, 2)}–{_sig(high * 1e3, 2)} ms"
    return f"{_sig(low, 2)}–{_sig(high, 2)} s"


def _tie_text(member: str) -> str:
    """``"mitsuba depth 2 16 spp 0.0123 s (0.0104–0.0141 s)"`` (a ``cheapest_tied_with`` member: method, spp,
    median and spread of its timings) as the summary's tie cell writes it: ``"path 2 16 spp · 10–14 ms"``."""
    import re

    m = re.fullmatch(r"(.+) (\d+) spp (\S+) s \((\S+)–(\S+) s\)", member)
    if m is None:
        raise ValueError(f"cheapest_tied_with: not 'method N spp SECONDS s (LOW–HIGH s)': {member!r}")
    method, spp, _, low, high = m.groups()
    return f"{_short_method(method)} {spp} spp · {_spread_text(float(low), float(high))}"


MIN_PIXELS_TEXT = f"{MIN_OBJECT_PIXELS} px"

SUMMARY_HEADERS = ("scene", "model (objects)",
                   "1 · correct? px-channels ≠ direct-only",
                   "2 · gap to full transport: FLIP",
                   "2 · largest effect: FLIP",
                   "3 · local knee: spp · time · rays",
                   "3 · path tracing to match local",
                   f"3 · cheapest to FLIP ≤ {SUMMARY_TARGET}")


# --- stand-ins on one truth --------------------------------------------------------------------------

#: A parameter list's separator (not the commas inside an RGB list).
_PART = re.compile(r",\s(?![^\[]*\])")


def _parts(truth: str) -> tuple[str, list[str]]:
    """("GGX", ["alpha 0.81", "kd 0", ...]) from an object's truth text ("GGX: alpha 0.81, kd 0, ...")."""
    name, _, rest = truth.partition(": ")
    return name, [p for p in _PART.split(rest) if p]


def stand_in_table(results) -> tuple[list[str], list[list[tuple[str, str]]], list[str]]:
    """(headers, rows, notes) of "stand-ins against one truth": one row per truth that stand-ins draw
    (scenes whose materials name truths), one column per stand-in model with its model step (the
    stand-in against its truth, both local, over the object's own pixels) · its gap to full transport ·
    the local time of the scene drawn by that model; the closest stand-in (the smallest model step; a
    runner-up within the noise floor of it ties); the largest transport step beside them. A truth shows
    what tells it from the scene's other truths; ``notes`` say what they share. Cells: (text, css class)."""
    models: list[str] = []
    rows, notes = [], []
    for r in results:
        q = r.questions
        model = next((s for s in q.steps if s.effect == MODEL_STEP), None)
        if model is None:
            continue
        base = next(c for c in r.candidates if c.method == BASE_METHOD and c.spp == max(
            cc.spp for cc in r.candidates if cc.method == BASE_METHOD))
        by_truth: dict[str, list] = {}
        for g in r.groups:
            for o in g.objects:
                if o.truth and o.scored:
                    by_truth.setdefault(o.truth, []).append(o)
                    models += [o.model] if o.model not in models else []
        shared = None
        for truth in by_truth:
            parts = _parts(truth)
            shared = set(parts[1]) if shared is None else shared & set(parts[1])
        first = next(iter(by_truth), "")
        name, parts = _parts(first)
        if len(by_truth) > 1 and shared:
            notes.append(f"{r.scene.name}: every truth is {name}, " + ", ".join(p for p in parts if p in shared)
                         + "; each row names what differs.")
        costs = getattr(r, "stand_in_seconds", {}) or {}
        for truth, objs in by_truth.items():
            name, parts = _parts(truth)
            label = name + " " + ", ".join(p for p in parts if not (len(by_truth) > 1 and p in (shared or ())))
            keys = {o.model: f"object:{o.index}" for o in objs}
            step = {m: model.value(k) for m, k in keys.items()}
            order = sorted(step, key=step.get)
            best = order[0]
            floor = r.region_floors[keys[best]]["flip_ldr"]
            ties = [m for m in order[1:] if step[m] - step[best] <= floor]
            cells = {}
            for m, k in keys.items():
                t = f" · {fmt_seconds(costs[m], 2)}" if m in costs else ""
                cells[m] = (f"{step[m]:.3g} · {base.by_region[k]['flip_ldr']:.3g}{t}",
                            "good" if m == best or m in ties else "")
            closest = (f"{best} ({step[best]:.3g})" + (f", ties {', '.join(ties)} (within noise)" if ties else ""), "good")
            transport = [(s.value(k), s.effect) for s in q.steps if s.effect != MODEL_STEP for k in keys.values()]
            transport = [t for t in transport if t[0] == t[0]]
            big = max(transport) if transport else None
            t_cell = (f"{SHORT_EFFECT.get(big[1], big[1])} {big[0]:.2g}", "") if big and big[0] > 0 else ("none", "good")
            rows.append(([(r.scene.name, ""), (label.strip(), "")], cells, [closest, t_cell]))
    headers = ["scene", "truth (what the path tracer renders)"] + [f"{m}: model step · gap · time" for m in models] \
        + ["closest stand-in", "largest transport step: FLIP"]
    table = [head + [cells.get(m, ("–", "na")) for m in models] + tail for head, cells, tail in rows]
    return headers, table, notes
