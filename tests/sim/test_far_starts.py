"""Desired paths from starts beside the stacking demonstrations (``sdsrm-sim far-starts``, a slice)."""

from __future__ import annotations

from app.experiments.far_starts import format_far_starts, measure_far_starts
from sdsrm.skill import MOTION_OPTIONS, SPEED_LIMIT_FACTOR

FLOOR_ONLY = {"gate_floor": 0.003, "background_weight": 0.0}


def test_t_gates_and_the_speed_limit_tame_the_fast_paths_and_keep_convergence() -> None:
    settings = [
        ("floor only", FLOOR_ONLY, None),
        ("floor only, limited", FLOOR_ONLY, SPEED_LIMIT_FACTOR),
        ("skill default", dict(MOTION_OPTIONS), SPEED_LIMIT_FACTOR),
    ]
    demo_speed, demo_w, (floor, limited, default) = measure_far_starts(
        offset_m=0.3, angle_rad=0.5, n_starts=6, seed=0, duration_s=8.0, settings=settings
    )
    # Gaussian gates: some of these starts give desired paths far faster than demonstrated.
    assert floor.n_fast >= 1 and floor.peak_speed_max > 3.0 * demo_speed
    # The limit caps them, and leaves the typical path alone.
    assert limited.peak_speed_max <= SPEED_LIMIT_FACTOR * demo_speed * (1 + 1e-6)
    assert limited.peak_angular_max <= SPEED_LIMIT_FACTOR * demo_w * (1 + 1e-6)
    assert limited.peak_speed_median == floor.peak_speed_median
    # t gates keep the map itself smooth there, at the same demo error.
    assert default.n_fast == 0 and default.peak_speed_max <= SPEED_LIMIT_FACTOR * demo_speed * (1 + 1e-6)
    assert default.peak_angular_max <= SPEED_LIMIT_FACTOR * demo_w * (1 + 1e-6)
    assert default.rmse_m < 1.05 * floor.rmse_m
    assert default.moved_step_max_m < 0.01
    for row in (floor, limited, default):
        assert row.final_error_max_m < 1e-3 and row.final_error_max_rad < 1e-3
    text = format_far_starts(0.3, 0.5, demo_speed, demo_w, [floor, limited, default])
    assert "floor only, limited" in text and "6 starts 0.3 m and 0.5 rad" in text


def test_cli_passes_its_options_and_rejects_bad_ones(monkeypatch, capsys) -> None:
    import pytest

    import app.experiments.far_starts as far
    from app.experiments.cli import main

    seen = {}

    def fake(offset_m, angle_rad, n_starts, seed):
        seen.update(offset_m=offset_m, angle_rad=angle_rad, n_starts=n_starts, seed=seed)
        return 0.2, 0.5, []

    monkeypatch.setattr(far, "measure_far_starts", fake)
    with pytest.raises(SystemExit) as done:
        main(["far-starts", "--offset", "0.2", "--angle", "0.7", "--starts", "3", "--seed", "5"])
    assert done.value.code == 0
    assert seen == {"offset_m": 0.2, "angle_rad": 0.7, "n_starts": 3, "seed": 5}
    assert "0 starts 0.2 m and 0.7 rad" in capsys.readouterr().out
    for bad in (["--offset", "-1"], ["--angle", "3.2"], ["--starts", "0"]):
        with pytest.raises(SystemExit) as done:
            main(["far-starts", *bad])
        assert done.value.code == 2
