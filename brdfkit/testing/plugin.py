"""The pytest plugin (registered through the ``pytest11`` entry point, so installing brdfkit makes it
available): the ``render_regression`` fixture, the update flow and the results page.

Options (command line, or ``[pytest]`` ini keys):

``--brdfkit-regen``
    (Re)write the references that are missing, stale, or — for snapshots — differ; those checks
    still fail, so nobody regenerates by accident.
``--brdfkit-regen-all``
    Rewrite every reference the run touches, and check against the new ones.
``--brdfkit-references DIR`` / ini ``brdfkit_references``
    The regression store: scene references and snapshots (relative paths are from the rootdir).
    Default: ``$BRDFKIT_REFERENCES``, else the user cache (``~/.cache/brdfkit/references``).
    Never site-packages or brdfkit's shipped store, which is only read.
``--brdfkit-results DIR`` / ini ``brdfkit_results``
    Where failures leave their files and ``index.html`` (default ``<rootdir>/brdfkit-results``).
"""

from __future__ import annotations

import shlex
from pathlib import Path

import pytest

RESULTS_DEFAULT = "brdfkit-results"
_STATE = pytest.StashKey["_Session"]() if hasattr(pytest, "StashKey") else None


def pytest_addoption(parser):
    group = parser.getgroup("brdfkit", "brdfkit reference regression tests")
    group.addoption("--brdfkit-regen", action="store_true", default=False,
                    help="rewrite missing, stale or differing references; those checks still fail")
    group.addoption("--brdfkit-regen-all", action="store_true", default=False,
                    help="rewrite every reference the run touches and check against the new ones")
    group.addoption("--brdfkit-references", metavar="DIR", default=None,
                    help="the regression reference store (default: ini brdfkit_references, "
                         "$BRDFKIT_REFERENCES, else the user cache)")
    group.addoption("--brdfkit-results", metavar="DIR", default=None,
                    help=f"folder for the files and index.html of failed checks (default: <rootdir>/{RESULTS_DEFAULT})")
    parser.addini("brdfkit_references", "the regression reference store folder (relative to the rootdir)", default="")
    parser.addini("brdfkit_results", "folder for the files of failed reference checks", default="")


class _Session:
    """What the plugin keeps for one test run."""

    def __init__(self, config):
        from brdfkit.render.references import user_store

        self.config = config
        root = Path(str(config.rootpath))
        opt, ini = config.getoption("brdfkit_references"), config.getini("brdfkit_references")
        self.store_from_command_line = opt
        if opt:
            self.store = Path(config.invocation_params.dir) / opt
        elif ini:
            self.store = root / ini
        else:
            self.store = user_store()
        res = config.getoption("brdfkit_results") or config.getini("brdfkit_results")
        self.results = (Path(config.invocation_params.dir) / res if config.getoption("brdfkit_results")
                        else root / (res or RESULTS_DEFAULT))
        self.mode = ("regen-all" if config.getoption("brdfkit_regen_all")
                     else "regen" if config.getoption("brdfkit_regen") else "check")
        self.failures: list[str] = []
        self.notes: list[str] = []
        self.cleared = False
        self._store = None

    def regression_store(self):
        from .check import RegressionStore

        if self._store is None:
            self._store = RegressionStore(self.store, mode=self.mode)
        return self._store

    def command(self, node_id: str) -> str:
        parts = ["pytest", "--brdfkit-regen"]
        if self.store_from_command_line:
            parts += ["--brdfkit-references", str(self.store)]
        root = Path(str(self.config.rootpath))
        where = "" if Path(self.config.invocation_params.dir).resolve() == root.resolve() else f"(from {root}) "
        return where + " ".join(shlex.quote(p) for p in parts + [node_id])

    def results_folder(self) -> Path:
        from .results import clear

        if not self.cleared:  # the page shows this run's failures only
            clear(self.results)
            self.cleared = True
        return self.results


def _session(config) -> _Session:
    state = config.stash.get(_STATE, None)
    if state is None:
        state = _Session(config)
        config.stash[_STATE] = state
    return state


class RenderRegression:
    """The ``render_regression`` fixture: checks of one test against its references.

    - :meth:`check` — an image (array, EXR file, or anything with ``image``/``variance``) against a
      brdfkit scene's path-traced reference (``scene=``), an explicit reference (``reference=``),
      or, with neither, this test's snapshot;
    - :meth:`render` — a brdfkit scene rendered by ``"mitsuba"`` or ``"local"``, with its variance;
    - :meth:`check_render` — both: brdfkit's own render regression tests.

    Each returns the :class:`~brdfkit.testing.Verdict`; a failure raises (one line per failed
    criterion, the files under the results folder).
    """

    def __init__(self, request):
        self._request = request
        self._state = _session(request.config)
        self.node_id = request.node.nodeid

    @property
    def mode(self) -> str:
        return self._state.mode

    @property
    def store(self) -> Path:
        return self._state.store

    def _id(self, name):
        return self.node_id if name is None else f"{self.node_id}[{name}]"

    def render(self, scene, *, renderer: str = "mitsuba", spp: int | None = None, seed: int | None = None,
               max_depth: int = -1, shading: str = "phong", name: str | None = None, pixel_sampling: str = "box",
               effects=None):
        from .inputs import DEFAULT_TEST_SPP, render_scene, seed_for

        return render_scene(scene, renderer=renderer, spp=DEFAULT_TEST_SPP if spp is None else spp,
                            seed=seed_for(self._id(name)) if seed is None else seed, max_depth=max_depth,
                            shading=shading, pixel_sampling=pixel_sampling, effects=effects)

    def check_render(self, scene, *, renderer: str = "mitsuba", spp: int | None = None, max_depth: int | None = None,
                     seed: int | None = None, name: str | None = None, **rule):
        """Render ``scene`` with ``renderer`` and check it against the scene's reference at ``max_depth``
        (default: -1 for Mitsuba; 2, direct light, for the local renderer — brdfkit ships those references
        for the built-in scenes, so this works offline).  A local render checked against more than direct
        light fails where the scene has interreflection, and the failure says so."""
        from .check import ReferenceMismatch

        from .inputs import as_scene, local_check_effects

        depth = max_depth if max_depth is not None else (-1 if renderer == "mitsuba" else 2)
        local_fx = reference_fx = None
        if renderer == "local":
            local_fx, reference_fx = local_check_effects(scene)
            if depth != 2:
                reference_fx = None  # the scene's own truth: every effect (spectral where it gives spectra)
        drawn = scene
        if renderer == "local":
            # Where a scene's materials are stand-ins for truths the path tracer renders, the local half
            # draws the truths, as the report's correctness pair does: it checks the renderer, not the model.
            drawn = as_scene(scene)
            drawn = drawn.with_truths() if getattr(drawn, "has_truths", False) else drawn
        obtained = self.render(drawn, renderer=renderer, spp=spp, seed=seed,
                               max_depth=depth if renderer == "mitsuba" else -1, name=name,
                               pixel_sampling=rule.get("pixel_sampling", "box"), effects=local_fx)
        if renderer != "local" or depth == 2:
            return self.check(obtained, scene=scene, max_depth=depth, name=name, effects=reference_fx, **rule)
        try:
            return self._check(obtained, scene, max_depth=depth, name=name, **rule)
        except ReferenceMismatch as err:
            message = f"{err}\n  {local_transport_note(scene, depth)}"
        except ReferenceUnavailable as err:
            message = str(err)
        pytest.fail(message, pytrace=False)

    def check(self, image, scene=None, *, reference=None, variance=None, test_variance=None, name: str | None = None,
              max_depth: int = -1, spp: int | None = None, effects=None, **rule):
        """Check ``image`` against the reference of ``scene`` (its path-traced mean and variance at
        ``max_depth``, from the store), against ``reference`` (an array or EXR, with ``variance``), or
        with neither against this test's snapshot; ``rule`` as :func:`brdfkit.testing.match_reference`
        (``pixel_sampling="centre"`` checks against the scene's pixel-centre reference, for a rasterizer;
        ``edges="exclude"`` leaves out the pixels whose footprint covers more than one surface, from the
        scene's coverage; ``test_spp=`` the samples behind ``test_variance``, where the image does not
        carry them).  ``name`` tells several checks of one test apart."""
        from .check import ReferenceMismatch, ReferenceUnavailable

        try:
            return self._check(image, scene, reference=reference, variance=variance, test_variance=test_variance,
                               name=name, max_depth=max_depth, spp=spp, effects=effects, **rule)
        except (ReferenceMismatch, ReferenceUnavailable) as err:
            message = str(err)
        pytest.fail(message, pytrace=False)  # the lines say it all: no traceback into the plugin

    def _check(self, image, scene=None, *, reference=None, variance=None, test_variance=None, name=None,
               max_depth=-1, spp=None, effects=None, **rule):
        from .check import ReferenceUnavailable, check_images
        from .inputs import load_image

        state = self._state
        what = self._id(name)
        obtained = load_image(image, variance=test_variance, label="obtained")
        context: list[str] = []
        store = state.regression_store()
        if scene is not None and reference is not None:
            raise TypeError("check: give scene= or reference=, not both")
        if reference is not None:
            ref = load_image(reference, variance=variance, label="reference")
            kind = "explicit"
        elif scene is not None:
            resolved = store.scene_reference(scene, max_depth=max_depth, effects=effects, spp=spp, what=what,
                                             command=state.command(self.node_id),
                                             pixel_sampling=rule.get("pixel_sampling", "box"))
            ref, kind = resolved.reference, "scene"
            if rule.get("edges") == "exclude" and rule.get("edge_mask") is None:
                from brdfkit.render.pixels import scene_edge_pixels

                from .inputs import as_scene

                rule["edge_mask"] = scene_edge_pixels(as_scene(scene))
            context.append(f"reference: {resolved.where}")
            if resolved.status != "found":
                state.notes.append(resolved.note)
                if state.mode == "regen":
                    pytest.fail(f"{what}: {resolved.note}; not checked in this run (--brdfkit-regen always fails): "
                                "run the tests again", pytrace=False)
        else:
            kind = "snapshot"
            try:
                ref = store.read_snapshot(what, command=state.command(self.node_id))
            except Exception as err:  # a corrupt snapshot is unavailable, like a missing one
                if state.mode == "check":
                    raise ReferenceUnavailable(str(err)) from None
                ref = None
            if state.mode == "regen-all" or (ref is None and state.mode == "regen"):
                path = store.write_snapshot(what, obtained)
                state.notes.append(f"wrote the snapshot of {what}: {path}")
                if state.mode == "regen":
                    pytest.fail(f"{what}: wrote its snapshot {path}; not checked in this run "
                                "(--brdfkit-regen always fails): run the tests again", pytrace=False)
                ref = load_image(store.read_snapshot(what))
            elif ref is None:
                raise ReferenceUnavailable(f"{what}: no snapshot in {store.folder / 'snapshots'}; create it: "
                                           f"{state.command(self.node_id)}")
            context.append(f"reference: {ref.label}")
        try:
            return check_images(obtained, ref, name=what, results=state.results_folder(), context=context, **rule)
        except AssertionError as err:
            state.failures.append(what)
            if kind == "snapshot" and state.mode == "regen":
                path = store.write_snapshot(what, obtained)
                state.notes.append(f"rewrote the snapshot of {what}: {path}")
                raise type(err)(f"{err}\n  rewrote the snapshot {path} (--brdfkit-regen always fails): "
                                "run the tests again") from None
            if kind == "snapshot":
                raise type(err)(f"{err}\n  if the change is intended, regenerate: {state.command(self.node_id)}") from None
            if kind == "scene":
                raise type(err)(f"{err}\n  the reference is current (scene, BRDFs, conversion and Mitsuba "
                                "unchanged): the image, not the reference, differs") from None
            raise


def local_transport_note(scene, max_depth: int) -> str:
    """Why a local render differs from a reference of more than direct light: the local renderer lights
    each hit from the lights alone; names interreflection where the planner finds the scene has it."""
    from brdfkit.plan.structure import plan as structure

    from .inputs import as_scene

    p = structure(as_scene(scene))
    depth = "full light transport" if max_depth == -1 else f"max_depth {max_depth}"
    effect = ("this scene has interreflection (light bounced between its surfaces), which the reference at "
              f"{depth} includes" if p.interreflection else
              f"the planner finds no interreflection here ({p.reasons['interreflection']}), so look at the other "
              f"effects the reference at {depth} includes (spectral transport, occluded ambient light)")
    return (f"the local renderer is direct light only: {effect} and the local renderer leaves out; check it "
            "against the direct-light reference (max_depth=2, the default for renderer='local')")


@pytest.fixture
def render_regression(request) -> RenderRegression:
    """Reference regression checks for this test (see :class:`RenderRegression`)."""
    return RenderRegression(request)


def pytest_configure(config):
    config.addinivalue_line("markers", "brdfkit: a test that checks renders against brdfkit references")


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    state = config.stash.get(_STATE, None)
    if state is None or not (state.failures or state.notes):
        return
    tr = terminalreporter
    tr.section("brdfkit reference checks")
    for note in state.notes:
        tr.write_line(note)
    if state.failures:
        index = state.results / "index.html"
        tr.write_line(f"{len(state.failures)} check(s) failed; maps and summary: {index}")
