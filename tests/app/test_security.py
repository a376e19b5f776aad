"""The app as an attacker meets it: foreign origins, hostile names, oversize uploads.

Real websocket clients talk to a real viser server here; the browser-side checks (a stored
script name does not run) are in ``tests/e2e``.
"""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest
import viser
from bounds import JOB_S
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from app.teaching.main import build_app, default_demos
from app.teaching.origin import allowed_origins, normalise_origin, origin_allowed
from app.teaching.screenshot import free_port
from app.teaching.storage import MAX_DEMOS_PER_BUNDLE, MAX_FILE_BYTES, MAX_SAMPLES, bundle_to_bytes, demo_to_dict
from app.teaching.text import html_text, md

SUBPROTOCOL = f"viser-v{viser.__version__}"


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    a = build_app(tmp_path_factory.mktemp("data"), port=free_port(), start_loop=False)
    yield a
    a.stop()


def _first_message(url: str, origin: str | None, timeout: float = JOB_S) -> bytes | str:
    """What a websocket client with this Origin receives first; raises ConnectionClosed if refused."""
    headers = {} if origin is None else {"Origin": origin}
    with connect(
        url.replace("http://", "ws://"),
        subprotocols=[SUBPROTOCOL],
        additional_headers=headers,
        open_timeout=timeout,
        close_timeout=2,
        max_size=None,
    ) as ws:
        return ws.recv(timeout=timeout)


@pytest.mark.parametrize(
    "origin",
    [
        "http://evil.example",
        "http://evil.example:{port}",
        "null",
        "http://127.0.0.1:{other}",
        "https://127.0.0.1:{port}",
        "file://",
    ],
)
def test_foreign_origins_get_no_state(app, origin):
    port = int(app.url.rsplit(":", 1)[1])
    origin = origin.format(port=port, other=port + 1)
    with pytest.raises(ConnectionClosed) as info:
        _first_message(app.url, origin)
    assert info.value.rcvd is not None and info.value.rcvd.code == 1008


@pytest.mark.parametrize(
    "origin", ["http://127.0.0.1:{port}", "http://localhost:{port}", "http://LOCALHOST:{port}", None]
)
def test_own_origin_gets_the_state(app, origin):
    port = int(app.url.rsplit(":", 1)[1])
    msg = _first_message(app.url, None if origin is None else origin.format(port=port))
    assert len(msg) > 0


def test_origin_rules(tmp_path):
    allowed = allowed_origins("127.0.0.1", 8080, ["https://robots.example.org"])
    assert origin_allowed("http://127.0.0.1:8080", allowed)
    assert origin_allowed("http://[::1]:8080", allowed)
    assert origin_allowed("https://robots.example.org:443", allowed)
    assert not origin_allowed("http://evil.example:8080", allowed)
    assert not origin_allowed("http://127.0.0.1:8081", allowed)
    assert not origin_allowed("null", allowed)
    assert not origin_allowed("javascript:alert(1)", allowed)
    assert origin_allowed(None, allowed)  # not a browser
    with pytest.raises(ValueError, match="not an origin"):
        normalise_origin("robots.example.org")
    with pytest.raises(ValueError, match="not an origin"):
        build_app(tmp_path / "data", port=free_port(), allow_origins=["ftp://x"])
    assert not (tmp_path / "data").exists()  # refused before anything was written


def test_wildcard_host_warns(tmp_path, capsys):
    a = build_app(tmp_path, host="0.0.0.0", port=free_port(), start_loop=False)
    try:
        err = capsys.readouterr().err
        assert "WARNING" in err and "everyone" in err
    finally:
        a.stop()
    a = build_app(tmp_path, host="127.0.0.1", port=free_port(), start_loop=False)
    try:
        assert "WARNING" not in capsys.readouterr().err
    finally:
        a.stop()


# ---------------------------------------------------------------------------- hostile names
SCRIPT_NAMES = [
    '<iframe srcdoc="<script>parent.pwned=1</script>">',
    '<img src=x onerror="window.pwned=1">',
    "[click](javascript:alert(1)) **bold** `code`",
]


@pytest.mark.parametrize("name", SCRIPT_NAMES)
def test_script_names_are_text_in_every_markdown(app, name):
    s = app.session
    uid = s.demos[0].uid
    old = s.demos[0].name
    assert s.rename_demo(uid, name).ok
    try:
        app.ui._refresh_lists()
        app.ui._slow_refresh(s.frame())
        for content in (app.ui.demos_md.content, app.ui.log_md.content):  # markdown
            assert "<iframe" not in content and "<img" not in content and "](javascript" not in content
        assert md(name) in app.ui.demos_md.content
        status = app.ui.status_md.content  # HTML: the name is there, escaped, and markup stays text
        assert "<iframe" not in status and "<img" not in status and html_text(name) in status
    finally:
        s.rename_demo(uid, old)


@pytest.mark.parametrize("bad", ["a\ud800b", "tab\there", "bell\x07", "rtl\u202eevil", "", "   ", "x" * 81])
def test_bad_new_names_are_refused(app, bad):
    s = app.session
    d = s.demos[0]
    n = s.rename_demo(d.uid, bad)
    assert n.level == "warning" and "Not renamed" in n.text
    assert s.demo(d.uid).name == d.name
    assert "\ud800" not in n.text  # the message itself is printable


def test_a_folder_with_surrogate_names_still_opens(tmp_path):
    d = demo_to_dict(default_demos()[0])
    d["name"] = "bad\ud800name"
    (tmp_path / "demo-0001.json").write_text(json.dumps(d))  # json escapes the surrogate: a valid file
    raw = (tmp_path / "demo-0001.json").read_bytes()
    a = build_app(tmp_path, port=free_port(), start_loop=False)
    try:
        s = a.session
        assert [x.name for x in s.demos] == ["bad\ufffdname"]
        assert any("repair" not in n.text and "U+D800" in n.text for n in s.notices)
        a.ui._refresh_lists()
        a.ui._slow_refresh(s.frame())
        # viser can encode the whole GUI: a client connects and gets the state
        assert len(_first_message(a.url, None)) > 0
    finally:
        a.stop()
    assert (tmp_path / "demo-0001.json").read_bytes() == raw  # left as it was


# ---------------------------------------------------------------------------- oversize uploads
def _npz(**arrays) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _npz_bomb() -> bytes:
    """A small .npz whose header claims a 2**40-element array."""
    header = {"descr": "<f8", "fortran_order": False, "shape": (2**40,)}
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, header)
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as z:
        z.writestr("t.npy", buf.getvalue() + b"\0" * 1024)
        z.writestr("p.npy", buf.getvalue())
        z.writestr("q.npy", buf.getvalue())
    return out.getvalue()


def _zip_of_zeros(n_bytes: int) -> bytes:
    """A compressed .npz of one huge float array of zeros (a decompression bomb)."""
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as z:
        with z.open("t.npy", "w", force_zip64=True) as f:
            np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False, "shape": (n_bytes // 8,)})
            chunk = b"\0" * (1 << 20)
            for _ in range(n_bytes // len(chunk)):
                f.write(chunk)
    return out.getvalue()


def _demo(n: int) -> dict:
    t = np.arange(n) * 0.01
    return {
        "format": "sdsrm-demo",
        "version": 1,
        "name": "long",
        "t": t.tolist(),
        "p": np.zeros((n, 3)).tolist(),
        "q": np.tile([1.0, 0, 0, 0], (n, 1)).tolist(),
    }


@pytest.mark.parametrize(
    "make, expected",
    [
        (lambda: b" " * (MAX_FILE_BYTES + 1), "too large"),
        (_npz_bomb, "npz"),
        (lambda: _zip_of_zeros(256 * 2**20), "npz"),
        (lambda: json.dumps(_demo(MAX_SAMPLES + 1)).encode(), f"at most {MAX_SAMPLES}"),
        (lambda: bundle_to_bytes(default_demos()[:1] * (MAX_DEMOS_PER_BUNDLE + 1)), f"at most {MAX_DEMOS_PER_BUNDLE}"),
        (
            lambda: _npz(
                t=np.arange(3.0), p=np.zeros((3, 3)), q=np.tile([1.0, 0, 0, 0], (3, 1)), name=np.array("\ud800")
            ),
            "U\\+D800|surrogate|cannot hold",
        ),
    ],
)
def test_oversize_and_crafted_uploads_are_refused(app, make, expected):
    s = app.session
    before = [d.uid for d in s.demos]
    files = sorted(p.name for p in s.store.folder.glob("*.json"))
    data = make()
    n = s.import_bytes("upload.npz" if data[:2] == b"PK" else "upload.json", data)
    assert n.level == "error" and "nothing was added" in n.text
    import re

    assert re.search(expected, n.text), n.text
    assert [d.uid for d in s.demos] == before
    assert sorted(p.name for p in s.store.folder.glob("*.json")) == files
