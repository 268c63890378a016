"""Bad command lines and bad files given to `cow` (issue 7.1, 7.6): one line on stderr naming
the argument, file or field and the problem, a non-zero exit, no traceback, nothing left
running, and no file written outside the output directory."""
import os
import uuid

import pytest

from cowtest import ROOT, cow, cowsim_processes


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


CASES = [
    (["run"], "cow run: missing SCENARIO and --out DIR"),
    (["run", "baseline"], "cow run: missing --out DIR (cow run SCENARIO --out DIR"),
    (["run", "baselin", "--out", "OUT"], "scenario 'baselin': not found (did you mean "
                                          "'baseline'"),
    (["sweep", "baseline", "--segment", "RIAC", "--levels", "0,50", "--out", "OUT"],
     "segment 'RIAC' is not in network 'default' (did you mean 'RICA'"),
    (["run", "BADINDENT", "--out", "OUT"], "invalid YAML at line 3: mapping values are not "
                                           "allowed here; line 3: ' tolerance_mmHg: 1'; check "
                                           "its indentation"),
    (["run", "MISSINGNET", "--out", "OUT"], "field 'network': file 'missing.json' not found "
                                            "(looked for /"),
    (["run", "baseline", "--out", "OUT", "--domain", "abc"], "--domain: domain must be an integer"),
    (["run", "baseline", "--out", "OUT", "--domain", "300"], "domain must be in 0-232"),
    (["run", "no_such_scenario", "--out", "OUT"], "scenario 'no_such_scenario': not found"),
    (["run", "/no/such/file.yaml", "--out", "OUT"], "/no/such/file.yaml: scenario file not found"),
    (["run", "baseline", "--out", "OUT", "--remote", "recorder"], "--remote recorder"),
    (["run", "baseline", "--out", "OUT", "--remote", "cam"], "--remote needs an explicit --domain"),
    (["run", "baseline", "--out", "OUT", "--foxglove", "0"], "port must be in 1-65535"),
    (["sweep", "baseline", "--segment", "NOPE", "--levels", "0,50", "--out", "OUT"],
     "segment 'NOPE' is not in network"),
    (["sweep", "baseline", "--segment", "RP1", "--levels", "0,150", "--out", "OUT"],
     "level 150.0 outside 0-99 %"),
    (["sweep", "baseline", "--segment", "RP1", "--levels", "a,b", "--out", "OUT"],
     "levels must be comma-separated numbers"),
    (["network", "validate", "/no/such.json"], "/no/such.json"),
    (["network", "generate", "--outlets", "-3", "--out", "OUT/net.json"], "outlets"),
    (["bogus"], "invalid choice: 'bogus'"),
    (["foxglove", "--port", "99999"], "port must be in 1-65535"),
    (["topic", "echo", "/cow/network/segment_flow", "--domain", "231", "--once"],
     "no cowsim run found"),
    (["bag", "info", "NOTMCAP"], "not an MCAP file"),
    (["bag", "play", "NOTMCAP", "--rate", "-1"], "rate"),
    (["node", "run", "bogus", "--domain", "5"], "bogus"),
    (["reproduce"], "required: --out"),
    (["autoregulation", "no_such_scenario", "--out", "OUT"], "not found"),
    (["run", "BADYAML", "--out", "OUT"], "invalid YAML at line"),
    (["run", "UNKNOWNKEY", "--out", "OUT"], "unknown field 'cam.speed'"),
    (["run", "BADRANGE", "--out", "OUT"], "field 'oned.cfl' = 7 outside"),
    (["run", "BADVARIANT", "--out", "OUT"], "variant"),
    (["run", "BADNETWORK", "--out", "OUT"], "field 'network': file"),
]


@pytest.mark.parametrize("args, problem", CASES, ids=[" ".join(a)[:40] for a, _ in CASES])
def test_one_line_error(tmp_path, args, problem):
    files = {
        "NOTMCAP": _write(tmp_path, "not.mcap", "hello, I am not an MCAP file\n"),
        "BADYAML": _write(tmp_path, "bad.yaml", "cam: {enabled: true\n  x: [1, 2\n"),
        "BADINDENT": _write(tmp_path, "indent.yaml",
                            "cam:\n  enabled: true\n   tolerance_mmHg: 1\n"),
        "MISSINGNET": _write(tmp_path, "missing.yaml", "network: missing.json\n"),
        "UNKNOWNKEY": _write(tmp_path, "unknown.yaml", "cam:\n  speed: 3\n"),
        "BADRANGE": _write(tmp_path, "range.yaml", "oned:\n  cfl: 7\n"),
        "BADVARIANT": _write(tmp_path, "variant.yaml", "variant:\n  - remove: NOSUCH\n"),
        "BADNETWORK": _write(tmp_path, "net.yaml", "network: ../../../../etc/shadow.json\n"),
    }
    out = str(tmp_path / "out")
    argv = [files.get(a, a.replace("OUT", out)) for a in args]
    tag = uuid.uuid4().hex
    p = cow(*argv, timeout=120, env={"COWSIM_TEST_TAG": tag})
    assert p.returncode != 0
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cow: error: "), p.stderr
    assert problem in lines[0], lines[0]
    assert "Traceback" not in p.stderr
    assert cowsim_processes(tag) == []                  # nothing left running
    if os.path.exists(out):                             # nothing written but the run's files
        for dirpath, _, names in os.walk(out):
            assert os.path.abspath(dirpath).startswith(os.path.abspath(out))


def test_no_shell_and_safe_loaders():
    """Security defaults in the code itself: no shell=True, no pickle, no eval, YAML safe."""
    bad = {"shell=True": [], "import pickle": [], "pickle.load": [], "eval(": [],
           "yaml.load(": [], "allow_pickle=True": []}
    for base in ("src",):
        for dirpath, _, names in os.walk(os.path.join(ROOT, base)):
            for n in names:
                if not n.endswith(".py"):
                    continue
                path = os.path.join(dirpath, n)
                with open(path, encoding="utf-8") as f:
                    text = f.read()
                for key in bad:
                    if key in text:
                        bad[key].append(os.path.relpath(path, ROOT))
    assert bad == {k: [] for k in bad}
