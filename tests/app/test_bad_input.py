"""Every value the app takes from a browser, tried with what a careless user or an attacker sends.

Each row is one bad input and the answer it must get: a notice of the given level whose text
matches a pattern (a clear message that names the value), and nothing changed. The GUI rows
set a control's value as a client message would (viser casts but never range-checks) and press
the button; the callbacks must answer with a notice, never raise.
"""

from __future__ import annotations

import io
import json
import re
import zipfile
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from fakes import GOAL_P, GOAL_Q

from app.teaching.config import InputError
from app.teaching.main import build_app, default_demos
from app.teaching.screenshot import free_port
from app.teaching.storage import bundle_to_bytes, demo_to_dict


def _json(obj: Any) -> bytes:
    return json.dumps(obj).encode()


def _demo(**changes: Any) -> dict:
    d = demo_to_dict(default_demos()[0])
    d.update(changes)
    return d


def _npz(**arrays: Any) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _truncated_npz() -> bytes:
    data = _npz(t=np.arange(3.0), p=np.zeros((3, 3)), q=np.tile([1.0, 0, 0, 0], (3, 1)))
    return data[: len(data) // 2]


def _pickled_npz() -> bytes:
    return _npz(t=np.array([{"a": 1}], dtype=object), p=np.zeros((1, 3)), q=np.zeros((1, 4)))


def _zip_without_npy() -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as z:
        z.writestr("t.txt", "hello")
    return out.getvalue()


NAN = float("nan")
IMPORTS: list[tuple[str, bytes, str]] = [
    ("empty file", b"", "not a demo file"),
    ("empty object", b"{}", "not a demo file"),
    ("a JSON list", b"[1, 2, 3]", "not a demo file"),
    ("not JSON", b"hello, world", "invalid JSON"),
    ("binary garbage", bytes(range(256)), "binary content|not a demo"),
    ("bundle without demos", _json({"format": "sdsrm-demos", "demos": []}), "no demos"),
    ("bundle of non-objects", _json({"format": "sdsrm-demos", "demos": [1]}), "expected a JSON object"),
    ("unknown format", _json(_demo(format="something")), "format is 'something'"),
    ("missing q", _json({k: v for k, v in _demo().items() if k != "q"}), "missing key"),
    ("NaN position", _json(_demo(p=[[NAN, 0, 0]] + _demo()["p"][1:])), "p is not finite at sample 0"),
    ("quaternion far from unit", _json(_demo(q=[[2.0, 0, 0, 0]] + _demo()["q"][1:])), "unit quaternions.*sample 0"),
    ("times going back", _json(_demo(t=list(reversed(_demo()["t"])))), "strictly increasing"),
    ("p of the wrong shape", _json(_demo(p=[[0, 0]] * len(_demo()["t"]))), r"p must have shape"),
    ("one sample", _json(_demo(t=[0.0], p=[[0, 0, 0]], q=[[1, 0, 0, 0]])), "at least 2 samples"),
    ("text instead of numbers", _json(_demo(t=["a", "b"])), "numeric arrays"),
    ("hidden is not a boolean", _json(_demo(hidden="yes")), "hidden must be true or false"),
    ("name is not text", _json(_demo(name=["x"])), "must be text"),
    ("name with a control character", _json(_demo(name="a\x1bb")), "control character"),
    ("name too long", _json(_demo(name="n" * 200)), "at most 80 characters"),
    ("npz without q", _npz(t=np.arange(3.0), p=np.zeros((3, 3))), "lacks array"),
    ("truncated npz", _truncated_npz(), "npz"),
    ("npz with objects", _pickled_npz(), "npz"),
    ("zip without arrays", _zip_without_npy(), "npz"),
]


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    a = build_app(tmp_path_factory.mktemp("data"), port=free_port(), start_loop=False)
    yield a
    a.stop()


def _press(handle: Any) -> None:
    """Fire a GUI element's callbacks as viser does for a client's message."""
    event = type("Event", (), {"client": None, "client_id": 0, "target": handle})()
    for cb in handle._impl.update_cb:
        cb(event)


@pytest.mark.parametrize("label, data, expected", IMPORTS, ids=[r[0] for r in IMPORTS])
def test_bad_imports_are_refused_clearly(app, label, data, expected):
    s = app.session
    before = [d.uid for d in s.demos]
    name = "bad.npz" if data[:2] == b"PK" else "bad.json"
    n = s.import_bytes(name, data)
    assert n.level == "error" and "nothing was added" in n.text and name in n.text
    assert re.search(expected, n.text), n.text
    assert [d.uid for d in s.demos] == before


SESSION: list[tuple[str, Callable[[Any], Any], str]] = [
    ("push with NaN", lambda s: s.push([NAN, 0, 0]), "finite"),
    ("push of 10^6 N", lambda s: s.push([1e6, 0, 0]), "between 5 and 60 N"),
    ("push of text", lambda s: s.push("strong"), "three numbers"),
    ("push of two numbers", lambda s: s.push([1.0, 2.0]), "three finite numbers"),
    ("push for an hour", lambda s: s.push([20.0, 0, 0], duration=3600.0), "push duration"),
    ("NaN goal", lambda s: s.set_goal([NAN, 0, 0], GOAL_Q), "finite"),
    ("goal out of reach", lambda s: s.set_goal([5.0, 0, 0], GOAL_Q), "out of reach"),
    ("zero goal orientation", lambda s: s.set_goal(GOAL_P, [0, 0, 0, 0]), "unit quaternion"),
    ("goal orientation of norm 2", lambda s: s.set_goal(GOAL_P, [2.0, 0, 0, 0]), "unit quaternion"),
    ("infinite goal orientation", lambda s: s.set_goal(GOAL_P, [np.inf, 0, 0, 0]), "finite"),
    ("NaN hand target", lambda s: s.set_handle([0.4, NAN, 0.3], GOAL_Q), "finite"),
    ("hand target out of reach", lambda s: s.set_handle([0.4, 0.0, -3.0], GOAL_Q), "out of reach"),
    ("unknown start", lambda s: s.play("start of nothing"), "Cannot start from|Train a skill"),
    ("rename a deleted demo", lambda s: s.rename_demo("demo-9999", "x"), "No such demo"),
    ("hide a deleted demo", lambda s: s.set_hidden("demo-9999", True), "No such demo"),
    ("delete a deleted demo", lambda s: s.delete_demo("demo-9999"), "No such demo"),
]


@pytest.mark.parametrize("label, action, expected", SESSION, ids=[r[0] for r in SESSION])
def test_bad_session_inputs_get_a_notice_and_change_nothing(app, label, action, expected):
    s = app.session
    goal = None if s.goal_p is None else (s.goal_p.copy(), s.goal_q.copy())
    handle = (s.handle_p.copy(), s.handle_q.copy())
    push = s.push_force_shown
    n = action(s)
    assert n is not None and n.level in ("warning", "error"), n
    assert re.search(expected, n.text), n.text
    assert (s.goal_p is None) == (goal is None) and (goal is None or np.array_equal(s.goal_p, goal[0]))
    assert np.array_equal(s.handle_p, handle[0]) and np.array_equal(s.handle_q, handle[1])
    assert s.push_force_shown is push


TRAIN_PARAMS: list[tuple[str, dict[str, Any], str]] = [
    ("a billion Gaussians", {"n_components": 1e9}, "Gaussians must be between 1 and 20"),
    ("no Gaussians", {"n_components": 0}, "Gaussians must be between"),
    ("2.5 Gaussians", {"n_components": 2.5}, "whole number"),
    ("True Gaussians", {"n_components": True}, "must be a number"),
    ("Gaussians as text", {"n_components": "10"}, "must be a number"),
    ("NaN Gaussians", {"n_components": NAN}, "between"),
    ("negative gain", {"gain": -1.0}, "Gain k must be between 0 and 20"),
    ("NaN gain", {"gain": NAN}, "Gain k"),
    ("stiffness of 10^6", {"k_p_goal": 1e6}, "Goal stiffness must be between 200 and 3000"),
    ("rotational stiffness NaN", {"k_o_goal": NAN}, "rotational stiffness"),
]


@pytest.mark.parametrize("label, params, expected", TRAIN_PARAMS, ids=[r[0] for r in TRAIN_PARAMS])
def test_bad_training_parameters_are_refused(app, label, params, expected):
    s = app.session
    before = dict(s.train_params)
    with pytest.raises(InputError, match=expected):
        s.set_train_params(**params)
    assert s.train_params == before


GUI: list[tuple[str, str, str, Any, str, str]] = [
    # (label, control to set, its prop, value a client sends, button to press, expected text)
    ("Gaussians slider at 10^9", "sl_k", "value", 1e9, "btn_train", "Gaussians must be between"),
    ("stiffness slider at NaN", "sl_kp", "value", NAN, "btn_train", "Goal stiffness must be between"),
    ("gain field at -5", "num_gain", "value", -5.0, "btn_train", "Gain k must be between"),
    ("push slider at 10^6 N", "push_n", "value", 1e6, "btn_push", "push force must be between"),
    ("push slider at NaN", "push_n", "value", NAN, "btn_push", "push force must be between"),
    ("push direction not in the list", "push_dir", "value", "sideways", "btn_push", "Unknown push direction"),
    ("start not in the list", "start_dd", "value", "<script>", "btn_play", "Cannot start from|Train a skill"),
    ("rename to a surrogate", "demo_name", "value", "x\ud800", "btn_rename", "Not renamed|Choose a demo"),
]


@pytest.mark.parametrize("label, control, prop, value, button, expected", GUI, ids=[r[0] for r in GUI])
def test_bad_gui_values_get_a_notice(app, label, control, prop, value, button, expected):
    ui, s = app.ui, app.session
    handle = getattr(ui, control)
    old = getattr(handle._impl, prop)
    setattr(handle._impl, prop, value)  # what viser stores for a client's update message
    try:
        before = len(s.notices)
        _press(getattr(ui, button))
        new = list(s.notices)[before:]
        assert new and new[-1].level in ("warning", "error"), [n.text for n in new]
        assert re.search(expected, new[-1].text), new[-1].text
        assert s.mode != "training" and s.push_force_shown is None
    finally:
        setattr(handle._impl, prop, old)


def test_a_callback_that_raises_becomes_a_notice(app, monkeypatch):
    s = app.session

    def boom() -> Any:
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(s, "export_bytes", boom)
    before = len(s.notices)
    client = type(
        "Client", (), {"send_file_download": lambda self, *a: None, "add_notification": lambda self, *a, **k: None}
    )()
    event = type("Event", (), {"client": client, "client_id": 0})()
    for cb in app.ui.btn_export._impl.update_cb:
        cb(event)
    assert "disk on fire" in list(s.notices)[-1].text and len(s.notices) == before + 1


def test_bundle_of_default_demos_still_imports(app):
    """The table's refusals are not blanket: a good bundle is accepted."""
    s = app.session
    n = s.import_bytes("good.json", bundle_to_bytes(default_demos()[:1]))
    assert n.level == "success", n.text
