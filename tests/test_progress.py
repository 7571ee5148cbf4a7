"""Progress in a log: whole lines, one at the start, about one per tenth of
the batch and one at the end; a terminal gets tqdm's bar."""

import io

from drake_ivc.batch.progress import LogProgress, progress


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_log_gets_a_line_per_tenth_and_no_carriage_returns():
    log = io.StringIO()
    bar = progress(total=200, initial=20, desc="basin 14x14", stream=log)
    assert isinstance(bar, LogProgress)
    for _ in range(180):
        bar.update(1)
    bar.close()
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue()
    assert lines[0] == "basin 14x14: 20/200 done before, 180 to run"
    assert lines[-1].startswith("basin 14x14: 200/200 in ")
    # 20 runs a line: at 40, 60, ..., 180 (8 lines) between the two.
    assert [line.split()[2] for line in lines[1:-1]] == [f"{k}/200" for k in range(40, 200, 20)]


def test_a_terminal_gets_a_bar():
    terminal = _Terminal()
    bar = progress(total=10, initial=0, desc="runs", stream=terminal)
    assert not isinstance(bar, LogProgress)
    bar.update(10)
    bar.close()
    assert "\r" in terminal.getvalue() and "10/10" in terminal.getvalue()
