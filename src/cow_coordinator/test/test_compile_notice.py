"""The one-off numba compilation is announced (cow_coordinator.run.compile_notice)."""
import io
import os
import time

from cow_coordinator.run import cache_is_stale, compile_notice
from cow_coordinator.scenario import load_scenario


def test_a_missing_or_older_cache_is_stale(tmp_path):
    src = tmp_path / "kern.py"
    src.write_text("x = 1\n")
    assert cache_is_stale(str(src))                         # no __pycache__ at all
    (tmp_path / "__pycache__").mkdir()
    idx = tmp_path / "__pycache__" / "kern.step-10.py311.nbi"
    idx.write_bytes(b"")
    past = time.time() - 100
    os.utime(idx, (past, past))
    assert cache_is_stale(str(src))                         # older than the source
    os.utime(idx, None)
    os.utime(src, (past, past))
    assert not cache_is_stale(str(src))
    dep = tmp_path / "law.py"                               # a file of functions it calls
    dep.write_text("y = 2\n")
    assert cache_is_stale(str(src), [str(dep)])             # edited after the cache was written
    os.utime(dep, (past, past))
    assert not cache_is_stale(str(src), [str(dep)])


def test_a_stale_cache_is_dropped_so_that_numba_compiles_afresh(tmp_path, monkeypatch):
    """numba checks a cached kernel against its own file only: after an edit of the tube law
    it would load the old machine code, so the stale cache files are deleted."""
    import cow_coordinator.run as R

    src, dep = tmp_path / "kern.py", tmp_path / "law.py"
    src.write_text("x = 1\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    files = [cache / "kern.step-10.py311.nbi", cache / "kern.step-10.py311.1.nbc"]
    other = cache / "kern.cpython-311.pyc"
    for f in files + [other]:
        f.write_bytes(b"")
    past = time.time() - 100
    os.utime(src, (past, past))
    dep.write_text("y = 2\n")
    monkeypatch.setattr(R, "KERNELS", (("kern", ("law",), lambda scen: True),))
    monkeypatch.setattr(R, "_origin", lambda m: str(tmp_path / f"{m}.py"))
    assert R.stale_kernels() == ["kern"] and all(f.exists() for f in files)
    assert R.stale_kernels(drop=True) == ["kern"]
    assert not any(f.exists() for f in files) and other.exists()


def test_the_notice_names_the_kernels_a_run_needs(monkeypatch):
    import cow_coordinator.run as R

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    dropped = []
    monkeypatch.setattr(R, "drop_cache", dropped.append)    # not the tree's own cache
    monkeypatch.setattr(R, "cache_is_stale", lambda source, depends=(): True)
    out = io.StringIO()
    segments = load_scenario("baseline", oned={"mode": "segments"})
    line = compile_notice(segments, out)
    assert "oned_kernel" in line and "closed_loop" in line and out.getvalue() == line + "\n"
    assert [os.path.basename(f) for f in dropped] == ["oned_kernel.py", "closed_loop.py"]
    net = compile_notice(load_scenario("baseline"), io.StringIO())     # the default: network
    assert "network_kernel" in net and "oned_kernel" in net      # the network's and its parts'
    zerod = load_scenario("baseline", oned={"enabled": False}, heart={"mode": "prescribed"})
    assert compile_notice(zerod, io.StringIO()) is None     # nothing to compile
    monkeypatch.setattr(R, "cache_is_stale", lambda source, depends=(): False)
    assert compile_notice(load_scenario("baseline"), io.StringIO()) is None
    # a quiet run (no stream) writes nothing but still drops a stale cache: numba would load
    # the machine code of an older callee (the network kernel inlines the 1D one's sweep)
    monkeypatch.setattr(R, "cache_is_stale", lambda source, depends=(): True)
    dropped.clear()
    assert compile_notice(load_scenario("baseline", oned={"mode": "network"}), None) is None
    assert "network_kernel.py" in [os.path.basename(f) for f in dropped]


def test_make_test_compiles_every_stale_kernel_once(monkeypatch):
    """`python -m cow_coordinator.warm` (make test's first step) compiles the kernels of every
    model part when their cache is stale — a 1D cycle, the coupled network's steps and a
    closed-loop heart cycle — and does
    nothing when it is current."""
    import cow_coordinator.run as R
    from cow_coordinator import warm

    calls = []
    monkeypatch.setattr(R, "drop_cache", lambda source: calls.append(os.path.basename(source)))

    class Heart:
        def cycle(self):
            calls.append("cycle")

    monkeypatch.setattr("cow_network.oned.warm_up", lambda: calls.append("oned"))
    monkeypatch.setattr("cow_network.oned_network.warm_up", lambda: calls.append("network"))
    monkeypatch.setattr("cow_heart.build.build_heart",
                        lambda p, n: calls.append(("heart", p["mode"], n)) or Heart())
    monkeypatch.setattr(R, "cache_is_stale", lambda source, depends=(): True)
    assert warm.warm() == ["cow_network.oned_kernel", "cow_network.network_kernel",
                           "cow_heart.closed_loop"]
    assert calls == ["oned_kernel.py", "network_kernel.py", "closed_loop.py", "oned", "network",
                     ("heart", "model", 100), "cycle"]
    calls.clear()
    monkeypatch.setattr(R, "cache_is_stale", lambda source, depends=(): False)
    assert warm.warm() == [] and calls == []
