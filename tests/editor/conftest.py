"""Fixtures of the editor tests: a small photograph, a session served in a thread, Chromium."""

import os
import shutil
import threading

import pytest

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")

DATA = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data")


def small_copy(name, folder, width):
    """A resized 8-bit copy of a test photograph (OIIO), ``width`` pixels wide."""
    import OpenImageIO as oiio

    src = oiio.ImageBuf(os.path.join(DATA, name))
    spec = src.spec()
    height = max(1, round(spec.height * width / spec.width))
    out = oiio.ImageBufAlgo.resize(src, roi=oiio.ROI(0, width, 0, height, 0, 1, 0, 3))
    out.set_write_format(oiio.UINT8)
    path = os.path.join(str(folder), os.path.splitext(name)[0] + ".png")
    assert out.write(path), out.geterror()
    return path


class Served:
    """An :class:`EditSession` served by :func:`trinodes.editor.command.serve` in a thread."""

    def __init__(self, session):
        from trinodes.editor.command import serve

        self.session = session
        ready = threading.Event()
        self.server = self.url = None

        def on_ready(server, url):
            self.server, self.url = server, url
            ready.set()

        self.thread = threading.Thread(target=serve, args=(session, 0),
                                       kwargs={"quiet": True, "on_ready": on_ready}, daemon=True)
        self.thread.start()
        assert ready.wait(60), "the editor did not start"
        self.origin = self.url.rstrip("/")

    def stop(self):
        self.server.should_exit = True
        self.thread.join(10)
        self.session.close()


@pytest.fixture(scope="module")
def photo_path(tmp_path_factory):
    return small_copy("starry_night.jpg", tmp_path_factory.mktemp("editor"), 320)


@pytest.fixture(scope="module")
def served(photo_path):
    from trinodes.editor.session import EditSession, standard_graph

    served = Served(EditSession(standard_graph(photo_path, k=3)))
    yield served
    served.stop()


CHROMIUM_ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--disable-background-networking",
                 "--disable-component-update", "--no-first-run"]


@pytest.fixture(scope="module")
def browser():
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("chromium is not installed (apt-get install chromium)")
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
        yield browser
        browser.close()



#: The two light colours of the ``lights_graph`` (given, so only the weights are estimated).
GIVEN_LIGHTS = [[1.0, 0.85, 0.6], [0.7, 0.85, 1.0]]


@pytest.fixture(scope="module")
def lights_graph(tmp_path_factory):
    """A small graph with lights (given, so fast and deterministic): read -> fit_illuminants ->
    balance -> fit -> edit -> recolor -> relight -> write, on a 96 px wide photograph."""
    from trinodes.engine.graph import Graph

    image_path = small_copy("starry_night.jpg", tmp_path_factory.mktemp("lights"), 96)
    g = Graph(path=os.path.join(os.path.dirname(image_path), "lights.trinodes.json"))
    g.add("src", "read", path=os.path.basename(image_path))
    g.add("lights", "fit_illuminants", inputs={"image": "src"}, given_lights=GIVEN_LIGHTS)
    g.add("bal", "balance", inputs={"image": "src", "lights": "lights.lights",
                                    "weights": "lights.weights"})
    g.add("fit", "fit_structure", inputs={"image": "bal"}, k=2)
    g.add("edit", "edit_structure", inputs={"structure": "fit"}, edits=[])
    g.add("rec", "recolor", inputs={"image": "bal", "source": "fit", "target": "edit"})
    g.add("relit", "relight", inputs={"image": "rec", "lights": "lights.lights",
                                      "weights": "lights.weights"})
    g.add("out", "write", inputs={"image": "relit"}, path="lights.edit.exr")
    return g


@pytest.fixture(scope="module")
def lights_served(lights_graph):
    from trinodes.editor.session import EditSession

    served = Served(EditSession(lights_graph.copy()))
    yield served
    served.stop()
