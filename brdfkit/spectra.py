"""Spectra by name or by table, as scene files and Python give them (:class:`brdfkit.colour.Spectrum`).

A colour parameter, an emitted quantity or a conductor's index may be a table instead of RGB:

==========================================================  ====================================
``{ type = "blackbody", temperature = 3000, scale = 10 }``   Planck's law at ``temperature`` K
``{ type = "illuminant", name = "A", scale = 10 }``          a CIE illuminant (colour-science):
                                                            A, D50, D65, F1…F12 (= FL1…FL12), …
``{ type = "spectrum", value = [[400, 0.1], [700, 0.8]] }``   wavelength (nm) / value pairs
``{ type = "spectrum", filename = "lamp.spd" }``             a file of such pairs (Mitsuba's .spd)
``{ type = "colorchecker", name = "dark skin" }``            a ColorChecker patch's reflectance
                                                            (colour-science's "ColorChecker N Ohta")
==========================================================  ====================================

``blackbody`` and ``spectrum`` are Mitsuba's own names.  Emission spectra are *shapes*: ``scale`` (default
1) is the luminance Y an RGB light of the same brightness would have, so ``intensity = { type =
"blackbody", temperature = 3000, scale = 10 }`` is as bright as ``intensity = 10`` in grey.
Reflectances must lie in [0, 1].  A conductor's index by material name, ``fresnel = { type =
"conductor", material = "Au" }``, reads the ``eta`` and ``k`` spectra Mitsuba ships
(``mitsuba/data/ior/*.spd``; :func:`conductor_names` lists them).
"""

from __future__ import annotations

import math
import os
from functools import lru_cache
from pathlib import Path

import numpy as np

from .colour import WAVELENGTHS, Spectrum
from .errors import did_you_mean, quote
from .params import check_choice, check_rgb, check_scalar, check_string, show

SPECTRUM_TYPES = ("blackbody", "illuminant", "spectrum", "colorchecker")
#: Temperatures accepted for a blackbody, K: below 500 K nothing visible is emitted (Y underflows).
BLACKBODY_RANGE = (500.0, 100000.0)
#: The ColorChecker set used by name.
COLORCHECKER = "ColorChecker N Ohta"
#: Most wavelength/value pairs in a spectrum table (a 1 nm table over 300–1000 nm has 701).
MAX_SPECTRUM_SAMPLES = 10000


def is_spectrum_spec(value) -> bool:
    return isinstance(value, dict) and value.get("type") in SPECTRUM_TYPES


def illuminant_names() -> list[str]:
    import colour

    return sorted(colour.SDS_ILLUMINANTS)


def colorchecker_names() -> list[str]:
    import colour

    return list(colour.SDS_COLOURCHECKERS[COLORCHECKER])


def _ior_folder() -> Path:
    import importlib.util

    spec = importlib.util.find_spec("mitsuba")
    return Path(spec.origin).parent / "data" / "ior"


def conductor_names() -> list[str]:
    """Materials whose complex index Mitsuba ships (``Au``, ``Cu``, ``Cr``, ``Ag``, ``Al``, …)."""
    return sorted({p.name.split(".")[0] for p in _ior_folder().glob("*.eta.spd")})


def read_spd(path, *, name: str) -> tuple[np.ndarray, np.ndarray]:
    """A ``.spd`` file: lines of ``wavelength value`` (nm), ``#`` comments; increasing wavelengths."""
    from .errors import UserError
    from .io import resolve_input

    try:
        path = resolve_input(path, what="spectrum file", label=name, hint=" (.spd)")
    except UserError as err:
        raise ValueError(str(err)) from None  # the scene loader puts the scene file in front
    rows = []
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise ValueError(f"{name}: cannot read {path} ({getattr(err, 'strerror', None) or err})") from None
    for i, line in enumerate(lines, 1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        parts = text.replace(",", " ").split()
        try:
            pair = [float(p) for p in parts]
        except ValueError:
            raise ValueError(f"{name}: {path}:{i}: expected 'wavelength value', got {quote(line.strip())}") from None
        if len(pair) != 2:
            raise ValueError(f"{name}: {path}:{i}: expected 'wavelength value', got {quote(line.strip())}")
        rows.append(pair)
    return _pairs(name, rows)


def _pairs(name: str, rows) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(rows, (list, tuple)) or len(rows) < 2 or len(rows) > MAX_SPECTRUM_SAMPLES:
        raise ValueError(f"{name}: expected 2 to {MAX_SPECTRUM_SAMPLES} [wavelength, value] pairs, got {show(rows)}")
    w, v = [], []
    for i, row in enumerate(rows):
        if not (isinstance(row, (list, tuple)) and len(row) == 2):
            raise ValueError(f"{name}[{i}]: expected a pair [wavelength in nm, value], got {show(row)}")
        w.append(check_scalar(f"{name}[{i}][0]", row[0], 100.0, 2000.0))
        v.append(check_scalar(f"{name}[{i}][1]", row[1]))
    w, v = np.array(w), np.array(v)
    if np.any(np.diff(w) <= 0):
        raise ValueError(f"{name}: wavelengths must increase, got {show(w.tolist())}")
    if w[0] > WAVELENGTHS[-1] or w[-1] < WAVELENGTHS[0]:
        raise ValueError(f"{name}: the wavelengths {w[0]:g}…{w[-1]:g} nm miss the visible range "
                         f"{WAVELENGTHS[0]}…{WAVELENGTHS[-1]} nm")
    return w, v


#: Largest ``scale`` of a spectrum: every quantity a spectrum gives is bounded well below it (an
#: emission by lights.base.MAX_EMISSION = 1e15), and a larger one overflows the colour integrals.
MAX_SCALE = 1e15


def _scale(name: str, table: dict) -> float:
    return check_scalar(f"{name}.scale", table.get("scale", 1.0), 0.0, MAX_SCALE)


_KEYS = {"blackbody": ("type", "temperature", "scale"), "illuminant": ("type", "name", "scale"),
         "spectrum": ("type", "value", "filename", "scale"), "colorchecker": ("type", "name")}


def spectrum_from_spec(name: str, table: dict, *, kind: str, lo: float = 0.0, hi: float = math.inf) -> Spectrum:
    """A :class:`Spectrum` of ``kind`` from its table (see the module docstring); ``ValueError``
    naming ``name`` and the key.  Values must lie in [lo, hi] (a reflectance in [0, 1])."""
    kinds = check_choice(f"{name}.type", table.get("type"), SPECTRUM_TYPES)
    for key in table:
        if key not in _KEYS[kinds]:
            raise ValueError(f"{name}.{key}: unknown key for a {kinds} spectrum; allowed: {', '.join(_KEYS[kinds])}"
                             f"{did_you_mean(key, _KEYS[kinds])}")
    spec = {k: table[k] for k in table}
    if kinds == "blackbody":
        if kind != "emission":
            raise ValueError(f"{name}.type: a blackbody is an emission spectrum, not a {kind}")
        t = check_scalar(f"{name}.temperature", table.get("temperature"), *BLACKBODY_RANGE)
        lam = np.asarray(WAVELENGTHS, dtype=np.float64)
        w, v = lam, _planck(lam, t)
    elif kinds == "illuminant":
        if kind != "emission":
            raise ValueError(f"{name}.type: an illuminant is an emission spectrum, not a {kind}")
        w, v = _illuminant(name, check_string(f"{name}.name", table.get("name")))
    elif kinds == "colorchecker":
        if kind != "reflectance":
            raise ValueError(f"{name}.type: a ColorChecker patch is a reflectance, not a {kind}")
        w, v = _colorchecker(name, check_string(f"{name}.name", table.get("name")))
    else:
        if ("value" in table) == ("filename" in table):
            raise ValueError(f"{name}: give exactly one of value (wavelength/value pairs) or filename")
        if "value" in table:
            w, v = _pairs(f"{name}.value", table["value"])
        else:
            w, v = read_spd(check_string(f"{name}.filename", table["filename"]), name=f"{name}.filename")
    if np.any(v < lo) or np.any(v > hi):
        bad = float(v[(v < lo) | (v > hi)][0])
        raise ValueError(f"{name}: a {kind} spectrum's values must lie in [{lo:g}, {hi:g}], got {bad:g}")
    s = Spectrum(w, v, kind, spec)
    if kind == "emission":
        y = s.luminance()
        if not y > 0:
            raise ValueError(f"{name}: the spectrum emits nothing visible (its luminance is 0)")
        s = Spectrum(w, v * (_scale(name, table) / y), kind, spec)
    return s


def check_colour(name: str, value, lo: float = 0.0, hi: float = math.inf, *, kind: str = "reflectance",
                 lo_open: bool = False):
    """A colour parameter: an RGB triple as :func:`brdfkit.params.check_rgb`, or a spectrum — a table
    (:func:`spectrum_from_spec`: blackbody, illuminant, spectrum, colorchecker) or a
    :class:`brdfkit.colour.Spectrum` — of ``kind`` ("reflectance", "emission", "ior")."""
    if isinstance(value, dict):
        value = spectrum_from_spec(name, value, kind=kind, lo=lo, hi=hi)
    if isinstance(value, Spectrum):
        if value.kind != kind:
            raise ValueError(f"{name}: expected a {kind} spectrum, got a {value.kind} one")
        bad = (value.values < lo) | (value.values > hi) | ((value.values <= lo) if lo_open else False)
        if np.any(bad):
            raise ValueError(f"{name}: a {kind} spectrum's values must lie in {'(' if lo_open else '['}{lo:g}, "
                             f"{hi:g}], got {float(value.values[bad][0]):g}")
        return value
    return check_rgb(name, value, lo, hi, lo_open=lo_open)


def _planck(lam_nm: np.ndarray, t: float) -> np.ndarray:
    """Planck's spectral radiance shape at ``t`` K (relative; the scale is normalised away)."""
    c2 = 1.4387769e-2  # second radiation constant, m·K
    lam = lam_nm * 1e-9
    with np.errstate(over="ignore"):
        return 1.0 / (lam ** 5 * np.expm1(c2 / (lam * t)))


@lru_cache(maxsize=64)
def _illuminant_table(key: str):
    import colour

    sd = colour.SDS_ILLUMINANTS[key]
    return np.asarray(sd.wavelengths, dtype=np.float64), np.asarray(sd.values, dtype=np.float64)


def _illuminant(name: str, which: str):
    names = illuminant_names()
    key = which if which in names else (f"FL{which[1:]}" if which.startswith("F") and f"FL{which[1:]}" in names else None)
    if key is None:
        raise ValueError(f"{name}.name: expected a CIE illuminant ({', '.join(n for n in names if len(n) <= 5)}, …), "
                         f"got {quote(which)}")
    return _illuminant_table(key)


def _colorchecker(name: str, which: str):
    import colour

    patches = colour.SDS_COLOURCHECKERS[COLORCHECKER]
    if which not in patches:
        raise ValueError(f"{name}.name: expected a ColorChecker patch ({', '.join(patches)}), got {quote(which)}")
    sd = patches[which]
    return np.asarray(sd.wavelengths, dtype=np.float64), np.asarray(sd.values, dtype=np.float64)


@lru_cache(maxsize=64)
def conductor_spectra(material: str) -> tuple[Spectrum, Spectrum]:
    """(eta, k) of a conductor Mitsuba ships, as ``ior`` spectra."""
    names = conductor_names()
    if material not in names:
        raise ValueError(f"material: expected a conductor Mitsuba ships data for ({', '.join(names)}), got {quote(material)}")
    folder = _ior_folder()
    out = []
    for part in ("eta", "k"):
        w, v = read_spd(folder / f"{material}.{part}.spd", name=f"material {material} {part}")
        out.append(Spectrum(w, v, "ior", {"type": "conductor-data", "material": material, "part": part}))
    return out[0], out[1]


def resolve_files(data, base_dir: str | os.PathLike):
    """``data`` (a parsed scene table) with every spectrum ``filename`` joined to ``base_dir`` (the scene
    file's folder); :func:`read_spd` checks it through :func:`brdfkit.io.resolve_input`."""
    if Path(base_dir) == Path("."):
        return data
    if isinstance(data, dict):
        out = {k: resolve_files(v, base_dir) for k, v in data.items()}
        name = out.get("filename")
        if out.get("type") == "spectrum" and isinstance(name, str) and name and not os.path.isabs(name):
            out["filename"] = os.path.join(base_dir, name)
        return out
    if isinstance(data, list):
        return [resolve_files(v, base_dir) for v in data]
    return data
