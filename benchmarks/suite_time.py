"""The test suite's time from a clean clone (issue 15: `make test` under ~10 minutes on this
2-core machine): clone the repository's HEAD into a scratch directory, run `make test` there
(the venv from requirements.lock, the one-off numba compilation, the suite) and write what it
took to benchmarks/results/suite.json.

    python3 benchmarks/suite_time.py [--keep]

Exit code: make test's. The clone is removed unless --keep is given."""
from __future__ import annotations

import datetime
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "benchmarks", "results", "suite.json")


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def pytest_summary(text: str) -> dict:
    """{"passed": N, "failed": N, …, "pytest_s": seconds} from pytest's summary line (the last
    "=== … in N s ===" line of the log: make may print its own error after it)."""
    found = [m for m in (re.match(r"=+ (.*?) in ([\d.]+)s", line) for line in text.splitlines())
             if m]
    if not found:
        return {}
    m = found[-1]
    out = {"pytest_s": float(m[2])}
    for count, word in re.findall(r"(\d+) (\w+)", m[1]):
        out[word] = int(count)
    return out


def main(argv=None) -> int:
    keep = "--keep" in (argv if argv is not None else sys.argv[1:])
    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "HEAD"], capture_output=True,
                            text=True, check=True).stdout.strip()
    scratch = tempfile.mkdtemp(prefix="cowsim-suite-")
    clone = os.path.join(scratch, "cowsim")
    subprocess.run(["git", "clone", "-q", ROOT, clone], check=True)
    sys.stderr.write(f"suite_time: make test in a clean clone of {commit[:10]} ({clone})\n")
    t0 = time.monotonic()
    with open(os.path.join(scratch, "make-test.log"), "w") as log:
        proc = subprocess.run(["make", "test"], cwd=clone, stdout=log, stderr=subprocess.STDOUT)
    total = time.monotonic() - t0
    with open(os.path.join(scratch, "make-test.log")) as f:
        text = f.read()
    doc = {"commit": commit, "date_utc": datetime.datetime.now(datetime.timezone.utc)
           .strftime("%Y-%m-%d %H:%M UTC"), "cpu": cpu_model(), "cores": os.cpu_count(),
           "make_test_s": round(total, 1), "exit_code": proc.returncode,
           **pytest_summary(text)}
    with open(OUT, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    sys.stderr.write(f"suite_time: {json.dumps(doc)}\nsuite_time: wrote {OUT}\n")
    if keep:
        sys.stderr.write(f"suite_time: kept {scratch}\n")
    else:
        shutil.rmtree(scratch, ignore_errors=True)
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main())
