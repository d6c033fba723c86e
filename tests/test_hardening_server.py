"""The server logs one line per client that sends garbage websocket frames."""

from __future__ import annotations


def test_bad_websocket_frames_log_one_line():
    import logging
    import sys

    from app.ui.server import OneLinePerBadClient

    try:
        raise KeyError("id")
    except KeyError:
        rec = logging.LogRecord(
            "websockets.server", logging.ERROR, __file__, 1, "connection handler failed", (),
            sys.exc_info(),
        )  # fmt: skip
    assert OneLinePerBadClient().filter(rec)
    text = logging.Formatter().format(rec)
    assert text.count("\n") == 0 and "KeyError" in text and "bad frame" in text


def test_real_garbage_frames_log_one_line_each(caplog):
    import asyncio
    import logging
    import time
    import urllib.request

    import viser
    from websockets.asyncio.client import connect

    from app.ui.server import PlaygroundServer

    async def garbage(url):
        sub = f"viser-v{viser.__version__}"
        for payload in (b"\x00\x01garbage", b"\x81\xa2id", "not msgpack"):
            ws = await connect(url, subprotocols=[sub], max_size=None, open_timeout=30)
            await ws.send(payload)
            await asyncio.sleep(0.5)
            await ws.close()

    caplog.set_level(logging.INFO, logger="websockets.server")
    srv = PlaygroundServer(port=0)
    try:
        time.sleep(1.0)
        asyncio.run(garbage(srv.url.replace("http", "ws")))
        # still serving: the scene loop runs on, and a fresh client is served the page
        frames = srv.frames
        time.sleep(0.5)
        assert srv.frames > frames
        with urllib.request.urlopen(srv.url, timeout=30) as page:
            assert page.status == 200 and b"<html" in page.read().lower()
    finally:
        srv.stop()
    bad = [r for r in caplog.records if "bad frame" in r.getMessage()]
    assert len(bad) == 3, [r.getMessage() for r in caplog.records]
    assert all(r.exc_info is None and "\n" not in r.getMessage() for r in bad)
