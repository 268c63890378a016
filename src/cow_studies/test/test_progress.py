"""The progress display of `cow reproduce` (issue 6): an overall bar with ETA and a bar for the
running step, estimated from the runs finished so far."""
import io

from cow_studies.reproduce import Progress


class Tty(io.StringIO):
    def isatty(self):
        return True


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def last_frame(stream):
    return stream.getvalue().split("\r")[-1]


def test_step_bar_follows_the_median_finished_run_and_overall_eta():
    clock, out = Clock(), Tty()
    p = Progress(4, out, clock)
    p.start("baseline")
    clock.t = 3.0
    p.line("baseline", "outer 1 J=0.2")
    assert "baseline    3 s" in last_frame(out)          # nothing finished: elapsed only
    clock.t = 10.0
    p.finished("baseline", 10.0)
    assert "1/4 runs" in out.getvalue() and "ETA   30 s" in out.getvalue()
    p.start("fetal_pca")
    clock.t = 15.0                                        # 5 s of an expected 10 s
    p.line("fetal_pca", "outer 2 J=0.01")
    frame = last_frame(out)
    assert "fetal_pca [" + "#" * 15 + "." * 15 + "] ~ 50 %" in frame
    assert "outer 2 J=0.01" in frame and "1/4 runs" in frame
    clock.t = 40.0                                        # overdue: held below 100 %
    p.line("fetal_pca", "outer 5")
    assert "~ 99 %" in last_frame(out)
    p.finished("fetal_pca", 30.0)
    p.start("sweep", runs=None)                          # length not known: elapsed only
    clock.t = 52.0
    p.line("sweep", "level 20")
    assert "sweep   12 s" in last_frame(out)
    p.start("sweep2", runs=2)                            # two runs of median 20 s
    clock.t = 62.0
    p.line("sweep2", "level 0")
    assert "~ 25 %" in last_frame(out)


def test_without_a_terminal_one_line_per_finished_step():
    clock, out = Clock(), io.StringIO()
    p = Progress(2, out, clock)
    p.start("baseline")
    p.line("baseline", "outer 1")
    clock.t = 6.0
    p.finished("baseline", 6.0)
    text = out.getvalue()
    assert "\r" not in text and text.count("\n") == 1
    assert "baseline done in 6 s" in text and "1/2 runs" in text
