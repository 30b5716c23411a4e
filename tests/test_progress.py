"""The progress bar: silent for short work, drawn for long work, never on a pipe unless asked."""

import io

from wmrdyn.engine._progress import Progress


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_draws_after_the_delay_and_finishes_the_line():
    out = Terminal()
    bar = Progress(100, None, delay=0.0, stream=out)
    bar.update(50)
    bar.close()
    text = out.getvalue()
    assert "50.0%" in text and "100.0%" in text and text.endswith("\n")


def test_silent_on_a_pipe_and_for_short_work():
    pipe = io.StringIO()
    bar = Progress(100, None, delay=0.0, stream=pipe)
    bar.update(50)
    bar.close()
    assert pipe.getvalue() == ""
    term = Terminal()
    bar = Progress(100, True, delay=60.0, stream=term)
    bar.update(50)
    bar.close()
    assert term.getvalue() == ""
