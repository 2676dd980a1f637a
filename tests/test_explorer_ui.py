"""Browser tests of the design explorer (`poppet explore`): each test starts the server on a
free port with the suite's small model (the `wb` fixture), and a real headless Chromium
(Debian's `chromium`, driven by Playwright) moves its widgets. Each step leaves a screenshot in
the test's tmp_path; any error on the browser's console fails the test.

Needs Chromium: `.ci/install-browser.sh` installs it (the tests fail, they do not skip, when
it is missing). Run them alone with `pytest -m ui`."""

from __future__ import annotations

import json
import shutil
import statistics
import time

import pytest

from rom import Design

pytestmark = pytest.mark.ui

INSTALL = ("run .ci/install-browser.sh (as root: it installs Debian's chromium and "
           "chromium-driver)")
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SHADOW_TEXT = "e => (e.shadowRoot || e).textContent"
PREDICTIONS_JS = """e => Object.fromEntries([...(e.shadowRoot || e).querySelectorAll(
  'tr[data-key]')].map(r => [r.dataset.key, (r.querySelector('td.value').textContent + ' ' +
  r.querySelector('td.spread').textContent).trim()]))"""
# In the page: the time from a key press to the moment the predicted numbers change.
WATCH_JS = """e => {
  const root = e.shadowRoot || e;
  const values = () => [...root.querySelectorAll('td.value')].map(c => c.textContent).join('|');
  window.__changes = []; window.__unchanged = 0;
  let t0 = null, before = values();
  document.addEventListener('keydown', () => { t0 = performance.now(); before = values(); },
                            true);
  new MutationObserver(() => {
    if (t0 === null) return;
    const now = values();
    if (now !== before) { window.__changes.push(performance.now() - t0); t0 = null; }
  }).observe(root, {subtree: true, childList: true, characterData: true});
}"""


def chromium() -> str:
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    pytest.fail(f"no Chromium on PATH: the UI tests drive a real headless browser; {INSTALL}",
                pytrace=False)


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    exe = chromium()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.fail("playwright is missing: pip install -e '.[dev]'", pytrace=False)
    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")), executable_path=exe,
            headless=True, args=FLAGS, viewport={"width": 1560, "height": 1300},
            accept_downloads=True)
        ctx.set_default_timeout(30_000)
        yield ctx
        ctx.close()


class Console:
    """Every error the page logs or throws."""

    def __init__(self, page):
        self.errors: list[str] = []
        page.on("console", lambda m: self.errors.append(f"console.{m.type}: {m.text}")
                if m.type == "error" else None)
        page.on("pageerror", lambda e: self.errors.append(f"uncaught: {e}"))

    def check(self):
        assert not self.errors, "errors on the browser console:\n" + "\n".join(self.errors)


def wait_until(page, condition, timeout: float = 20.0, what: str = "condition"):
    """Poll `condition` (Playwright delivers the page's events while it waits)."""
    t0 = time.monotonic()
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        page.wait_for_timeout(50)


class UI:
    """The explorer page in the browser, and the server-side view-model of that tab."""

    def __init__(self, page, server, wb, folder, console):
        self.page, self.server, self.wb, self.folder = page, server, wb, folder
        self.console = console
        self.n = 0

    def open(self):
        self.page.goto(self.server.url)
        self.page.locator(".predictions tr[data-key=margin] td.value").wait_for()
        self.wait(lambda: "x:" in self.text(".map-note"), 60, "the stability map")
        self.shot("loaded")

    def wait(self, condition, timeout: float = 20.0, what: str = "condition"):
        return wait_until(self.page, condition, timeout, what)

    def shot(self, name: str):
        self.n += 1
        self.page.screenshot(path=self.folder / f"{self.n:02d}-{name}.png", full_page=True)

    def text(self, selector: str) -> str:
        return self.page.locator(selector).first.evaluate(SHADOW_TEXT)

    def predictions(self) -> dict[str, str]:
        return self.page.locator(".predictions").first.evaluate(PREDICTIONS_JS)

    @property
    def vm(self):
        return self.server.explorers[-1]  # this tab's view-model (the newest session)

    def expected(self, design: Design) -> dict[str, str]:
        """What the view-model computes for `design`, as the page should show it."""
        from studies.explorer.explorer import Explorer

        pred = Explorer(self.wb, design).predictions()
        return {k: pred.text(k) for k in pred.rows.index}

    def wait_predictions_of(self, design: Design, timeout: float = 20.0) -> dict[str, str]:
        want = self.expected(design)
        self.wait(lambda: self.predictions() == want, timeout,
                   f"the page to show the predictions of {design!r}: want {want}")
        return want

    def axis_labels(self) -> list[str]:
        """The axis titles of every figure as BokehJS has them in the page."""
        return self.page.evaluate("() => [...Bokeh.documents[0].all_models]"
                                  ".filter(m => m.axis_label !== undefined)"
                                  ".map(m => m.axis_label)")

    def legend_labels(self) -> list[str]:
        """The legend entries of every figure as BokehJS has them in the page."""
        return self.page.evaluate("() => [...Bokeh.documents[0].all_models]"
                                  ".filter(m => m.type === 'Legend')"
                                  ".flatMap(m => m.items.map(i => i.label.value))")

    def figures(self) -> int:
        return self.page.evaluate("() => [...Bokeh.documents[0].all_models]"
                                  ".filter(m => m.type === 'Figure').length")

    def open_tab(self, title: str) -> None:
        """Show a figure's tab, and wait for its figure (built on first showing)."""
        n = self.figures()
        self.page.locator(".figures .bk-tab", has_text=title).first.click()
        self.wait(lambda: self.figures() > n, 10, f"the figure of tab {title!r}")

    def handle(self, name: str):
        return self.page.locator(f".param-{name} .noUi-handle").first

    def box(self, name: str):
        return self.page.locator(f".param-{name} input").first

    def type_value(self, name: str, value) -> None:
        box = self.box(name)
        box.fill(str(value))
        box.press("Enter")

    def message(self) -> str:
        loc = self.page.locator(".message")
        return loc.first.evaluate(SHADOW_TEXT) if loc.first.is_visible() else ""


@pytest.fixture
def server(wb):
    from studies.explorer.server import ExplorerServer

    s = ExplorerServer(model=wb, port=0).start()
    yield s
    s.stop()


@pytest.fixture
def ui(browser, server, wb, tmp_path):
    page = browser.new_page()
    console = Console(page)
    app = UI(page, server, wb, tmp_path, console)
    app.open()
    yield app
    page.close()
    console.check()


def test_console_errors_are_caught(browser):
    """The console watch itself: an error logged by a page is seen (so a clean run means a
    clean console)."""
    page = browser.new_page()
    console = Console(page)
    page.goto("about:blank")
    page.evaluate("() => console.error('explorer self-test')")
    page.evaluate("() => setTimeout(() => { throw new Error('uncaught self-test'); }, 0)")
    wait_until(page, lambda: len(console.errors) == 2, 5, "both errors")
    page.close()
    assert "explorer self-test" in console.errors[0]
    assert "uncaught self-test" in console.errors[1]


def test_slider_moves_predictions_to_the_view_models_values(ui, tmp_path):
    assert ui.predictions() == ui.expected(Design())
    ui.handle("orifice_diameter_mm").focus()
    for _ in range(5):
        ui.page.keyboard.press("ArrowRight")
    ui.wait(lambda: abs(ui.vm.design.orifice_diameter_mm - 1.85) < 1e-9, 20,
               "the server to get orifice_diameter_mm = 1.85")
    shown = ui.wait_predictions_of(ui.vm.design)
    assert shown != ui.expected(Design())
    assert float(ui.box("orifice_diameter_mm").input_value()) == pytest.approx(1.85)
    ui.shot("orifice-1.85")

    # the response time of 20 changes, measured in the page: key press -> new numbers; on a
    # map axis (the map stays, its marker moves), then on another parameter (each change
    # also rebuilds the map in the background). A series over budget is measured once more
    # (the machine is shared: one stall from another process is not the explorer's).
    ui.page.locator(".predictions").first.evaluate(WATCH_JS)
    attempts = {}
    for name in ("orifice_diameter_mm", "spool_mass_g"):
        for _ in range(2):
            ms = slider_response_ms(ui, name, 20)
            attempts.setdefault(name, []).append(ms)
            if statistics.median(ms) <= 300 and max(ms) <= 1000:
                break
    ui.shot("after-the-changes")
    ui.wait_predictions_of(ui.vm.design)
    summary = {k: {"median_s": statistics.median(v[-1]) / 1e3, "worst_s": max(v[-1]) / 1e3,
                   "n": len(v[-1]), "attempts": len(v)} for k, v in attempts.items()}
    (tmp_path / "response.json").write_text(json.dumps({"summary": summary, "ms": attempts},
                                                       indent=1))
    print("slider response (browser side):", json.dumps(summary))
    for name, s in summary.items():
        assert s["median_s"] <= 0.3, f"{name}: median response {s['median_s']:.3f} s > 0.3 s"
        assert s["worst_s"] <= 1.0, f"{name}: worst response {s['worst_s']:.3f} s > 1 s"


def slider_response_ms(ui, name: str, n: int) -> list[float]:
    """n one-step changes of a slider from the keyboard, each timed in the page from the key
    press to the new predicted numbers [ms], once the map has settled."""
    ui.wait(lambda: "x:" in (t := ui.text(".map-note")) and "follows" not in t, 60,
            "the map to settle")
    ui.page.evaluate("() => { window.__changes = []; }")
    ui.handle(name).focus()
    for i in range(n):
        ui.page.keyboard.press("ArrowRight" if i % 2 == 0 else "ArrowUp")
        ui.page.wait_for_function(f"() => window.__changes.length >= {i + 1}",
                                  timeout=10_000)
        ui.page.wait_for_timeout(50)
    return ui.page.evaluate("() => window.__changes")


def test_switching_the_map_axes(ui):
    assert "spring_rate_n_per_mm" in ui.axis_labels()
    ui.page.locator(".map-y select").first.select_option("spool_mass_g")
    ui.wait(lambda: "y: spool_mass_g" in ui.text(".map-note"), 30, "the new map")
    assert (ui.vm.x, ui.vm.y) == ("orifice_diameter_mm", "spool_mass_g")
    labels = ui.axis_labels()
    assert "spool_mass_g" in labels and "spring_rate_n_per_mm" not in labels
    ui.shot("map-orifice-x-mass")
    ui.page.locator(".map-x select").first.select_option("spool_mass_g")  # y's: they swap
    ui.wait(lambda: "x: spool_mass_g, y: orifice_diameter_mm" in ui.text(".map-note"), 30,
            "the swapped map")
    assert (ui.vm.x, ui.vm.y) == ("spool_mass_g", "orifice_diameter_mm")
    assert ui.page.locator(".map-y select").first.input_value() == "orifice_diameter_mm"
    ui.shot("map-swapped")
    ui.page.locator(".map-x select").first.select_option("flow_lpm")
    ui.wait(lambda: "x: flow_lpm" in ui.text(".map-note"), 30, "the flow map")
    labels = ui.axis_labels()
    assert {"flow_lpm", "orifice_diameter_mm"} <= set(labels) and "spool_mass_g" not in labels
    assert ui.message() == ""
    ui.shot("map-flow-x-orifice")
    ui.page.locator(".map-source select").first.select_option(label="surrogate mean")
    ui.wait(lambda: "surrogate mean, 25 x 25" in ui.text(".map-note"), 30, "the learned map")
    assert ui.vm.map_source == "surrogate"
    ui.shot("map-surrogate")


def test_verify_runs_in_the_background_and_shows_the_verdict(ui):
    from studies.explorer.explorer import Explorer

    first = ui.vm.design
    ui.page.locator(".verify button").first.click()
    ui.wait(lambda: "verifying" in ui.text(".verify"), 10, "the button to say verifying")
    ui.handle("orifice_diameter_mm").focus()  # the page answers while the physics runs
    ui.page.keyboard.press("ArrowRight")
    ui.wait_predictions_of(first.replace(orifice_diameter_mm=1.81), 10)
    ui.shot("verifying")
    ui.wait(lambda: "verdict:" in ui.text(".verification"), 120, "the verdict")
    want = Explorer(ui.wb).verify(first)
    text = ui.text(".verification")
    assert f"verdict: {want.verdict}" in text
    assert "for an earlier design" in text  # it belongs to the design before the key press
    for failure in want.failures:
        assert failure in text
    ui.shot("verdict-stale")
    ui.page.locator(".verify button").first.click()
    ui.wait(lambda: "verdict:" in ui.text(".verification")
               and "earlier design" not in ui.text(".verification"), 120, "the new verdict")
    v = ui.vm.verification()
    assert v is not None and v.design == ui.vm.design
    sim = v.point.set_index("quantity")["simulated"]
    for value in sim:
        assert value in ui.text(".verification")
    ui.shot("verdict")


def test_saving_two_designs_shows_the_comparison(ui, tmp_path):
    from studies.explorer.explorer import Explorer

    ui.page.locator(".save-A button").first.click()
    ui.wait(lambda: "A" in ui.vm.saved, 10, "slot A")
    ui.page.get_by_role("button", name="paper 2.5 mm").click()  # a one-click start
    ui.wait_predictions_of(Design(orifice_diameter_mm=2.5))
    assert float(ui.box("orifice_diameter_mm").input_value()) == 2.5
    ui.page.locator(".save-B button").first.click()
    ui.wait(lambda: "orifice_diameter_mm=2.5" in ui.text(".comparison"), 10, "column B")
    ex = Explorer(ui.wb)
    ex.save("A")
    ex.set_value("orifice_diameter_mm", 2.5)
    ex.save("B")
    want = ex.comparison()
    text = ui.text(".comparison")
    for slot in ("A", "B"):
        for cell in want[slot]:
            assert cell in text, f"{slot}: {cell!r} not in the comparison"
    assert want.loc["design", "A"] == "nominal"
    # the spectra of both overlaid on the current one, and their p-Q curves (each figure is
    # built when its tab first opens)
    ui.open_tab("spectrum")
    ui.open_tab("p-Q characteristic")
    ui.wait(lambda: {"saved A", "saved B", "saved A at 40 degC", "saved B at 40 degC"}
            <= set(ui.legend_labels()), 10, "the saved designs on the figures")
    ui.shot("compare-A-B")
    with ui.page.expect_download() as dl:
        ui.page.locator(".download button").first.click()
    path = tmp_path / "downloaded.toml"
    dl.value.save_as(path)
    assert Design.from_toml(path) == Design(orifice_diameter_mm=2.5)


def test_design_file_upload_and_bad_input_get_messages(ui, tmp_path):
    good = Design(orifice_diameter_mm=2.2, spool_mass_g=9.0).to_toml(tmp_path / "good.toml")
    ui.page.locator(".upload input[type=file]").first.set_input_files(str(good))
    ui.wait(lambda: ui.vm.design == Design.from_toml(good), 20, "the uploaded design")
    ui.wait_predictions_of(Design.from_toml(good))
    assert float(ui.box("spool_mass_g").input_value()) == pytest.approx(9.0)
    assert float(ui.box("orifice_diameter_mm").input_value()) == pytest.approx(2.2)
    ui.shot("uploaded")

    broken = tmp_path / "broken.toml"
    broken.write_text("[design\norifice_diameter_mm = 2.0\n")
    ui.page.locator(".upload input[type=file]").first.set_input_files(str(broken))
    ui.wait(lambda: "not valid TOML" in ui.message(), 20, "the broken-file message")
    assert "broken.toml" in ui.message() and "Traceback" not in ui.page.content()
    assert ui.vm.design == Design.from_toml(good)  # unchanged
    ui.shot("broken-file")

    ui.type_value("orifice_diameter_mm", -1)
    ui.wait(lambda: "outside the valid range" in ui.message(), 20, "the range message")
    assert ui.vm.design.orifice_diameter_mm == 2.2
    ui.wait(lambda: ui.box("orifice_diameter_mm").input_value() == "2.2", 10, "the box reverted")
    ui.shot("out-of-range")

    ui.type_value("orifice_diameter_mm", 3.5)  # valid, but beyond the trained [1, 3]
    ui.wait(lambda: "extrapolation" in ui.text(".predictions"), 20, "the flag")
    assert "orifice_diameter_mm = 3.5 outside the trained" in ui.text(".predictions")
    assert ui.page.get_by_text("orifice_diameter_mm (extrapolated)").first.is_visible()
    assert float(ui.box("orifice_diameter_mm").input_value()) == 3.5
    assert ui.message() == ""
    ui.shot("extrapolated")

    ui.page.locator(".model input").first.fill("no-such-model")
    ui.page.locator(".model input").first.press("Enter")
    ui.page.get_by_role("button", name="load model").click()
    ui.wait(lambda: "cannot be loaded" in ui.message(), 20, "the model message")
    assert "no-such-model" in ui.message()
    assert ui.vm.wb is ui.wb  # the loaded model stays
    ui.shot("missing-model")


def test_the_dsrv_explorer_in_the_browser(browser, tmp_path, monkeypatch):
    """`poppet explore --valve dsrv` (no dsrv model here): the exact figures, its map, a
    slider that moves them, and its own physics check, with a clean console."""
    from studies.explorer.explorer import Explorer
    from studies.explorer.server import ExplorerServer

    monkeypatch.setenv("ARTIFACTS_DIR", str(tmp_path / "art"))
    server = ExplorerServer(model="dsrv", port=0, valve="dsrv").start()
    page = browser.new_page()
    console = Console(page)
    try:
        ui = UI(page, server, None, tmp_path, console)
        page.goto(server.url)
        page.locator(".predictions tr[data-key=margin_rom] td.value").wait_for()
        ui.wait(lambda: "x:" in ui.text(".map-note"), 60, "the stability map")
        assert page.title() == "Dsrv design explorer"
        first = ui.vm.design
        want = Explorer(None, first).predictions()
        assert ui.predictions()["hopf"].startswith(want.text("hopf").split()[0])
        ui.type_value("damping_n_s_per_m", 150)
        moved = Explorer(None, first.replace(damping_n_s_per_m=150.0)).predictions()
        ui.wait(lambda: ui.predictions().get("margin_rom") == moved.text("margin_rom"), 20,
                "the margin of the new damping")
        page.locator(".verify button").first.click()
        ui.wait(lambda: "verdict:" in ui.text(".verification"), 60, "the verdict")
        v = ui.vm.verification()
        assert f"verdict: {v.verdict}" in ui.text(".verification")
        ui.shot("dsrv")
    finally:
        page.close()
        server.stop()
    console.check()
