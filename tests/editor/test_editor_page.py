"""The editor's page in real Chromium (WebGL2 by SwiftShader): drag, undo, save, local only."""

import json
import os
import pathlib
import shutil

import numpy as np
import pytest

SCREENSHOT = os.environ.get("TRINODES_EDITOR_SCREENSHOT")   # also save the screenshot there


@pytest.fixture(scope="module")
def page(browser, served):
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.requests = []
    page.on("request", lambda r: page.requests.append(r.url))
    page.on("websocket", lambda ws: page.requests.append(ws.url))
    page.errors = []
    page.on("pageerror", lambda e: page.errors.append(str(e)))
    page.goto(served.url)
    page.wait_for_function("window.trinodes && window.trinodes.firstImage() !== null",
                           timeout=30_000)
    page.evaluate("window.trinodes.idle()")
    yield page
    page.close()


def pixels(page, mode=None):
    p = page.evaluate("(m) => window.trinodes.previewPixels(m)", mode)
    return np.array(p["data"], np.uint8).reshape(p["height"], p["width"], 4)


def on_display(session, rgb, transform=None):
    """``rgb`` (working space) through ``transform`` and the page's display/view: 8-bit, on the
    CPU (OCIO), from half floats as the page gets them."""
    import PyOpenColorIO as ocio

    color = session.color
    view = ocio.DisplayViewTransform(src=color.working_space, display=session.display,
                                     view=session.view)
    group = ocio.GroupTransform(([transform] if transform is not None else []) + [view])
    proc = color.config.getProcessor(group).getDefaultCPUProcessor()
    half = np.ascontiguousarray(np.asarray(rgb, np.float16).astype(np.float32))
    out = color.apply(proc, half)
    return np.round(np.clip(out, 0.0, 1.0) * 255.0).astype(np.int16)


def drag(page, triangle, path):
    h = page.evaluate("window.trinodes.handles()")[triangle]
    page.mouse.move(h["x"], h["y"])
    page.mouse.down()
    for dx, dy in path:
        page.mouse.move(h["x"] + dx, h["y"] + dy)
    page.mouse.up()
    page.evaluate("window.trinodes.idle()")


def test_first_image_is_the_exact_render_through_the_display(page, served):
    session = served.session
    shown = pixels(page)
    h, w = session.proxy.pixels.shape[:2]
    assert shown.shape == (h, w, 4) and (shown[..., 3] == 255).all()
    expected = on_display(session, session.exact_render(session.state))
    assert np.abs(shown[..., :3] - expected).max() <= 1
    state = page.evaluate("window.trinodes.state()")
    assert (state["display"], state["view"]) == (session.display, session.view)
    assert state["edits"] == [] and state["gamut"] == {"method": "preserve_hue"}
    for testid in ("preview", "cloud", "save", "undo", "redo", "before-after"):
        assert page.get_by_test_id(testid).count() == 1


def test_drag_undo_redo_save(page, served, tmp_path):
    from trinodes.cli import main
    from trinodes.editor.session import EditState

    session = served.session
    original, state0 = pixels(page), page.evaluate("window.trinodes.state()")
    share = session.structure.meta["fit"]["share"]
    t = int(np.argmax(share))
    drag(page, t, [(4 * i, -3 * i) for i in range(1, 16)] + [(60, -20)])
    state1 = page.evaluate("window.trinodes.state()")
    assert state1["edits"] and state1["edits"][0]["triangle"] == t
    assert state1["structure"]["vertices"][t] != state0["structure"]["vertices"][t]
    edited = pixels(page)
    assert np.abs(edited.astype(int) - original).max() > 10

    # the preview LUT path matches OCIO's CPU processor of the same baked transform
    state = EditState(state1["edits"], state1["filter"], state1["gamut"])
    transform, _ = session.preview_transform(state)
    lut = pixels(page, "lut")[..., :3].astype(np.int16)
    diff = np.abs(lut - on_display(session, session.proxy_rgb(), transform))
    assert diff.max() <= 1, diff.max()

    # save, then `trinodes render` of the saved file matches the page
    page.get_by_test_id("save").click()
    page.wait_for_function("document.getElementById('status').textContent.startsWith('wrote')")
    saved = json.loads(pathlib.Path(session.output).read_text())
    assert saved["nodes"]["edit"]["params"]["edits"] == state1["edits"]
    assert main(["render", session.output, "--quiet"]) == 0
    from trinodes.color.io import read_image

    out = os.path.join(os.path.dirname(session.output), saved["nodes"]["out"]["params"]["path"])
    rendered = read_image(out, session.color, colorspace=session.color.working_space)
    diff = np.abs(edited[..., :3].astype(np.int16) - on_display(session, rendered.rgb))
    assert np.percentile(diff, 99) <= 2, np.percentile(diff, 99)

    page.get_by_test_id("undo").click()
    page.evaluate("window.trinodes.idle()")
    assert page.evaluate("window.trinodes.state()")["edits"] == []
    assert np.array_equal(pixels(page), original)
    page.keyboard.press("Shift+Control+z")
    page.evaluate("window.trinodes.idle()")
    assert page.evaluate("window.trinodes.state()")["edits"] == state1["edits"]
    assert np.array_equal(pixels(page), edited)
    page.keyboard.press("Control+z")
    page.evaluate("window.trinodes.idle()")
    assert np.array_equal(pixels(page), original)


def test_before_after_and_wipe_leave_previewPixels(page):
    drag(page, 0, [(10, 10), (30, 25)])
    edited = pixels(page)
    page.keyboard.press("b")
    assert page.get_by_test_id("before-after").inner_text() == "Before"
    assert np.array_equal(pixels(page), edited)
    page.keyboard.press("b")
    page.locator("#wipe").fill("0.5")
    assert np.array_equal(pixels(page), edited)
    page.locator("#wipe").fill("0")


def test_typed_and_dragged_numbers_and_the_view(page, served):
    session = served.session
    page.get_by_test_id("rotate-1").fill("25")
    page.get_by_test_id("rotate-1").press("Enter")
    page.evaluate("window.trinodes.idle()")
    edits = page.evaluate("window.trinodes.state()")["edits"]
    assert {"triangle": 1, "rotate_deg": 25} in edits
    grip = page.get_by_test_id("radius-1").locator("xpath=preceding-sibling::span").bounding_box()
    page.mouse.move(grip["x"] + 3, grip["y"] + 5)
    page.mouse.down()
    page.mouse.move(grip["x"] + 43, grip["y"] + 5, steps=4)
    page.mouse.up()
    page.evaluate("window.trinodes.idle()")
    entry = [e for e in page.evaluate("window.trinodes.state()")["edits"] if e["triangle"] == 1]
    assert abs(entry[0]["scale_radius"] - 1.2) < 1e-6
    # another view: the page shows the same exact render through it
    view = next(v for v in session.color.config.getViews(session.display) if v != session.view)
    old = session.view
    try:
        page.locator("#view").select_option(view)
        page.wait_for_function("(v) => window.trinodes.state().view === v", arg=view)
        page.evaluate("window.trinodes.idle()")
        state = page.evaluate("window.trinodes.state()")
        from trinodes.editor.session import EditState

        exact = session.exact_render(EditState(state["edits"], state["filter"], state["gamut"]))
        assert np.abs(pixels(page)[..., :3] - on_display(session, exact)).max() <= 1
    finally:
        page.locator("#view").select_option(old)
        page.wait_for_function("(v) => window.trinodes.state().view === v", arg=old)


def test_screenshot(page, tmp_path):
    page.evaluate("window.trinodes.idle()")
    path = str(tmp_path / "editor.png")
    page.screenshot(path=path)
    assert os.path.getsize(path) > 10_000
    if SCREENSHOT:
        shutil.copyfile(path, SCREENSHOT)


def test_requests_stay_on_the_machine(page, served):
    assert page.requests and not page.errors, page.errors
    local = ("http://127.0.0.1:", "ws://127.0.0.1:", "data:")
    assert all(u.startswith(local) for u in page.requests), page.requests


def test_no_lights_panel_without_lights(page):
    assert page.evaluate("window.trinodes.state()")["lights"] is None
    assert page.get_by_test_id("light-swatch").count() == 0
    assert page.get_by_test_id("lights").is_hidden()


def test_lights_panel(browser, lights_served):
    session = lights_served.session
    k = session.lights.k
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(lights_served.url)
        page.wait_for_function("(k) => document.querySelectorAll("
                               "'[data-testid=light-swatch]').length === k", arg=k, timeout=30_000)
        assert page.get_by_test_id("lights").is_visible()
        lights = page.evaluate("window.trinodes.state()")["lights"]
        assert np.allclose(lights, session.light_rgb(), atol=1e-9) and len(lights) == k
        # each swatch: the light's display colour as the session gives it
        page.wait_for_function("() => [...document.querySelectorAll('[data-testid=light-swatch]')]"
                               ".every((s) => s.style.background !== 'rgb(255, 255, 255)')")
        shown = page.evaluate("[...document.querySelectorAll('[data-testid=light-swatch]')]"
                              ".map((s) => getComputedStyle(s).backgroundColor)")
        assert shown == [f"rgb({r}, {g}, {b})" for r, g, b in session.light_colors().tolist()]
        # the thumbnail: the first light's weight as grey, as the session gives it
        grey = page.evaluate("""() => { const c = document.getElementById('weights');
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            return Array.from(d.filter((_, i) => i % 4 === 0)); }""")
        thumb = session.weights_thumbnail()
        assert np.array_equal(np.array(grey, np.uint8).reshape(thumb.shape), thumb)
        assert not errors, errors
    finally:
        page.close()


def test_the_page_says_where_and_why_the_preview_ends(browser, lights_served, page):
    assert page.get_by_test_id("section-note").is_hidden()            # the standard graph
    other = browser.new_page(viewport={"width": 1280, "height": 800})
    try:
        other.goto(lights_served.url)
        note = other.get_by_test_id("section-note")
        note.wait_for(state="visible", timeout=30_000)
        assert note.text_content().startswith("Preview ends before relit (relight): it is not a "
                                              "point operator")
    finally:
        other.close()
