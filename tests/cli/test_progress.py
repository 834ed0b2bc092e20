"""The one progress display: labelled steps, fractional progress with an ETA, quiet mode."""

from __future__ import annotations

import io

from piezoscan.cli.progress import Progress


def test_labelled_steps_count_up_to_the_total_one_line_each_off_a_terminal():
    out = io.StringIO()
    bar = Progress(3, stream=out)
    for label in ("open loop", "square", "figures"):
        bar.advance(label)
    bar.close()
    lines = out.getvalue().splitlines()
    assert len(lines) == 3
    assert lines[0].startswith("[--------------------] 1/3 open loop (")
    assert " 3/3 figures (" in lines[2]
    assert lines[2].startswith("[" + "#" * 13 + "-" * 7 + "]")  # 2 of 3 steps done


def test_fraction_is_shown_every_tenth_with_the_work_done_and_an_eta():
    out = io.StringIO()
    bar = Progress(name="scan", work=20.0, unit="s stage time", stream=out)
    for done in range(0, 101):
        bar(done, 100)
    lines = out.getvalue().splitlines()
    assert len(lines) == 11  # 0 %, 10 %, ..., 100 %
    assert lines[5].startswith("scan [" + "#" * 15 + "-" * 15 + "]  50% 10.0/20.0 s stage time,")
    assert "ETA" in lines[5]
    assert lines[-1].startswith("scan [" + "#" * 30 + "] 100% 20.0/20.0 s stage time,")
    assert "ETA" not in lines[-1]


def test_disabled_display_writes_nothing():
    out = io.StringIO()
    bar = Progress(2, enabled=False, stream=out)
    bar.advance("a")
    bar(1, 2)
    bar(2, 2)
    bar.close()
    assert out.getvalue() == ""
