"""
Benchmark: the editor's latencies on a 1 Mpx photograph
=======================================================

Serves ``trinodes edit`` (the standard graph: fit k=3 -> edit -> recolor -> structural_filter ->
gamut_reproject) on a test photograph resized to about 1 Mpx (so the proxy is the image), in this
process, and measures side by side in one run:

1. **edit -> LUT**: server time from an edit message received to the preview LUT out (33^3
   bake of the section, OCIO's GLSL ES 3.0 shader sent on the websocket, its textures ready for
   the page's HTTP fetch), and the client's time from sending the edit to the textures received,
   over ``--edits`` edits sent one after the other by a websocket client; target <= 50 ms.
2. **exact after release**: server time from the start of the exact render of the proxy to the
   image ready and announced, after a final (released) edit, and the client's time from sending
   that edit to the exact image received (announced on the websocket, fetched by HTTP); target
   <= 250 ms.
3. **page load to first image**: Chromium (Debian's ``chromium``, SwiftShader WebGL2), from
   navigation start to the first image drawn (``window.trinodes.firstImage()``), fresh page
   each time; target <= 2 s.
4. **200-move drag over 2 s**: a scripted mouse drag of a vertex handle (200 moves, 10 ms
   apart), then the time from release until ``idle()`` (the exact render of the release position
   shown), the LUTs the page applied during the drag, and a check that the final image is the
   exact render of the final state (``previewPixels`` against OCIO's CPU display transform of
   :meth:`EditSession.exact_render`).

Usage::

    .venv/bin/python benchmarks/edit.py [--image tests/data/starry_night.jpg] [--mpx 1.0]
                                        [--edits 40] [--loads 3]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import shutil
import statistics
import sys
import tempfile
import threading
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CHROMIUM_ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--disable-background-networking",
                 "--disable-component-update", "--no-first-run"]


def resized(path, folder, mpx):
    import OpenImageIO as oiio

    src = oiio.ImageBuf(path)
    spec = src.spec()
    scale = (mpx * 1e6 / (spec.width * spec.height)) ** 0.5
    w, h = round(spec.width * scale), round(spec.height * scale)
    out = oiio.ImageBufAlgo.resize(src, roi=oiio.ROI(0, w, 0, h, 0, 1, 0, 3))
    out.set_write_format(oiio.UINT8)
    target = os.path.join(folder, "photo.png")
    out.write(target)
    return target, w, h


def start(session):
    from trinodes.editor.command import serve

    ready, box = threading.Event(), {}

    def on_ready(server, url):
        box.update(server=server, url=url)
        ready.set()

    thread = threading.Thread(target=serve, args=(session, 0),
                              kwargs={"quiet": True, "on_ready": on_ready}, daemon=True)
    thread.start()
    if not ready.wait(120):
        raise RuntimeError("the editor did not start")
    return box["server"], box["url"], thread


def websocket_timings(url, n_edits):
    import urllib.request

    import websockets

    def kind(message):
        return json.loads(message)

    def fetch(address):
        with urllib.request.urlopen(address) as response:
            return response.read()

    ws_url = url.replace("http://", "ws://") + "ws"
    origin = url.rstrip("/")

    async def talk():
        async with websockets.connect(ws_url, origin=origin, max_size=None) as ws:
            while kind(await ws.recv())["type"] != "exact":   # up to the first exact render
                pass
            lut_rt, exact_rt = [], []
            for seq in range(1, n_edits + 1):
                sent = time.perf_counter()
                await ws.send(json.dumps({"type": "edit", "seq": seq, "final": False,
                                          "edits": [{"triangle": 0, "rotate_deg": 0.7 * seq,
                                                     "scale_radius": 1.2}]}))
                while (message := kind(await ws.recv()))["type"] != "lut":
                    pass
                await asyncio.to_thread(fetch, url + message["url"].lstrip("/"))
                lut_rt.append(time.perf_counter() - sent)
            for seq in range(n_edits + 1, n_edits + 11):
                sent = time.perf_counter()
                await ws.send(json.dumps({"type": "edit", "seq": seq, "final": True,
                                          "edits": [{"triangle": 1, "rotate_deg": 2.0 * seq}]}))
                while (message := kind(await ws.recv()))["type"] != "exact":
                    pass
                await asyncio.to_thread(fetch, url + message["url"].lstrip("/"))
                exact_rt.append(time.perf_counter() - sent)
            return lut_rt, exact_rt

    return asyncio.run(talk())


def browser_timings(url, session, loads):
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        return None
    out = {}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
        first = []
        for _ in range(loads):
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(url)
            page.wait_for_function("window.trinodes && window.trinodes.firstImage() !== null",
                                   timeout=60_000)
            first.append(page.evaluate("window.trinodes.firstImage()") / 1000.0)
            page.evaluate("window.trinodes.idle()")
            timeline = page.evaluate("window.trinodes.stats()")["timeline"]
            if len(first) < loads:
                page.close()
        out["first"], out["timeline"] = first, timeline
        # the drag: 200 moves over 2 s
        h = page.evaluate("window.trinodes.handles()")[0]
        before = page.evaluate("window.trinodes.stats()")
        page.mouse.move(h["x"], h["y"])
        page.mouse.down()
        t0 = time.perf_counter()
        for i in range(1, 201):
            a = 2 * np.pi * i / 200
            page.mouse.move(h["x"] + 60 * np.sin(a), h["y"] - 40 * (1 - np.cos(a)) + 0.2 * i)
            wait = t0 + 0.01 * i - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
        drag_s = time.perf_counter() - t0
        page.mouse.up()
        released = time.perf_counter()
        page.evaluate("window.trinodes.idle()")
        settle_s = time.perf_counter() - released
        after = page.evaluate("window.trinodes.stats()")
        state = page.evaluate("window.trinodes.state()")
        shown = page.evaluate("window.trinodes.previewPixels()")
        # the same drag as pointer events dispatched in the page, exactly 10 ms apart
        h = page.evaluate("window.trinodes.handles()")[1]
        out["synthetic"] = page.evaluate(SYNTHETIC_DRAG, {"x": h["x"], "y": h["y"]})
        synthetic_state = page.evaluate("window.trinodes.state()")
        synthetic_shown = page.evaluate("window.trinodes.previewPixels()")
        browser.close()
    from trinodes.editor.session import EditState

    def final_diff(state, shown):
        final = EditState(state["edits"], state["filter"], state["gamut"])
        expected = display_8bit(session, session.exact_render(final))
        got = np.array(shown["data"], np.uint8).reshape(shown["height"], shown["width"], 4)
        return int(np.abs(got[..., :3].astype(int) - expected).max())

    out.update(drag_s=drag_s, settle_s=settle_s, sent=after["sent"] - before["sent"],
               luts=after["lut"] - before["lut"], exact=after["exact"] - before["exact"],
               final_diff=final_diff(state, shown))
    out["synthetic"]["final_diff"] = final_diff(synthetic_state, synthetic_shown)
    return out


SYNTHETIC_DRAG = """async ({x, y}) => {
  const canvas = document.getElementById("cloud");
  const at = (i) => [x + 60 * Math.sin(2 * Math.PI * i / 200),
                     y - 40 * (1 - Math.cos(2 * Math.PI * i / 200)) + 0.2 * i];
  const fire = (type, [cx, cy]) => canvas.dispatchEvent(new PointerEvent(type, {
    clientX: cx, clientY: cy, pointerId: 7, button: 0, buttons: type === "pointerup" ? 0 : 1,
    isPrimary: true, bubbles: true, cancelable: true }));
  const before = window.trinodes.stats();
  fire("pointerdown", at(0));
  const t0 = performance.now();
  for (let i = 1; i <= 200; i++) {
    await new Promise((r) => setTimeout(r, Math.max(0, t0 + 10 * i - performance.now())));
    fire("pointermove", at(i));
  }
  const drag = performance.now() - t0;
  fire("pointerup", at(200));
  const released = performance.now();
  await window.trinodes.idle();
  const settle = performance.now() - released;
  const after = window.trinodes.stats();
  return { drag_s: drag / 1000, settle_s: settle / 1000, sent: after.sent - before.sent,
           luts: after.lut - before.lut, exact: after.exact - before.exact };
}"""


def display_8bit(session, rgb):
    import PyOpenColorIO as ocio

    color = session.color
    view = ocio.DisplayViewTransform(src=color.working_space, display=session.display,
                                     view=session.view)
    proc = color.config.getProcessor(view).getDefaultCPUProcessor()
    half = np.ascontiguousarray(np.asarray(rgb, np.float16).astype(np.float32))
    return np.round(np.clip(color.apply(proc, half), 0, 1) * 255).astype(int)


def row(name, measured, limit, unit="ms", scale=1000.0):
    ratio = measured / limit
    verdict = "PASS" if measured <= limit else "FAIL"
    print(f"{name:<58} {measured * scale:8.1f} {unit}  limit {limit * scale:6.0f} {unit}  "
          f"{ratio:5.2f}x  {verdict}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    parser.add_argument("--image", default=os.path.join(ROOT, "tests", "data", "starry_night.jpg"))
    parser.add_argument("--mpx", type=float, default=1.0, help="megapixels of the test image")
    parser.add_argument("--edits", type=int, default=40, help="edits for the LUT timing")
    parser.add_argument("--loads", type=int, default=3, help="page loads for the first image")
    args = parser.parse_args(argv)
    sys.path.insert(0, ROOT)
    from trinodes.editor.session import EditSession, standard_graph

    folder = tempfile.mkdtemp(prefix="trinodes-edit-bench-")
    try:
        path, w, h = resized(args.image, folder, args.mpx)
        t = time.perf_counter()
        session = EditSession(standard_graph(path, k=3))
        start_s = time.perf_counter() - t
        server, url, thread = start(session)
        print(f"{os.path.basename(args.image)} resized to {w}x{h} ({w * h / 1e6:.2f} Mpx); "
              f"session start (read, fit k=3, kernels) {start_s:.2f} s; "
              f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
        lut_rt, exact_rt = websocket_timings(url, args.edits)
        stats = server.config.app.state.stats if hasattr(server.config.app, "state") else None
        stats = stats or {}
        lut_server = stats.get("lut", [])[-args.edits:]
        exact_server = stats.get("exact", [])[-10:]
        print(f"\n{'target':<58} {'measured':>11}  {'limit':>11}  ratio")
        row(f"1. edit -> LUT shader and textures out, server, median of {len(lut_server)}",
            statistics.median(lut_server), 0.050)
        print(f"   p90 {np.percentile(lut_server, 90) * 1000:.1f} ms; client: edit sent -> LUT "
              f"textures received, median {statistics.median(lut_rt) * 1000:.1f} ms")
        row(f"2. exact proxy render after release, server, median of {len(exact_server)}",
            statistics.median(exact_server), 0.250)
        print(f"   p90 {np.percentile(exact_server, 90) * 1000:.1f} ms; client: release -> exact "
              f"image received, median {statistics.median(exact_rt) * 1000:.1f} ms")
        b = browser_timings(url, session, args.loads)
        if b is None:
            print("3., 4.: chromium is not installed: skipped")
        else:
            row(f"3. page load to first image, median of {len(b['first'])}",
                statistics.median(b["first"]), 2.0, "s", 1.0)
            print(f"   loads: {', '.join(f'{x:.2f}' for x in b['first'])} s; the last: "
                  + ", ".join(f"{k} {v / 1000:.2f}" for k, v in
                              sorted(b["timeline"].items(), key=lambda kv: kv[1])))
            row("4. 200-move drag over 2 s: release -> exact final render shown",
                b["settle_s"], 0.250)
            print(f"   real mouse (Playwright waits for each move's frame): the 200 moves took "
                  f"{b['drag_s']:.2f} s; {b['sent']} edits sent (one a frame at most), "
                  f"{b['luts']} LUTs shown, {b['exact']} exact render(s); final image vs exact "
                  f"render of the final state: max {b['final_diff']}/255 "
                  f"({'PASS' if b['final_diff'] <= 1 else 'FAIL'})")
            syn = b["synthetic"]
            row("   the same as pointer events 10 ms apart: release -> exact shown",
                syn["settle_s"], 0.250)
            print(f"   the 200 moves took {syn['drag_s']:.2f} s; {syn['sent']} edits sent, "
                  f"{syn['luts']} LUTs shown, {syn['exact']} exact render(s); final image vs "
                  f"exact render of the final state: max {syn['final_diff']}/255 "
                  f"({'PASS' if syn['final_diff'] <= 1 else 'FAIL'})")
        server.should_exit = True
        thread.join(10)
        session.close()
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
