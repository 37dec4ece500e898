"""Files: atomic writes, output checks, safe file names, TOML input files, OpenEXR radiance and PNG display images.

Everything brdfkit writes goes through :func:`atomic_write`: the bytes land in
a temporary file beside the target and are renamed over it, so a killed
process leaves either the old file or the new one, never half of one.  The
temporary file is named ``.<name>.<pid>-<random><suffix>``: it is removed on
every exit path Python sees (an exception, Ctrl-C, SIGTERM through the CLI),
and a later write of the same file removes those of processes no longer alive
(a SIGKILL).  Outputs that belong together are one file (a multi-layer EXR with
radiance and variance, :func:`write_exr_layers`), so they are whole or absent
together.

Every render brdfkit writes — ``brdfkit render`` (local and Mitsuba), the reference store, sweeps'
references, a regression check's snapshots and failure files — has one layout, written by
:func:`write_render` and read by :func:`read_render`: a float32 OpenEXR with the mean as ``R, G, B``,
its variance of the pixel mean as the layer ``variance`` (``variance.R, variance.G, variance.B``)
when the render has one, and what identifies the render in the header (:class:`RenderHeader`:
``brdfkit_spp``, ``brdfkit_seed``, ``brdfkit_renderer``, ``brdfkit_variant``, ``brdfkit_spectral``, ...).
:func:`read_render` also reads the reference store's older layout: mean and variance as two files
(``<stem>.exr``, ``<stem>-var.exr``) beside a JSON sidecar ``<stem>.json`` that records their digests
and the settings.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import stat
import tempfile
import json
import tomllib
from dataclasses import dataclass, fields
from functools import lru_cache
from pathlib import Path

import numpy as np

from .errors import UserError, quote


#: Deepest nesting of TOML tables and arrays accepted in an input file (a scene, a sweep): they need 5
#: or so (a transform step's rotate axis), and parsing thousands of levels exhausts Python's recursion.
MAX_TOML_NESTING = 32


def resolve_input(path: str | os.PathLike, *, what: str = "file", label: str | None = None, given=None,
                  hint: str = "") -> Path:
    """The absolute path of an input file a user named (a scene file, a mesh, a spectrum, a sweep file):
    it must be an existing, readable regular file.  Every way it can fail — an empty name, a NUL byte,
    missing, a folder, a device, pipe or socket, a symbolic-link loop, no permission — is one
    :class:`UserError`.  Without ``label`` the message starts with the path; with one (``scene.toml:
    shapes[2].filename``) it starts with the label and quotes ``given`` (what the user wrote, default the
    path).  ``what`` names the kind of file, ``hint`` what is expected (``" (.toml)"``).  The one place
    brdfkit turns a name into a file it reads."""
    shown = os.fspath(path) if isinstance(path, (str, os.PathLike)) else path
    if label is None:
        prefix, subject = (shown if isinstance(shown, str) and shown else "''"), ""
    else:
        prefix, subject = label, " " + quote(shown if given is None else given)
    if not isinstance(shown, str):
        raise UserError(f"{label or 'file name'}: expected the name of a {what}, got {quote(shown)}")
    if not shown:
        raise UserError(f"{label + ': ' if label is not None else ''}the file name is empty; expected a {what}{hint}")
    if "\x00" in shown:
        raise UserError(f"{prefix}:{subject} contains a NUL character, which no file name can; expected a {what}")
    p = Path(shown)
    try:
        resolved = p.resolve()
        st = p.stat()  # the path as named: /dev/stdin is a pipe, whatever its link's text says
    except RuntimeError:  # Python 3.11's Path.resolve() on a loop of symbolic links
        raise UserError(f"{prefix}:{subject} is a loop of symbolic links; expected a {what}{hint}") from None
    except FileNotFoundError:
        looked = f" (looked for {p.absolute()})" if label is not None else ""
        raise UserError(f"{prefix}: no such {what}{subject}{looked}") from None
    except OSError as err:
        why = "is a loop of symbolic links" if err.errno == errno.ELOOP else f"cannot be read ({err.strerror or err})"
        raise UserError(f"{prefix}:{subject} {why}; expected a {what}{hint}") from None
    if stat.S_ISDIR(st.st_mode):
        raise UserError(f"{prefix}:{subject} is a folder, not a {what}{hint}")
    if not stat.S_ISREG(st.st_mode):
        raise UserError(f"{prefix}:{subject} is not a regular file (a device, pipe or socket); expected a {what}{hint}")
    if not os.access(resolved, os.R_OK):
        raise UserError(f"{prefix}:{subject} cannot be read (permission denied); expected a {what}")
    return resolved


def read_toml_text(path: str | os.PathLike, *, what: str, max_bytes: int, label: str | None = None,
                   too_big_hint: str = "") -> str:
    """The text of a TOML input file (``what``: "scene file", "sweep file"): a regular file of at most
    ``max_bytes`` bytes, UTF-8 (:func:`resolve_input` checks it first).  A folder, a device, a pipe or a
    socket is refused before it is read (``/dev/zero`` would be read without end, a FIFO would block)."""
    label = label or os.fspath(path)
    if isinstance(path, str) and not path:
        raise UserError(f"the name of the {what} is empty; expected a {what} (.toml)")
    resolved = _resolve_labelled(path, what=what, label=label, hint=" (.toml)")
    st = resolved.stat()
    if st.st_size > max_bytes:
        raise UserError(f"{label}: {st.st_size} bytes; a {what} may have at most {max_bytes}{too_big_hint}")
    try:
        data = resolved.read_bytes()
    except OSError as err:
        raise UserError(f"{label}: cannot read the {what} ({err.strerror or err})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise UserError(f"{label}: not UTF-8 text (byte {err.start}: {data[err.start:err.start + 1]!r}); "
                        f"{what}s are UTF-8 TOML") from None


def _resolve_labelled(path, *, what: str, label: str, hint: str = "") -> Path:
    """:func:`resolve_input` for a file whose own name (or ``label``, e.g. ``builtin:NAME``) leads the message."""
    try:
        return resolve_input(path, what=what, hint=hint)
    except UserError as err:
        shown = os.fspath(path)
        text = str(err)
        raise UserError(label + text[len(shown):] if text.startswith(shown) and label != shown else text) from None


def _toml_nesting(text: str) -> int:
    """An upper bound of the nesting depth of TOML ``text`` (brackets and braces outside strings)."""
    depth = worst = 0
    quote = None
    escaped = False
    for ch in text:
        if quote:
            if escaped:
                escaped = False
            elif ch == "\\" and quote == '"':
                escaped = True
            elif ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
            worst = max(worst, depth)
        elif ch in "]}":
            depth = max(depth - 1, 0)
        elif ch == "#":
            quote = "\n"  # a comment runs to the end of the line
    return worst


def parse_toml(text: str, *, label: str, what: str) -> dict:
    """TOML ``text`` parsed, every failure one :class:`UserError` naming ``label``: a syntax error,
    nesting deeper than :data:`MAX_TOML_NESTING` (checked before parsing)."""
    if not isinstance(text, str):
        raise UserError(f"{label}: expected TOML text, got {type(text).__name__}")
    if _toml_nesting(text) > MAX_TOML_NESTING:
        raise UserError(f"{label}: tables and arrays nested more than {MAX_TOML_NESTING} deep; a {what} needs "
                        "only a few levels")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise UserError(f"{label}: invalid TOML: {err}") from None
    except RecursionError:
        raise UserError(f"{label}: tables and arrays nested too deep to parse") from None


#: Longest default file stem made from a user's name (a scene name, a case name): well below
#: the 255-byte limit of common file systems once suffixes (``-var``, ``.exr``) are added.
MAX_STEM = 100


def safe_stem(name: str, *, fallback: str = "scene") -> str:
    """A file stem made from a user's ``name``: letters, digits, ``-``, ``_`` and ``.`` kept, anything
    else (``/``, ``..``, NUL, spaces) replaced by ``_``, no leading dot, at most :data:`MAX_STEM`
    characters (a long name keeps its start and gets a digest of the whole, so two names stay apart)."""
    stem = "".join(ch if (ch.isascii() and ch.isalnum()) or ch in "-_." else "_" for ch in str(name))
    stem = stem.lstrip(".") or fallback
    if len(stem) > MAX_STEM:
        stem = stem[:MAX_STEM - 9] + "-" + hashlib.sha256(str(name).encode("utf-8", "replace")).hexdigest()[:8]
    return stem


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale_temps(path) -> list[Path]:
    """Remove the temporary files :func:`atomic_write` left beside ``path`` in processes that are gone."""
    path = Path(path)
    removed = []
    for tmp in path.parent.glob(f".{path.name}.*"):
        pid = tmp.name[len(path.name) + 2:].split("-", 1)[0]
        if pid.isdigit() and int(pid) != os.getpid() and not _pid_alive(int(pid)):
            with contextlib.suppress(OSError):
                tmp.unlink()
                removed.append(tmp)
    return removed


def check_output_file(path, *, name: str, suffixes: tuple[str, ...]) -> Path:
    """An output file path checked before any work: the right suffix, not a folder, and a folder that
    can be written (created if missing).  ``name`` is the option (``--out``) for the message."""
    if isinstance(path, str) and not path:
        raise UserError(f"{name}: the file name is empty; expected a file name ending in {' or '.join(suffixes)}")
    out = Path(path)
    try:
        return _check_output_file(out, name=name, suffixes=suffixes)
    except OSError as err:  # a name too long for the file system, and the like
        raise UserError(f"{name} {quote(str(out))}: cannot write there ({err.strerror or err})") from None


def _check_output_file(out: Path, *, name: str, suffixes: tuple[str, ...]) -> Path:
    if out.suffix.lower() not in suffixes:
        raise UserError(f"{name} {out}: expected a file name ending in {' or '.join(suffixes)}, "
                        f"got {quote(out.suffix or 'no suffix')}")
    if out.is_dir():
        raise UserError(f"{name} {out}: is a folder; give a file name ending in {' or '.join(suffixes)}")
    check_output_dir(out.parent if str(out.parent) else Path("."), name=f"{name} {out}")
    if out.exists() and not os.access(out, os.W_OK):
        raise UserError(f"{name} {out}: the file exists and is not writable")
    return out


def check_output_dir(folder, *, name: str) -> Path:
    """A folder outputs will be written to: it, or its nearest existing parent, must be a writable folder.

    Checked by writing: a probe file is created there and removed at once, because ``os.access`` says yes
    to root for folders nobody can write (``/proc``); a long run then never ends in a write error."""
    if isinstance(folder, str) and not folder:
        raise UserError(f"{name}: the folder name is empty")
    folder = Path(folder)
    try:
        os.stat(folder)
    except OSError as err:
        if err.errno not in (errno.ENOENT, errno.ENOTDIR):  # a name too long, a loop of links
            raise UserError(f"{name}: cannot write there ({err.strerror or err})") from None
    existing = folder
    while not existing.exists():  # atomic_write creates missing folders; check the first that exists
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise UserError(f"{name}: cannot write in {existing} (not a writable folder)")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".brdfkit-probe.{os.getpid()}-", dir=existing)
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise UserError(f"{name}: cannot write in {existing} ({err.strerror or err})") from None
    return folder


def check_output_folder(folder, *, name: str = "-o/--out") -> Path:
    """A folder a command fills (compare's maps, the report, the lecture's artefacts), checked before any
    work: not an existing file, and writable (:func:`check_output_dir`)."""
    folder = Path(folder)
    if os.path.exists(folder) and not os.path.isdir(folder):  # (os.path: False for a name too long)
        raise UserError(f"{name} {folder}: exists and is not a folder")
    return check_output_dir(folder, name=f"{name} {folder}")


def write_failed(path, err: OSError) -> UserError:
    """The one message for a write that failed (a folder that cannot be made, a temporary file that
    cannot be created, a rename refused, a full disk): the path and the system's reason.  The up-front
    checks (:func:`check_output_dir`) cannot catch everything — as root ``os.access`` says yes to
    ``/proc`` — so every writer ends here whoever runs it."""
    return UserError(f"{path}: cannot write ({err.strerror or err})")


def make_dirs(folder) -> Path:
    """Create ``folder`` and its missing parents (as ``mkdir -p``); a failure is :func:`write_failed`."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise write_failed(folder, err) from None
    return folder


@contextlib.contextmanager
def atomic_write(path, suffix: str | None = None):
    """Yield a temporary path beside ``path``; rename it over ``path`` if the block succeeds.

    Every ``OSError`` of the write — making the folder, the temporary file, the block writing it,
    the rename — becomes :func:`write_failed` naming ``path``; the temporary file is removed."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        clean_stale_temps(path)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}-", suffix=suffix or path.suffix or ".tmp",
                                   dir=path.parent)
    except OSError as err:
        raise write_failed(path, err) from None
    try:
        os.close(fd)
        # mkstemp makes the file private (0600); give it the mode a plain open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException as err:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(err, OSError) and not isinstance(err, BrokenPipeError):
            raise write_failed(path, err) from None
        raise


def file_sha256(path, *, cached: bool = True) -> str:
    """The SHA-256 hex digest of a file's bytes.

    ``cached``: reuse the digest while the path, modification time and size are unchanged (mesh
    files hashed for every scene hash); an integrity check passes ``cached=False``.
    """
    p = Path(path)
    if not cached:
        return _sha256_cached.__wrapped__(str(p), 0, 0)
    st = p.stat()
    return _sha256_cached(str(p.resolve()), st.st_mtime_ns, st.st_size)


@lru_cache(maxsize=256)
def _sha256_cached(path: str, _mtime: int, _size: int) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_text(path, text: str) -> None:
    with atomic_write(path) as tmp:
        tmp.write_text(text)


def write_exr(path, image: np.ndarray, *, half: bool = False, channels: list[str] | None = None) -> None:
    """Write an ``(H, W, C)`` float image as OpenEXR (``half`` for float16 storage)."""
    from .backend import mitsuba

    mi = mitsuba()
    img = np.ascontiguousarray(np.asarray(image, dtype=np.float32))
    if img.ndim == 2:
        img = img[..., None]
    c = img.shape[2]
    if channels is None:
        channels = {1: ["Y"], 3: ["R", "G", "B"], 4: ["R", "G", "B", "A"]}.get(c) or [f"C{i}" for i in range(c)]
    fmt = {1: mi.Bitmap.PixelFormat.Y, 3: mi.Bitmap.PixelFormat.RGB,
           4: mi.Bitmap.PixelFormat.RGBA}.get(c, mi.Bitmap.PixelFormat.MultiChannel)
    bmp = mi.Bitmap(img, fmt, channels) if fmt == mi.Bitmap.PixelFormat.MultiChannel else mi.Bitmap(img, fmt)
    if half:
        bmp = bmp.convert(fmt, mi.Struct.Type.Float16, False)
    with atomic_write(path, ".exr") as tmp:
        _write_bitmap(bmp, tmp, mi)


#: The prefix of the header attributes brdfkit writes into an EXR (``brdfkit_spp``, ...: the fields of
#: :class:`RenderHeader`), read back by :func:`read_exr_attributes`.
EXR_ATTRIBUTE_PREFIX = "brdfkit_"


def write_exr_layers(path, layers: dict[str, np.ndarray], *, attributes: dict[str, object] | None = None) -> None:
    """Write several ``(H, W, 3)`` images into one float32 OpenEXR file, atomically: the first layer
    as ``R, G, B``, each other as ``<name>.R, <name>.G, <name>.B`` (e.g. ``variance``).  ``attributes``:
    header strings, stored as ``brdfkit_<name>`` (:func:`read_exr_attributes`)."""
    from .backend import mitsuba

    mi = mitsuba()
    names, parts = [], []
    for i, (layer, img) in enumerate(layers.items()):
        a = np.asarray(img, dtype=np.float32)
        if a.ndim != 3 or a.shape[2] != 3:
            raise ValueError(f"layer {quote(layer)}: expected an (H, W, 3) image, got shape {a.shape}")
        names += list("RGB") if i == 0 else [f"{layer}.{c}" for c in "RGB"]
        parts.append(a)
    data = np.ascontiguousarray(np.concatenate(parts, axis=2))
    bmp = mi.Bitmap(data, mi.Bitmap.PixelFormat.MultiChannel, names)
    for key, value in (attributes or {}).items():
        bmp.metadata()[EXR_ATTRIBUTE_PREFIX + key] = str(value)
    with atomic_write(path, ".exr") as tmp:
        _write_bitmap(bmp, tmp, mi)


def _write_bitmap(bmp, tmp: Path, mi) -> None:
    """Mitsuba's EXR writer, its failure (a full disk) as the OSError atomic_write reports."""
    try:
        bmp.write(str(tmp), mi.Bitmap.FileFormat.OpenEXR)
    except RuntimeError as err:
        raise OSError(str(err).splitlines()[0][:160] if str(err) else "the OpenEXR writer failed") from None


#: The first bytes of every OpenEXR file (its magic number, 20000630 as a little-endian int32).
EXR_MAGIC = b"\x76\x2f\x31\x01"
#: The first bytes of 8-bit image formats someone might pass as radiance.
_LDR_MAGIC = {b"\x89PNG": "a PNG image", b"\xff\xd8\xff": "a JPEG image"}


def read_exr_layers(path) -> dict[str, np.ndarray]:
    """An OpenEXR file's layers as float32 arrays: ``""`` the main image (``(H, W, C)``), and each
    named layer (``variance``) as ``(H, W, 3)``; a clear error if it is missing or not OpenEXR."""
    return _read_exr(path)[0]


def _read_exr(path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """(layers as :func:`read_exr_layers` gives them, the ``brdfkit_<name>`` header attributes), from one
    read of the file."""
    from .backend import mitsuba

    mi = mitsuba()
    path = Path(path)
    resolve_input(path, what="file (expected an OpenEXR image)")
    try:
        with open(path, "rb") as f:
            head = f.read(4)
    except OSError as err:
        raise UserError(f"{path}: cannot read the file ({err.strerror or err}); expected an OpenEXR image") from None
    if head != EXR_MAGIC:
        kind = next((what for magic, what in _LDR_MAGIC.items() if head.startswith(magic)), None)
        if kind:
            raise UserError(f"{path}: is {kind} (8-bit display values), not OpenEXR radiance; "
                            "radiance must be linear floating point (.exr)")
        raise UserError(f"{path}: not an OpenEXR file (it does not start with the OpenEXR magic number)")
    try:
        bmp = mi.Bitmap(str(path))
        md = bmp.metadata()
        attributes = {k[len(EXR_ATTRIBUTE_PREFIX):]: str(md[k]) for k in md.keys()
                      if k.startswith(EXR_ATTRIBUTE_PREFIX)}
        out = {}
        for name, part in bmp.split():
            part = part.convert(part.pixel_format(), mi.Struct.Type.Float32, False)
            arr = np.array(part, dtype=np.float32)
            out["" if name == "<root>" else name] = arr if arr.ndim == 3 else arr[..., None]
    except Exception as err:  # Mitsuba raises RuntimeError with its own text
        raise UserError(f"{path}: not a readable OpenEXR image ({str(err).splitlines()[0][:120]})") from None
    return out, attributes


def read_exr_attributes(path) -> dict[str, str]:
    """The ``brdfkit_<name>`` header attributes of an OpenEXR file brdfkit wrote, as ``{name: text}``
    (empty for any other file)."""
    try:
        return _read_exr(path)[1]
    except UserError:  # not readable: read_exr_layers names the problem
        return {}


# --- the one layout of a render ---------------------------------------------------------------------

#: The layer that holds a render's variance of the pixel mean, beside the mean (``R, G, B``).
VARIANCE_LAYER = "variance"


@dataclass(frozen=True)
class RenderHeader:
    """What identifies a render, stored in its EXR's header as ``brdfkit_<field>`` (None: not known,
    not written).  The one list of these names: writers and readers of renders go through it."""

    #: samples per pixel; the variance layer was estimated from them (a t-test's degrees of freedom)
    spp: int | None = None
    #: the sampler seed
    seed: int | None = None
    #: ``local`` or ``mitsuba`` (or what a user's renderer calls itself)
    renderer: str | None = None
    #: the Mitsuba variant that ran it (``llvm_ad_rgb``, ``llvm_ad_spectral``, ...)
    variant: str | None = None
    #: light transported per wavelength (True) or in RGB (False)
    spectral: bool | None = None
    #: Mitsuba's path length: -1 unbounded, 2 direct light only
    max_depth: int | None = None
    #: what each pixel estimates: ``box`` (its average) or ``centre`` (the ray through its centre)
    pixel_sampling: str | None = None
    #: the scene's name (a label: the content key, not the name, identifies a stored reference)
    scene: str | None = None
    #: a stored reference's content key (brdfkit.render.references.reference_key)
    key: str | None = None

    def attributes(self) -> dict[str, str]:
        """The header attributes (without the ``brdfkit_`` prefix) of the known fields."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if value is not None:
                out[f.name] = ("true" if value else "false") if isinstance(value, bool) else str(value)
        return out

    @classmethod
    def from_attributes(cls, attributes: dict[str, str]) -> "RenderHeader":
        """The header of a file's ``brdfkit_<name>`` attributes; a value that does not parse is not known."""
        values: dict[str, object] = {}
        for f in fields(cls):
            text = attributes.get(f.name)
            if text is None or not str(text).strip():
                continue
            text = str(text).strip()
            if f.name in ("spp", "seed", "max_depth"):
                with contextlib.suppress(ValueError):
                    values[f.name] = int(text)
            elif f.name == "spectral":
                if text.lower() in ("true", "false"):
                    values[f.name] = text.lower() == "true"
            else:
                values[f.name] = text
        return cls(**values)

    @classmethod
    def from_meta(cls, meta: dict) -> "RenderHeader":
        """The header of a render described by a metadata dictionary: a reference's sidecar (whose renderer
        is Mitsuba's ``path`` integrator), a regression check's :class:`~brdfkit.testing.Rendered` meta."""
        meta = meta if isinstance(meta, dict) else {}
        effects = meta.get("effects") if isinstance(meta.get("effects"), dict) else {}
        renderer = meta.get("renderer") or ("mitsuba" if meta.get("integrator") == "path" else None)
        spectral = effects.get("spectral", meta.get("spectral"))
        pixel_sampling = meta.get("pixel_sampling") or ("box" if renderer else None)
        text = {"spp": meta.get("spp"), "seed": meta.get("seed"), "renderer": renderer,
                "variant": meta.get("variant"), "spectral": None if spectral is None else bool(spectral),
                "max_depth": meta.get("max_depth"), "pixel_sampling": pixel_sampling, "scene": meta.get("scene"),
                "key": meta.get("key")}
        return cls.from_attributes(cls(**{k: v for k, v in text.items() if v is not None}).attributes())


@dataclass
class RenderFile:
    """A render read back (:func:`read_render`): the main image as stored (``(H, W, C)``, float32),
    its variance of the pixel mean (``(H, W, 3)``, or None) and its header."""

    image: np.ndarray
    variance: np.ndarray | None
    header: RenderHeader
    path: Path
    #: where the variance came from: the file's variance layer, or the old store layout's ``-var.exr``
    variance_from: str | None = None


def write_render(path, image: np.ndarray, variance: np.ndarray | None = None, *,
                 header: RenderHeader | None = None) -> None:
    """Write a render in the one layout (see the module docstring), atomically: the ``(H, W, 3)`` mean,
    its ``variance`` layer where the render has one, and ``header`` (what identifies the render)."""
    layers = {"radiance": image} if variance is None else {"radiance": image, VARIANCE_LAYER: variance}
    write_exr_layers(path, layers, attributes=(header or RenderHeader()).attributes())


def read_render(path) -> RenderFile:
    """A render written by :func:`write_render` (or any OpenEXR: no variance, an empty header), or a
    reference of the store's older two-file layout: then the variance and the header come from the
    ``-var.exr`` and the sidecar beside it, both checked against the digests the sidecar records."""
    path = Path(path)
    layers, attributes = _read_exr(path)
    variance = layers.get(VARIANCE_LAYER)
    if variance is not None:
        return RenderFile(layers[""], variance, RenderHeader.from_attributes(attributes), path,
                          f"{path} ({VARIANCE_LAYER} layer)")
    legacy = _two_file_parts(path)
    if legacy is None:
        return RenderFile(layers[""], None, RenderHeader.from_attributes(attributes), path)
    var_path, meta = legacy
    var = _read_exr(var_path)[0][""]
    return RenderFile(layers[""], var[..., :3], RenderHeader.from_meta(meta), path, str(var_path))


def _two_file_parts(image: Path) -> tuple[Path, dict] | None:
    """(the variance file, the sidecar's fields) where ``image`` is the mean of a reference stored in the
    older two-file layout (a sidecar ``<stem>.json`` beside it names it and a variance file), else None."""
    sidecar = image.with_suffix(".json")
    try:
        meta = json.loads(sidecar.read_text())
        files = meta["files"]
        if files["image"].get("name") != image.name or "variance" not in files:
            return None
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None  # no sidecar of this image beside it: an EXR like any other
    sidecar_file(sidecar, files, "image")
    return sidecar_file(sidecar, files, "variance"), meta


def sidecar_file(sidecar: Path, files: dict, part: str) -> Path:
    """The file a sidecar's ``files.<part>`` entry names, checked: a name in the sidecar's own folder, present,
    and with the SHA-256 the entry records; else one :class:`UserError` naming the sidecar and the entry."""
    entry = files.get(part) if isinstance(files.get(part), dict) else {}
    name = str(entry.get("name", ""))
    if not name or Path(name).name != name:  # a sidecar names files beside itself, nothing else
        raise UserError(f"{sidecar}: files.{part}.name: expected a file name in the same folder, got {quote(name)}")
    path = Path(sidecar).parent / name
    if not path.is_file():
        raise UserError(f"{sidecar}: files.{part}: {quote(path.name)} is missing")
    if file_sha256(path, cached=False) != entry.get("sha256"):
        raise UserError(f"{sidecar}: files.{part}: {path.name} does not match the recorded sha256 "
                        "(a half-replaced or edited reference)")
    return path


def read_exr(path) -> np.ndarray:
    """Read an OpenEXR file's main image as float32 ``(H, W, C)`` (see :func:`read_exr_layers`)."""
    return read_exr_layers(path)[""]


def write_png(path, image_u8: np.ndarray) -> None:
    """Write an 8-bit ``(H, W, 3|4)`` image as PNG."""
    import matplotlib.image

    with atomic_write(path, ".png") as tmp:
        matplotlib.image.imsave(tmp, np.asarray(image_u8, dtype=np.uint8), format="png")
