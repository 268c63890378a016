"""Print the reliability figures the test suite measured (build/reliability/*.json, written by
tests/cowtest.record_figure) as the markdown tables of docs/reliability.md.

    .venv/bin/python tools/reliability_report.py > /tmp/figures.md
"""
import glob
import json
import os
import re
import sys

from cow_interfaces.registry import RUN_NODES

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
D = os.path.join(ROOT, "build", "reliability")


def load(name):
    p = os.path.join(D, f"{name}.json")
    if not os.path.exists(p):
        sys.exit(f"{p}: missing; run `make test` first")
    with open(p) as f:
        return json.load(f)


def short(message):
    """The error line with the run's directory (a pytest temporary one) as RUN."""
    return re.sub(r" in (/\S+)/run\.mcap$", " in RUN/run.mcap", message)


def main():
    out = []
    fz = {k: load(f"fuzz_{k}") for k in ("network", "scenario", "array_message", "json_message")}
    out += ["| input | cases | rejected with a one-line error | accepted (valid) | tracebacks |",
            "|---|---|---|---|---|"]
    for k in ("network", "scenario", "array_message", "json_message"):
        n, e = fz[k]["cases"], fz[k]["clear_errors"]
        out.append(f"| {k.replace('_', ' ')} | {n} | {e} | {n - e} | 0 |")
    out.append(f"| **total** | **{sum(v['cases'] for v in fz.values())}** | "
               f"{sum(v['clear_errors'] for v in fz.values())} | | "
               f"**{sum(v['tracebacks'] for v in fz.values())}** |")
    out += ["", "| node | SIGKILL: named after | run exited after | SIGSTOP: named after | "
            "run exited after | message (SIGKILL) |", "|---|---|---|---|---|---|"]
    for node in RUN_NODES:
        k, h = load(f"faults_kill_{node}"), load(f"faults_hang_{node}")
        out.append(f"| {node} | {k['detected_s']:.3f} s | {k['exited_s']:.2f} s | "
                   f"{h['detected_s']:.2f} s | {h['exited_s']:.2f} s | `{short(k['message'])}` |")
    rs = [os.path.basename(p)[7:-5] for p in sorted(glob.glob(os.path.join(D, "resume_*.json")))]
    after = []
    for r in rs:
        c, i = load(f"resume_{r}")["killed_after_checkpoint"]
        after.append(f"{r} in outer iteration {i + 1} of condition {c + 1}")
    out += ["", f"Resume: killed {', '.join(after)}, as soon as the checkpoint before it was on "
                f"disk; every resumed summary.json equal to the uninterrupted one."]
    c = load("concurrency")
    out += ["", f"Concurrency: {c['runs']} runs of `baseline` started at once finished in "
                f"{c['wall_s']:.0f} s on domains {sorted(c['domains'])}, each identical to a run "
                f"alone ({c['alone_wall_s']:.1f} s of run time alone)."]
    s = load("soak")
    a, b = s["rss_kib_at_iteration"]["40"], s["rss_kib_at_iteration"]["190"]
    out += ["", f"Soak: {s['outer_iterations']} outer iterations in {s['wall_s']:.0f} s; RSS "
                f"(MiB) at iteration 40 → 190:"]
    out += ["", "| process | iteration 40 | iteration 190 | growth |", "|---|---|---|---|"]
    for p in sorted(a):
        out.append(f"| {p} | {a[p] / 1024:.1f} | {b[p] / 1024:.1f} | "
                   f"{100 * (b[p] - a[p]) / a[p]:+.2f} % |")
    out.append(f"\nLeaked shared-memory segments: {s['leaked_shm_files']}; processes left: "
               f"{s['processes_left']}.")
    f = load("foreign_publisher")
    out += ["", "Foreign publisher: distinct rejections per node " + ", ".join(
        f"{n} {k}" for n, k in sorted(f["rejections_by_node"].items())) +
        "; the run's result identical to an undisturbed run."]
    print("\n".join(out))


if __name__ == "__main__":
    main()
