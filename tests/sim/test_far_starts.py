"""Desired paths from starts beside the stacking demonstrations (``sdsrm-sim far-starts``, a slice)."""

from __future__ import annotations

from app.sim.far_starts import format_far_starts, measure_far_starts
from sdsrm.skill import SPEED_LIMIT_FACTOR


def test_speed_limit_tames_the_fast_paths_and_keeps_convergence() -> None:
    demo_speed, (free, limited) = measure_far_starts(offset_m=0.3, n_starts=6, seed=0, duration_s=8.0)
    # Without the limit, some of these starts give desired paths far faster than demonstrated.
    assert free.n_fast >= 1 and free.peak_speed_max > 3.0 * demo_speed
    assert limited.n_fast == 0
    assert limited.peak_speed_max <= SPEED_LIMIT_FACTOR * demo_speed * (1 + 1e-6)
    assert limited.peak_speed_median == free.peak_speed_median  # typical paths are not touched
    assert limited.final_error_max_m < 1e-3 and limited.final_error_max_rad < 1e-3
    text = format_far_starts(0.3, demo_speed, [free, limited])
    assert "no limit" in text and f"limit {SPEED_LIMIT_FACTOR:g}x" in text
