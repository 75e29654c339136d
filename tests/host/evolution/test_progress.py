"""The progress display: a redrawn bar on a terminal, plain lines in logs."""

import io

from host.evolution.progress import Progress


class Tty(io.StringIO):
    def isatty(self):
        return True


def test_terminal_gets_a_bar_and_lines():
    s = Tty()
    p = Progress(200, "evolve", stream=s)
    p.update(50, "gen 0")
    assert "\revolve [######..................] 50/200 gen 0" in s.getvalue()
    p.line("gen   0: best 0.1")
    p.close()
    assert "gen   0: best 0.1\n" in s.getvalue()


def test_log_gets_only_lines():
    s = io.StringIO()
    p = Progress(10, "evolve", stream=s)
    p.update(5, "gen 0")
    p.line("gen   0: best 0.1")
    p.close()
    assert s.getvalue() == "gen   0: best 0.1\n"


def test_disabled_is_silent():
    s = Tty()
    p = Progress(10, stream=s, enabled=False)
    p.update(3)
    p.line("x")
    p.close()
    assert s.getvalue() == ""
