"""The editor's web app: origin checks, files of the graph's folder only, caps, the websocket."""

import asyncio
import json
import pathlib

import httpx
import pytest

from trinodes.editor.app import MAX_BODY

websockets = pytest.importorskip("websockets")


def test_page_and_assets(served):
    r = httpx.get(served.url)
    assert r.status_code == 200 and 'data-testid="preview"' in r.text
    assert httpx.get(served.url + "static/editor.js").status_code == 200
    assert httpx.get(served.url + "static/vendor/three.module.min.js").status_code == 200


@pytest.mark.parametrize("path", ["static/../session.py", "static/%2e%2e/session.py",
                                  "files/../../etc/passwd", "files/%2e%2e/%2e%2e/etc/passwd",
                                  "files/..%2f..%2fetc%2fpasswd", "files//etc/passwd",
                                  "files/nope.png", "session.py"])
def test_nothing_outside_the_graph_folder_and_the_assets(served, path):
    assert httpx.get(served.url + path).status_code == 404


def test_files_of_the_graph_folder(served, photo_path):
    r = httpx.get(served.url + "files/starry_night.png")
    assert r.status_code == 200 and r.content == pathlib.Path(photo_path).read_bytes()


def test_foreign_origin_post_is_403(served):
    for headers in ({"Origin": "http://evil.example"}, {}, {"Origin": "null"}):
        assert httpx.post(served.url + "api/save", json={}, headers=headers).status_code == 403
        assert httpx.post(served.url + "api/export", json={}, headers=headers).status_code == 403


def test_foreign_host_is_refused(served):
    r = httpx.get(served.url, headers={"Host": "evil.example"})
    assert r.status_code == 400


def test_upload_cap(served):
    body = b"[" + b"0," * MAX_BODY + b"0]"
    r = httpx.post(served.url + "api/save", content=body,
                   headers={"Origin": served.origin, "Content-Type": "application/json"})
    assert r.status_code == 413


def test_bad_save_is_a_one_line_error(served):
    r = httpx.post(served.url + "api/save", json={"edits": [{"triangle": 9, "rotate_deg": 1}]},
                   headers={"Origin": served.origin})
    assert r.status_code == 400 and "triangle" in r.json()["error"]


def test_export_writes_the_look_beside_the_graph(served):
    r = httpx.post(served.url + "api/export", json={"edits": [{"triangle": 0, "rotate_deg": 9}]},
                   headers={"Origin": served.origin}, timeout=60)
    assert r.status_code == 200, r.text
    assert r.json()["saved"].endswith("starry_night.look.clf")
    assert httpx.get(served.url + r.json()["url"].lstrip("/")).text.lstrip().startswith("<?xml")


def _ws_url(served):
    return served.url.replace("http://", "ws://") + "ws"


def test_foreign_origin_websocket_is_403(served):
    async def connect(origin):
        async with websockets.connect(_ws_url(served), origin=origin):
            pass

    for origin in ("http://evil.example", "http://127.0.0.1:1"):
        with pytest.raises(websockets.exceptions.InvalidStatus) as info:
            asyncio.run(connect(origin))
        assert info.value.response.status_code == 403


def _kind(message):
    assert isinstance(message, str)
    return json.loads(message)


def test_websocket_edit_gets_lut_then_exact_latest_wins(served):
    async def talk():
        async with websockets.connect(_ws_url(served), origin=served.origin,
                                      max_size=None) as ws:
            seen = []
            while not {"exact", "display"} <= set(seen):   # init, source, display, lut, exact
                seen.append(_kind(await ws.recv())["type"])
            assert seen[0] == "init" and {"source", "display", "lut"} <= set(seen)
            for seq in range(1, 6):            # a burst of moves, then the release
                await ws.send(json.dumps({"type": "edit", "seq": seq, "final": seq == 5,
                                          "edits": [{"triangle": 0, "rotate_deg": 4.0 * seq}]}))
            got = []
            while True:
                header = _kind(await ws.recv())
                got.append((header["type"], header["seq"]))
                if header["type"] == "exact":
                    return got, header

    got, header = asyncio.run(talk())
    assert got[-1] == ("exact", 5) and ("lut", 5) in got
    assert [t for t, _ in got].count("exact") == 1     # only the position at release
    data = httpx.get(served.url + header["url"].lstrip("/")).content
    assert len(data) == header["width"] * header["height"] * 3 * 2
    assert httpx.get(served.url + "api/image/exact-nope-1").status_code == 404
