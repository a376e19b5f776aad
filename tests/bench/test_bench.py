"""A 2-motion slice of the Riemannian LASA benchmark, the JSON schema and the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sdsrm.bench.cli import main
from sdsrm.bench.methods import (
    METHODS,
    NOT_IMPLEMENTED,
    cholesky_rebuild,
    cholesky_vector,
    make_method,
    method_names,
    resolve_method,
)
from sdsrm.bench.rlasa import PAPER_TABLE3, format_table, rmse, run_rlasa, summarise
from sdsrm.datasets import riemannian_lasa

MOTIONS = ["Angle", "CShape"]


@pytest.fixture(scope="module")
def slice_results() -> tuple[dict, list[str]]:
    return run_rlasa(["uq", "spd"], MOTIONS, ["SDS-RM", "R-GMM"], progress=False, long_factor=3)


def test_sdsrm_on_two_motions(slice_results: tuple[dict, list[str]]) -> None:
    results, _ = slice_results
    s = summarise(results)
    for man in ("uq", "spd"):
        ours = s[man]["SDS-RM"]
        assert ours["rmse_mean"] < 0.06, ours["rmse_mean"]
        assert ours["conv_10"] == 1.0 and ours["conv_5"] == 1.0
        assert s[man]["R-GMM"]["rmse_mean"] < 0.1
        for r in results[man]["SDS-RM"].values():
            assert len(r.repro) == 4 and r.repro[0].shape == (101, 3)


def test_json_schema(slice_results: tuple[dict, list[str]]) -> None:
    results, _ = slice_results
    s = json.loads(json.dumps(summarise(results)))
    assert set(s) == {"uq", "spd"}
    keys = {
        "rmse_mean",
        "rmse_std",
        "tt_mean",
        "tt_std",
        "conv_10",
        "conv_5",
        "dtwd_mean",
        "dtwd_std",
        "perturbed",
        "per_motion",
    }
    for man in s.values():
        assert set(man) == {"SDS-RM", "R-GMM"}
        for entry in man.values():
            assert set(entry) == keys
            for k in keys - {"per_motion", "perturbed"}:
                assert isinstance(entry[k], float)
            assert set(entry["perturbed"]) == {"rmse_mean", "dtwd_mean", "conv_5"}
            assert all(np.isfinite(v) for v in entry["perturbed"].values())
            assert 0.0 < entry["dtwd_mean"] <= entry["rmse_mean"]
            assert set(entry["per_motion"]) == set(MOTIONS)
            for pm in entry["per_motion"].values():
                assert set(pm) == {"rmse", "dtwd", "tt"}
                assert len(pm["rmse"]) == 4 and all(isinstance(e, float) for e in pm["rmse"])
                assert len(pm["dtwd"]) == 4
                assert pm["tt"] > 0.0


def test_table_prints_paper_numbers(slice_results: tuple[dict, list[str]]) -> None:
    text = format_table(*slice_results)
    assert "0.029±0.019" in text and "0.755±0.241" in text and "1.514±0.726" in text
    assert "1 thread" in text
    for name in NOT_IMPLEMENTED:
        assert f"{name}: not run" in text


def test_rmse() -> None:
    a = np.zeros((4, 3))
    b = np.zeros((4, 3))
    b[:, 0] = 2.0
    assert rmse(a, b) == pytest.approx(2.0)
    with pytest.raises(ValueError, match="equal shapes"):
        rmse(a, b[:3])


def test_method_registry() -> None:
    assert list(METHODS) == ["SDS-RM", "DS+Normalize", "DS+Cholesky", "R-GMM", "FDM", "DMP", "E-FLOW"]
    assert method_names("uq") == ["SDS-RM", "DS+Normalize", "R-GMM", "FDM", "DMP", "E-FLOW"]
    assert method_names("spd") == ["SDS-RM", "DS+Cholesky", "R-GMM", "FDM", "E-FLOW"]
    assert resolve_method("sds-rm").name == "SDS-RM"
    with pytest.raises(ValueError, match="unknown method 'FLOW'; valid: SDS-RM"):
        resolve_method("FLOW")
    assert set(PAPER_TABLE3["uq"]) >= {"SDS-RM", "DS+Normalize", "R-GMM"}


def test_cholesky_round_trip() -> None:
    d = riemannian_lasa("Angle", "spd")
    s = d.demos[0]
    np.testing.assert_allclose(cholesky_rebuild(cholesky_vector(s)), s, rtol=1e-12)


@pytest.mark.parametrize(("name", "manifold"), [("DS+Normalize", "uq"), ("DS+Cholesky", "spd")])
def test_euclidean_baselines_stay_on_the_manifold(name: str, manifold: str) -> None:
    d = riemannian_lasa("Angle", manifold)
    m = make_method(name, d.manifold).fit(d.demos, d.dt)
    y = m.reproduce_many(np.stack([x[0] for x in d.demos[:2]]), 120, d.dt)
    assert y.shape == (2, 120, *d.manifold.point_shape)
    assert np.all(d.manifold.belongs(y))
    np.testing.assert_allclose(y[:, 0], np.stack([x[0] for x in d.demos[:2]]), atol=1e-12)


def test_dmp_peer_if_installed() -> None:
    cls = resolve_method("DMP")
    ok, note = cls.available()
    if not ok:
        pytest.skip(note)
    d = riemannian_lasa("Angle", "uq")
    m = cls(d.manifold).fit(d.demos, d.dt)
    y = m.reproduce(d.demos[1][0], 101, d.dt)
    assert y.shape == (101, 4)
    np.testing.assert_allclose(y[0], d.demos[1][0], atol=1e-9)
    err = rmse(d.tangent[1], d.manifold.log_coords(d.goal, y))
    assert err < 0.1


def test_cli_writes_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r.json"
    rc = main(
        [
            "rlasa",
            "--manifold",
            "uq",
            "--motions",
            "Angle",
            "CShape",
            "--methods",
            "SDS-RM",
            "--json",
            str(out),
            "--plots",
            str(tmp_path / "figs"),
            "--no-progress",
            "--long-factor",
            "2",
        ]
    )
    assert rc == 0
    data = json.loads(out.read_text())
    assert set(data) == {"uq"} and set(data["uq"]) == {"SDS-RM"}
    assert set(data["uq"]["SDS-RM"]["per_motion"]) == {"Angle", "CShape"}
    assert (tmp_path / "figs" / "rlasa_uq_SDS-RM.png").stat().st_size > 1000
    text = capsys.readouterr().out
    assert "median training time per motion" in text and "pinned to 1 thread" in text


def test_cli_errors() -> None:
    with pytest.raises(SystemExit, match="unknown LASA motion 'Foo'"):
        main(["rlasa", "--motions", "Foo"])
    with pytest.raises(SystemExit, match="unknown method"):
        main(["rlasa", "--methods", "Bar"])
    with pytest.raises(SystemExit, match="--backend dask needs --scheduler ADDRESS"):
        main(["rlasa", "--backend", "dask"])
    with pytest.raises(SystemExit, match="expected METHOD:KEY=VALUE"):
        main(["rlasa", "--method-kw", "n_kernels=3"])


def test_cli_s2_and_efficiency(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["s2", "--plots", str(tmp_path), "--json", str(tmp_path / "s2.json")]) == 0
    s2 = json.loads((tmp_path / "s2.json").read_text())
    assert set(s2) == {"goal", "fixed"}
    for v in s2.values():
        assert max(v["final_dist"]) < 1e-3  # both charts converge to the goal
    assert (tmp_path / "s2_goal_vs_fixed.png").exists()
    assert main(["efficiency", "--motions", "Angle", "--plots", str(tmp_path), "--no-progress"]) == 0
    assert (tmp_path / "efficiency_uq_SDS-RM.png").exists()
    text = capsys.readouterr().out
    assert "RMSE 1000 @0.003" in text


def test_cli_markdown(tmp_path: Path) -> None:
    md = tmp_path / "results.md"
    args = ["--motions", "Angle", "--no-progress", "--markdown", str(md)]
    assert main(["rlasa", "--manifold", "spd", "--methods", "SDS-RM", *args]) == 0
    text = md.read_text()
    assert text.startswith("# Benchmark results")
    assert "sdsrm-bench rlasa --manifold spd --methods SDS-RM --motions Angle" in text
    assert "| spd | SDS-RM |" in text and "| spd | FDM | not selected | 0.042 ± 0.029 |" in text
    assert main(["efficiency", *args]) == 0
    assert "## Data efficiency" in md.read_text()


def test_perf_subcommand_is_registered() -> None:
    from sdsrm.bench.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) == {"rlasa", "efficiency", "s2", "rollouts", "perf"}  # type: ignore[union-attr]


def test_perf_runs_and_reports_what_it_measured(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "perf.json"
    assert main(["perf", "--repeat", "1", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    res = json.loads(out.read_text())
    for key in ("fit_101", "fit_1000", "velocity", "rollout_1000", "rollout_100x1000_vectorised", "step_online"):
        assert np.isfinite(res[key]) and res[key] > 0.0, key
    assert "velocity(x), one point" in text and "C kernels (sdsrm._native)" in text
    if "numpy_velocity" in res:  # the C kernels ran, with the numpy code as the baseline
        assert "x faster than numpy" in text


def test_pyplot_draws_to_files_only() -> None:
    import matplotlib

    from sdsrm.bench.plots import pyplot

    plt = pyplot()
    assert plt is __import__("matplotlib.pyplot").pyplot
    assert matplotlib.get_backend().lower() == "agg"
