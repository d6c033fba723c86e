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
