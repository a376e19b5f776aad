"""Demo files: round trips, atomic writes, corrupt files skipped, never overwritten."""

import json
import os

import numpy as np
import pytest

from app.teaching.storage import (
    Demo,
    DemoFormatError,
    DemoStore,
    bundle_to_bytes,
    parse_demo_bytes,
    unique_name,
)


def make_demo(name="demo", n=20, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.02
    p = np.cumsum(rng.normal(size=(n, 3)) * 0.01, axis=0)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return Demo(name=name, t=t, p=p, q=q)


def test_round_trip_and_restart(tmp_path):
    store = DemoStore(tmp_path)
    a = store.add(make_demo("a", seed=1))
    b = store.add(make_demo("b", seed=2))
    assert a.uid != b.uid
    demos, problems = DemoStore(tmp_path).load()  # a "restart"
    assert problems == []
    assert [d.name for d in demos] == ["a", "b"]
    np.testing.assert_allclose(demos[0].p, a.p, atol=1e-6)
    np.testing.assert_allclose(demos[1].q, b.q, atol=1e-7)


def test_no_temporary_files_left(tmp_path):
    store = DemoStore(tmp_path)
    d = store.add(make_demo())
    store.update(d.copy(name="renamed", hidden=True))
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"{d.uid}.json"]
    (loaded,), _ = store.load()
    assert loaded.name == "renamed" and loaded.hidden


def test_never_overwrites_existing_file(tmp_path):
    store = DemoStore(tmp_path)
    d = store.add(make_demo("first"))
    before = (tmp_path / f"{d.uid}.json").read_bytes()
    # Another writer created the next file name meanwhile: add() must skip it.
    nxt = int(d.uid.split("-")[1]) + 1
    squatter = tmp_path / f"demo-{nxt:04d}.json"
    squatter.write_text("someone else's file")
    e = store.add(make_demo("second"))
    assert e.uid not in (d.uid, squatter.stem)
    assert squatter.read_text() == "someone else's file"
    assert (tmp_path / f"{d.uid}.json").read_bytes() == before


def test_corrupt_file_skipped_untouched(tmp_path):
    store = DemoStore(tmp_path)
    store.add(make_demo("good"))
    bad = tmp_path / "demo-0005.json"
    bad.write_text('{"format": "sdsrm-demo", "t": [0, 1')
    content = bad.read_bytes()
    demos, problems = store.load()
    assert [d.name for d in demos] == ["good"]
    assert len(problems) == 1 and "demo-0005.json" in problems[0] and "untouched" in problems[0]
    new = store.add(make_demo("after"))
    assert new.uid == "demo-0006"
    assert bad.read_bytes() == content


def test_delete_moves_to_trash(tmp_path):
    store = DemoStore(tmp_path)
    d = store.add(make_demo())
    where = store.delete(d.uid)
    assert where.exists() and where.parent.name == "trash"
    assert store.load()[0] == []
    assert store.add(make_demo()).uid != d.uid  # the trashed name is not reused


@pytest.mark.parametrize(
    "payload, words",
    [
        (b"\x89PNG\r\n\x1a\n\x00\x00", "binary"),
        (b"hello", "invalid JSON"),
        (
            json.dumps({"format": "sdsrm-demo", "t": [0, 1], "p": [[0, 0, 0]], "q": [[1, 0, 0, 0]] * 2}).encode(),
            "p must have shape (2, 3)",
        ),
        (
            json.dumps({"format": "sdsrm-demo", "t": [0, 1], "p": [[0, 0, 0]] * 2, "q": [[2, 0, 0, 0]] * 2}).encode(),
            "unit quaternions",
        ),
        (
            json.dumps({"format": "sdsrm-demo", "t": [0, 0], "p": [[0, 0, 0]] * 2, "q": [[1, 0, 0, 0]] * 2}).encode(),
            "strictly increasing",
        ),
        (json.dumps({"hello": 1}).encode(), "not a demo file"),
        (json.dumps({"format": "sdsrm-demos", "demos": []}).encode(), "no demos"),
    ],
)
def test_bad_uploads_have_clear_messages(payload, words):
    with pytest.raises(DemoFormatError, match="up.json") as info:
        parse_demo_bytes(payload, filename="up.json")
    assert words in str(info.value)


def test_bundle_and_npz_import(tmp_path):
    demos = [make_demo("x", seed=3), make_demo("y", seed=4)]
    back = parse_demo_bytes(bundle_to_bytes(demos), filename="b.json")
    assert [d.name for d in back] == ["x", "y"]
    path = tmp_path / "one.npz"
    np.savez(path, t=demos[0].t, p=demos[0].p, q=demos[0].q)
    (d,) = parse_demo_bytes(path.read_bytes(), filename="one.npz")
    assert d.name == "one" and d.n_samples == demos[0].n_samples


def test_unique_name():
    assert unique_name("demo", []) == "demo"
    assert unique_name("demo", ["demo"]) == "demo (2)"
    assert unique_name("demo (2)", ["demo", "demo (2)"]) == "demo (3)"
    assert unique_name("  ", []) == "demo"


def test_quaternions_normalised():
    d = make_demo()
    d2 = Demo("n", d.t, d.p, d.q * 1.01)
    np.testing.assert_allclose(np.linalg.norm(d2.q, axis=1), 1.0)
    assert os.path.basename("x") == "x"


# ----------------------------------------------------------------- format versions
def _v0_demo() -> dict:
    """A demo file as written before files carried a version."""
    return {
        "format": "sdsrm-demo",
        "name": "old",
        "hidden": True,
        "t": [0.0, 0.5, 1.0],
        "p": [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]],
        "q": [[1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]],
    }


def test_a_demo_file_of_version_0_loads(tmp_path):
    (tmp_path / "demo-0001.json").write_text(json.dumps(_v0_demo()))
    demos, problems = DemoStore(tmp_path).load()
    assert problems == []
    assert [(d.name, d.hidden, d.n_samples) for d in demos] == [("old", True, 3)]
    np.testing.assert_array_equal(demos[0].q[2], [0.0, 1.0, 0.0, 0.0])


def test_a_bundle_of_version_0_loads():
    bundle = {"format": "sdsrm-demos", "demos": [_v0_demo(), {**_v0_demo(), "name": "old 2", "version": 1}]}
    demos = parse_demo_bytes(json.dumps(bundle).encode(), filename="old.json")
    assert [d.name for d in demos] == ["old", "old 2"]


def test_a_demo_file_of_a_newer_version_is_skipped_naming_the_file_and_both_versions(tmp_path):
    (tmp_path / "demo-0001.json").write_text(json.dumps({**_v0_demo(), "version": 2}))
    demos, problems = DemoStore(tmp_path).load()
    assert demos == []
    assert len(problems) == 1 and "demo-0001.json has format version 2; this sdsrm reads version 1" in problems[0]


def test_a_bundle_of_a_newer_version_is_refused():
    bundle = {"format": "sdsrm-demos", "version": 2, "demos": [_v0_demo()]}
    with pytest.raises(DemoFormatError, match=r"^new\.json has format version 2; this sdsrm reads version 1 and older"):
        parse_demo_bytes(json.dumps(bundle).encode(), filename="new.json")
