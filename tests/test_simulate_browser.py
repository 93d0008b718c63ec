"""`esm simulate` in a real browser: Debian's Chromium (installed by tools/setup), driven by
Playwright with the browser on disk (never `playwright install`). A sample, kept short: the
biped's first steps checked against the product, the broken controller's counterexample, the
token, a foreign trace, the --html page (with time and a valid end) and the walking figure. Skipped without Chromium."""
from __future__ import annotations

import os
import shutil
import tempfile

import pytest
from simulate_helpers import ROOT, serving

import esm
from esm.check.product import Product
from esm.check.trace import load_trace
from esm.cli import main

CHROMIUM = os.environ.get("ESM_CHROMIUM", "/usr/bin/chromium")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]

sync_api = pytest.importorskip("playwright.sync_api", reason="the playwright package is not installed")
pytestmark = pytest.mark.skipif(not os.access(CHROMIUM, os.X_OK),
                                reason=f"no Chromium at {CHROMIUM} (tools/setup installs Debian's)")


@pytest.fixture(scope="module")
def browser():
    profile = tempfile.mkdtemp(prefix="esm-chromium-")  # a fresh profile: no state between runs
    with sync_api.sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, headless=True, args=FLAGS,
            viewport={"width": 1400, "height": 900})
        try:
            yield context
        finally:
            context.close()
            shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture
def page(browser):
    page = browser.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    yield page
    page.close()
    assert errors == []  # no script error on any page


@pytest.fixture(scope="module")
def broken_trace(tmp_path_factory):
    path = tmp_path_factory.mktemp("trace") / "broken.json"
    main(["check", str(ROOT / "specs/biped-broken.esm"), "--trace-out", str(path), "-q"])
    return path


def wait_for_cursor(page, cursor: int) -> None:
    page.wait_for_function(f"document.body.dataset.cursor === '{cursor}'", timeout=10_000)


def highlighted(page) -> set[str]:
    return set(page.eval_on_selector_all("#diagram g.activity.current", "gs => gs.map(g => g.dataset.activity)"))


def variables(page) -> dict[str, tuple[str, bool]]:
    rows = page.eval_on_selector_all(
        "#variables tbody tr",
        "rows => rows.map(r => [r.dataset.name, r.querySelector('.value').textContent, r.classList.contains('changed')])")
    return {name: (value, changed) for name, value, changed in rows}


def exported_trace(page, folder, system):
    """Click Export trace; the file the browser saved, read back as a trace of `system`."""
    with page.expect_download() as download:
        page.click("#export")
    saved = folder / "exported.json"
    download.value.save_as(saved)
    return load_trace(str(saved), system)


def test_the_biped_first_steps_show_the_products_states(page):
    system = esm.load(ROOT / "specs/biped.esm").system()
    product = Product(system)
    with serving("specs/biped.esm") as served:
        page.goto(served.url)
        state, before = product.initial(), None
        for cursor in range(6):
            assert highlighted(page) == {f"{i}:{state[m.activity.slot]}" for i, m in enumerate(system.machines)}
            shown = variables(page)
            assert shown == {v.qualname: (v.show(state[v.slot]), before is not None and before[v.slot] != state[v.slot])
                             for v in system.variables}
            steps = product.steps(state)
            buttons = page.locator("#enabled button.step")
            assert buttons.count() == len(steps)
            step, after = steps[-1]  # the last button: not always the first choice
            buttons.nth(len(steps) - 1).click()
            wait_for_cursor(page, cursor + 1)
            last = set(page.eval_on_selector_all("#diagram g.action.last", "gs => gs.map(g => g.dataset.actions)"))
            index = {m.name: i for i, m in enumerate(system.machines)}
            assert all(any(f"{index[a.machine]}:{a.index}" in tags.split() for tags in last)
                       for a in step.actions)
            channels = page.eval_on_selector_all("#diagram g.channel.last", "gs => gs.map(g => g.dataset.channel)")
            assert channels == ([step.channel] if step.channel else [])
            before, state = state, after
        assert page.locator("#history li").count() == 7  # the initial state and six steps
        page.click("#history li >> nth=2")
        wait_for_cursor(page, 2)
        assert served.session.cursor == 2


def test_the_counterexample_is_violated_at_its_last_step(page, broken_trace):
    system = esm.load(ROOT / "specs/biped-broken.esm").system()
    trace = load_trace(str(broken_trace), system)
    with serving("specs/biped-broken.esm", trace=trace) as served:
        page.goto(served.url)
        assert page.locator("#history li").count() == 4
        for cursor in range(1, 4):
            assert page.get_attribute("#invariants li", "class") == "holds"
            page.click("#forward")
            wait_for_cursor(page, cursor)
        assert page.get_attribute("#invariants li", "class") == "fails"
        assert "property `never_both_in_transfer` is violated at step 3" in page.inner_text("#counterexample")
        assert "violation" in page.get_attribute("#history li >> nth=3", "class")
        page.click("#back")
        wait_for_cursor(page, 2)
        assert page.get_attribute("#invariants li", "class") == "holds"


def test_a_page_without_the_token_is_refused(page):
    with serving("specs/biped.esm") as served:
        response = page.goto(served.base + "/")
        assert response.status == 403 and "needs the token" in page.inner_text("body")
        response = page.goto(served.base + "/?token=not-the-token")
        assert response.status == 403


def test_a_trace_of_another_spec_is_explained_in_the_page(page, broken_trace):
    with serving("specs/biped.esm") as served:
        page.goto(served.url)
        page.set_input_files("#load", str(broken_trace))
        page.wait_for_selector("#message:not([hidden])")
        assert "trace is of system `Broken`, not `Biped`" in page.inner_text("#message")
        assert served.session.cursor == 0 and served.session.steps == []


def test_the_html_page_steps_through_the_embedded_product(page, tmp_path, broken_trace):
    out = tmp_path / "broken.html"
    assert main(["simulate", str(ROOT / "specs/biped-broken.esm"), "--trace", str(broken_trace),
                 "--html", str(out), "-q"]) == 0
    page.goto(out.as_uri())
    for cursor in range(1, 4):
        page.click("#forward")
        wait_for_cursor(page, cursor)
    assert "violated at step 3" in page.inner_text("#counterexample")
    page.click("#history li >> nth=0")
    wait_for_cursor(page, 0)
    page.click("#enabled button.step >> nth=0")
    wait_for_cursor(page, 1)
    assert highlighted(page) == {"0:0", "1:0", "2:1"}  # S_E, S_D, L2
    page.click("#enabled button.step >> nth=0")
    wait_for_cursor(page, 2)
    # The page's own export (built in JavaScript from the embedded product) replays as a trace.
    system = esm.load(ROOT / "specs/biped-broken.esm").system()
    exported = exported_trace(page, tmp_path, system)
    assert exported.states == load_trace(str(broken_trace), system).states[:3]


def test_the_html_page_shows_the_time_and_a_valid_end(page, tmp_path):
    """A timed spec: `tick` is a button and the status line has the time; a state satisfying an
    `end` declaration is a valid end, not a deadlock (both from the embedded product)."""
    out = tmp_path / "timed.html"
    assert main(["simulate", str(ROOT / "specs/biped-timed.esm"), "--html", str(out), "-q"]) == 0
    page.goto(out.as_uri())
    assert "time: 0 ticks = 0 s" in page.inner_text("#status")
    page.click("#enabled button.step:has-text('tick')")
    wait_for_cursor(page, 1)
    assert "time: 1 tick = 10 ms" in page.inner_text("#status")
    spec = tmp_path / "stop.esm"
    spec.write_text("esm A { activity x : {S, T} = S\n events go\n actions { S -> T : go } }\nend x = T\n")
    assert main(["simulate", str(spec), "--html", str(out), "-q"]) == 0
    page.goto(out.as_uri())
    page.click("#enabled button.step >> nth=0")
    wait_for_cursor(page, 1)
    assert "valid end" in page.inner_text("#status") and "deadlock" not in page.inner_text("#status")
    assert "valid end: no step is enabled" in page.inner_text("#enabled")


def made_up_poses(step_times: list[float], frames: int = 21) -> dict:
    """Poses in the form esm.simulate.figure.walk_poses gives (a body sliding forward on two
    legs), without the inverse kinematics, whose cost is not what this test is about."""
    times = [k / 20 for k in range(frames)]
    body = [[[t, 0.8], [t + 0.1, 0.8], [t + 0.1, 1.0], [t, 1.0]] for t in times]
    legs = [[[[t + 0.05, 0.8], [t + 0.05 + side, 0.4], [t + side, 0.0]] for t in times] for side in (0.1, -0.1)]
    return {"times": times, "step_times": step_times, "body": body, "legs": legs, "far": [False, True],
            "airborne": [[False] * frames, [False] * frames], "violated": [False] * frames,
            "captions": [""] * frames, "extent": [-0.2, -0.1, 1.2, 1.1], "ground_step": 0.25,
            "warnings": []}


def test_the_figure_walks_to_the_instant_of_the_step(page):
    """The page plays the poses the server sends up to the current step's instant, and back."""
    poses = made_up_poses([0.0, 0.25, 0.6])
    with serving("specs/biped.esm", walk=lambda history: poses) as served:
        page.goto(served.url)
        for cursor in range(1, 4):
            page.click("#enabled button.step >> nth=0")
            wait_for_cursor(page, cursor)
        figure_time = "Number(document.getElementById('figure').dataset.time)"
        page.wait_for_function(f"{figure_time} >= 0.6 - 1e-3", timeout=10_000)
        assert page.is_visible("#figure")
        assert float(page.get_attribute("#figure", "data-time")) == pytest.approx(0.6, abs=1e-3)
        page.click("#history li >> nth=2")  # back to step 2: the figure at its instant
        wait_for_cursor(page, 2)
        page.wait_for_function(f"Math.abs({figure_time} - 0.25) < 1e-3", timeout=10_000)
        assert page.get_attribute("#figure", "data-frame") == "5"


def test_the_token_leaves_the_address_bar_and_the_cookie_carries_on(page, tmp_path):
    """The printed URL's token opens the page and is taken out of the address; a reload, the
    steps and Export trace (a download of the streamed file) go by the page's cookie."""
    with serving("specs/biped.esm") as served:
        page.goto(served.url)
        assert page.url == served.base + "/"
        page.reload()
        page.click("#enabled button.step >> nth=0")
        wait_for_cursor(page, 1)
        assert exported_trace(page, tmp_path, served.session.system).states == served.session.states[:2]


def test_a_spec_path_made_to_break_the_page_is_only_a_name(page, tmp_path):
    """`<!--<script` in the spec's path (in the page's embedded data) neither ends nor bends the
    script element: the page works, on the server and saved by --html."""
    folder = tmp_path / "x<!--<script>alert(1)</script>"  # two folders: `x<!--<script>alert(1)<`, `script>`
    folder.mkdir(parents=True)
    spec = folder / "biped.esm"
    spec.write_text((ROOT / "specs/biped.esm").read_text())
    with serving(str(spec)) as served:
        page.goto(served.url)
        assert str(spec) in page.inner_text("#title")
        page.click("#enabled button.step >> nth=0")
        wait_for_cursor(page, 1)
    out = tmp_path / "saved.html"
    assert main(["simulate", str(spec), "--html", str(out), "-q"]) == 0
    page.goto(out.as_uri())
    page.click("#enabled button.step >> nth=0")
    wait_for_cursor(page, 1)


def test_a_bounded_lasso_and_a_witness_are_named_on_both_pages(page, tmp_path):
    """The status line said "counterexample: bounded:" with nothing after it, and called a
    witness a counterexample; on the server's page and on the --html page alike."""
    spec = tmp_path / "lazy.esm"
    spec.write_text("timeunit 1 s\nesm A {\n  activity a : {X, Y, Q} = X\n  events go, back, done\n"
                    "  actions {\n    X -> Y : go within [1, 2]\n    Y -> X : back within [1, 2]\n"
                    "    X -> Q : done within [5, inf]\n  }\n}\nend a = Q\n"
                    "property p : eventually within 1000000000000000000000 A@Q\n"
                    "property w : reachable A@Y\n")
    out = tmp_path / "lazy.json"
    main(["check", str(spec), "--trace-out", str(out), "-q"])
    system = esm.load(spec).system()
    with serving(str(spec), trace=load_trace(str(out), system)) as served:
        page.goto(served.url)
        said = page.inner_text("#counterexample")
        assert said.startswith("counterexample: property `p` fails on this lasso: time passes forever "
                               "without the response within 1,000,000,000,000,000,000,000 ticks")
        assert "cycle back to step 0" in said
    witness = tmp_path / "witness.esm"
    witness.write_text(spec.read_text().replace("property p :", "// "))
    main(["check", str(witness), "--trace-out", str(out), "-q"])
    html = tmp_path / "witness.html"
    assert main(["simulate", str(witness), "--trace", str(out), "--html", str(html), "-q"]) == 0
    page.goto(html.as_uri())
    assert page.inner_text("#counterexample") == "witness of `w`: step 2 reaches a state satisfying it"
    assert page.get_attribute("#counterexample", "class") == "good"
    assert "witness" in page.get_attribute("#history li >> nth=2", "class")
