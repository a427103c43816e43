"""benchmarks.cpu_share: the cores' time between two readings of /proc/stat, by what it went to."""

from __future__ import annotations

from pathlib import Path

import pytest

from benchmarks.cpu_share import FIELDS, cpu_shares, cpu_times


def test_shares_of_two_readings() -> None:
    # user nice system idle iowait irq softirq steal: 100 ticks spent, 30 busy, 10 stolen
    before = (1000, 5, 200, 9000, 10, 0, 3, 50)
    after = (1020, 5, 207, 9058, 12, 1, 5, 60)
    shares = cpu_shares(before, after)
    assert shares == pytest.approx({"busy": 0.30, "steal": 0.10, "idle": 0.60}, rel=1e-12)
    assert sum(shares.values()) == pytest.approx(1.0, rel=1e-12)


def test_no_reading_or_no_time_gives_none() -> None:
    reading = tuple(range(len(FIELDS)))
    assert cpu_shares(None, reading) is None
    assert cpu_shares(reading, None) is None
    assert cpu_shares(reading, reading) is None


def test_reading_a_stat_file(tmp_path: Path) -> None:
    stat = tmp_path / "stat"
    stat.write_text("cpu  104310 0 28743 245000 246 0 238 10218 0 0\ncpu0 1 2 3 4 5 6 7 8 0 0\n")
    assert cpu_times(stat) == (104310, 0, 28743, 245000, 246, 0, 238, 10218)
    stat.write_text("intr 5 6\n")
    assert cpu_times(stat) is None
    assert cpu_times(tmp_path / "missing") is None


@pytest.mark.skipif(not Path("/proc/stat").exists(), reason="Linux's /proc/stat")
def test_the_machine_s_counters_only_grow() -> None:
    first = cpu_times()
    second = cpu_times()
    assert first is not None and second is not None and len(first) == len(FIELDS)
    assert all(b >= a for a, b in zip(first, second, strict=True))
