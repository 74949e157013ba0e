"""The progress display: a rich bar on a terminal, silence in a log, exact counts from many threads."""

from __future__ import annotations

import io
import threading

from simharness.cli.progress import Progress


class Terminal(io.StringIO):
    """A text stream that says it is a terminal, as stderr does in an interactive shell."""

    def isatty(self) -> bool:
        return True


def test_a_log_gets_no_bar_and_no_lines():
    log = io.StringIO()
    tick = Progress("render", 40, stream=log)
    for _ in range(40):
        tick()
    assert tick.done == 40 and not tick.tty
    assert log.getvalue() == ""


def test_a_terminal_gets_the_finished_bar_with_its_count():
    term = Terminal()
    tick = Progress("polling", 12, stream=term)
    tick(5)
    tick(7)
    text = term.getvalue()
    assert tick.tty and tick.done == 12
    assert "polling" in text and "12/12" in text and "100%" in text
    assert "\n" in text.rpartition("12/12")[2]  # the finished bar keeps its line; what follows starts on a new one


def test_counts_are_exact_from_many_threads_and_stop_at_the_total():
    term = Terminal()
    tick = Progress("direct", 1000, stream=term)
    workers = [threading.Thread(target=lambda: [tick() for _ in range(300)]) for _ in range(4)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    assert tick.done == 1000  # 1200 steps reported, the total is the most
    assert "1000/1000" in term.getvalue()


def test_an_empty_stage_counts_one_step():
    tick = Progress("queries", 0, stream=io.StringIO())
    tick()
    assert (tick.total, tick.done) == (1, 1)
