"""The master against broken and hostile FMUs and system files: each case
is refused with a message saying what is wrong, nothing outside a package
is read, and the rows computed so far are kept, also when an FMU kills
the process."""

import csv
import os
import shutil
import signal
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from conftest import REPO, fmu_path, ssp_path
from test_master import COUNTER, MASTER, SSD_HEAD, master, read_csv, rebuilt

NAN_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="nan" guid="{nan}">
  <CoSimulation modelIdentifier="{identifier}" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/></Outputs></ModelStructure>
</fmiModelDescription>
"""


def c_fmu(tmp_path, name="nan", identifier="nan", library=None):
    """An FMU of tests/c/nan_fmu.c, whose y is NaN (with fmi2OK) from its 30th step."""
    so = tmp_path / f"{name}.so"
    subprocess.run(["cc", "-shared", "-fPIC", "-O1", "-o", str(so), str(REPO / "tests" / "c" / "nan_fmu.c")], check=True)
    path = tmp_path / f"{name}.fmu"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", NAN_MD.replace("{identifier}", identifier))
        z.writestr(library or f"binaries/linux64/{identifier}.so", so.read_bytes())
    return path


def test_a_nan_output_stops_the_run_naming_instance_variable_and_time(tmp_path):
    fmu = c_fmu(tmp_path)
    out = tmp_path / "nan.csv"
    result = master("run", fmu, "--step", 0.01, "--output", out, check=False)
    assert result.returncode == 1
    assert "nan" in result.stderr and '"y"' in result.stderr and "t = 0.3" in result.stderr, result.stderr
    assert len(read_csv(out)["time"]) == 30, "the rows before the NaN are kept"
    allowed = master("run", fmu, "--step", 0.01, "--output", out, "--allow-nonfinite")
    assert allowed.returncode == 0 and np.isnan(read_csv(out)["nan.y"][-1])


def test_a_model_identifier_that_leaves_the_fmu_is_refused(tmp_path):
    for identifier in ["/tmp/evil", "../../evil", ".."]:
        fmu = c_fmu(tmp_path, "escape", identifier, library="binaries/linux64/x.so")
        result = master("run", fmu, check=False)
        assert result.returncode != 0 and "not a plain file name" in result.stderr, (identifier, result.stderr)


def test_a_truncated_library_is_refused_before_it_is_loaded(tmp_path):
    data = (REPO / "target" / "release" / "libvalve_fmu.so").read_bytes()
    for cut in [len(data) // 2, 5000, 100]:
        broken = rebuilt(tmp_path, f"cut{cut}.fmu", lambda i, d: [(i, d[:cut] if i.filename.endswith(".so") else d)])
        result = master("run", broken, check=False)
        assert result.returncode == 1 and "not a loadable linux64 library" in result.stderr, result.stderr


# Starts its arguments and writes their peak RSS [KiB] into the file named
# first. A child's ru_maxrss counts the image it was forked from, so the
# master is started from this small interpreter, not from pytest's.
PEAK_RSS = """import os, sys
pid = os.posix_spawn(sys.argv[2], sys.argv[2:], os.environ)
_, status, usage = os.wait4(pid, 0)
open(sys.argv[1], "w").write(str(usage.ru_maxrss))
sys.exit(os.waitstatus_to_exitcode(status))
"""


def run_limited(args, limit, tmp_path):
    """Runs the master with an unpack limit; its result and its peak RSS [KiB]."""
    env = dict(os.environ, MASTER_UNPACKED_LIMIT=str(limit), XDG_CACHE_HOME=str(tmp_path / "cache"))
    peak = tmp_path / "peak.txt"
    out = subprocess.run([sys.executable, "-c", PEAK_RSS, str(peak), str(MASTER), *map(str, args)], capture_output=True,
                         text=True, env=env, timeout=120)
    return out, int(peak.read_text())


def test_a_zip_bomb_is_refused_as_it_streams_and_the_limit_covers_nested_archives(tmp_path):
    bomb = tmp_path / "bomb.fmu"
    with zipfile.ZipFile(fmu_path("valve")) as src, zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            dst.writestr(info, src.read(info))
        with dst.open("resources/zeros.bin", "w") as f:
            block = bytes(1 << 20)
            for _ in range(400):
                f.write(block)
    assert bomb.stat().st_size < 5 << 20
    out, peak_kib = run_limited(["run", bomb, "--output", tmp_path / "b.csv"], 300 << 20, tmp_path)
    assert out.returncode == 1 and "more than the limit" in out.stderr, out.stderr
    assert peak_kib < 150 << 10, f"peak memory {peak_kib} KiB while refusing a 400 MiB entry"
    # Two FMUs of 60 % of the limit each: each fits alone, the system does not.
    valve_size = sum(i.file_size for i in zipfile.ZipFile(fmu_path("valve")).infolist())
    ssd = SSD_HEAD.replace("counter.fmu", "valve.fmu").replace('<ssd:ParameterBindings><ssd:ParameterBinding source="first.ssv"/></ssd:ParameterBindings>', "")
    ssd = ssd.replace('name="second" source="valve.fmu"', 'name="second" source="valve2.fmu"')
    (tmp_path / "nested").mkdir()
    shutil.copy(fmu_path("valve"), tmp_path / "nested" / "valve.fmu")
    shutil.copy(fmu_path("valve"), tmp_path / "nested" / "valve2.fmu")
    (tmp_path / "nested" / "two.ssd").write_text(ssd + "</ssd:System></ssd:SystemStructureDescription>")
    alone, _ = run_limited(["run", fmu_path("valve"), "--stop-time", 0.01, "--output", tmp_path / "a.csv"], int(valve_size * 1.6), tmp_path)
    assert alone.returncode == 0, alone.stderr
    both, _ = run_limited(["run", tmp_path / "nested" / "two.ssd", "--stop-time", 0.01, "--output", tmp_path / "n.csv"],
                          int(valve_size * 1.6), tmp_path)
    assert both.returncode == 1 and "for the whole system" in both.stderr, both.stderr


def test_time_bounds_must_be_finite_and_give_a_step(tmp_path):
    for args, words in [(["--stop-time", "inf"], "finite"), (["--step", "1e300", "--stop-time", "0.05"], "no step"),
                        (["--step", "nan"], "finite")]:
        result = master("run", ssp_path("rig"), *args, "--output", tmp_path / "t.csv", check=False)
        assert result.returncode != 0 and words in result.stderr, (args, result.stderr)


def test_ssd_bindings_and_structure_are_checked_with_their_location(tmp_path):
    shutil.copy(COUNTER, tmp_path / "counter.fmu")
    close = "</ssd:Elements></ssd:System></ssd:SystemStructureDescription>"
    head = SSD_HEAD.replace('<ssd:ParameterBindings><ssd:ParameterBinding source="first.ssv"/></ssd:ParameterBindings>', "")
    head = head[:head.index("</ssd:Elements>")]

    def binding(kind, value):
        return (f'<ssd:Component name="third" source="counter.fmu"><ssd:ParameterBindings><ssd:ParameterBinding>'
                f'<ssd:ParameterValues><ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
                f'version="1.0" name="p"><ssv:Parameters><ssv:Parameter name="fail_at"><ssv:{kind} value="{value}"/>'
                f'</ssv:Parameter></ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>'
                f'</ssd:ParameterBindings></ssd:Component>')

    connections = "</ssd:Elements><ssd:Connections>{}</ssd:Connections></ssd:System></ssd:SystemStructureDescription>"
    cases = {
        "bad_real": (head + binding("Real", "soon") + close, "not a valid Real"),
        "wrong_kind": (head + binding("Boolean", "maybe") + close, "bound as Boolean but the FMU declares it Real"),
        "duplicate": (head + '<ssd:Component name="first" source="counter.fmu"/>' + close, 'two components are named "first"'),
        "outside": (head.replace('source="counter.fmu"', 'source="/etc/passwd"', 1) + close, "leaves the system's folder"),
        "fed_twice": (head + connections.format(
            '<ssd:Connection startElement="first" startConnector="y" endElement="second" endConnector="u"/>'
            '<ssd:Connection startElement="second" startConnector="y" endElement="second" endConnector="u"/>'),
            "already fed"),
        "missing_connector": (head + connections.format(
            '<ssd:Connection startElement="first" startConnector="nothing" endElement="second" endConnector="u"/>'),
            'no variable "nothing"'),
        "corrupt_connection": (head + connections.format('<ssd:Connection startElement="first" endElement="second"/>'),
                               "lacks startConnector"),
        "unknown_element": (head + "<ssd:Whatever/>" + close, "unknown SSP element <Whatever>"),
    }
    for name, (text, words) in cases.items():
        (tmp_path / f"{name}.ssd").write_text(text)
        result = master("run", tmp_path / f"{name}.ssd", "--output", tmp_path / "x.csv", check=False)
        assert result.returncode != 0 and words in result.stderr, (name, result.stderr)


def rows_of(path):
    lines = path.read_text().split("\n")
    assert lines[-1] == "", "the file ends with a whole row"
    width = len(lines[0].split(","))
    assert all(len(line.split(",")) == width for line in lines[1:-1]), "no cut row"
    return len(lines) - 2


def test_a_crash_in_an_fmu_loses_at_most_one_block_of_rows_and_leaves_no_temp_folder(tmp_path):
    cache = tmp_path / "cache"
    env = dict(os.environ, XDG_CACHE_HOME=str(cache))
    for n in [100, 1000, 9000]:
        out = tmp_path / f"crash{n}.csv"
        result = subprocess.run([str(MASTER), "run", str(COUNTER), "--step", "1e-3", "--stop-time", "20",
                                 "--param", f"counter.crash_at={n * 1e-3}", "--output", str(out)],
                                capture_output=True, text=True, env=env, timeout=120)
        assert result.returncode == -signal.SIGSEGV, result
        rows = rows_of(out)
        # Rows for t = 0 .. (n-1) ms are complete when step n crashes.
        assert n - 256 <= rows <= n, (n, rows)
    leftovers = [p for p in (cache / "fmimaster" / "unpacked").iterdir() if p.name.startswith(".tmp")]
    assert not leftovers


def test_a_hanging_fmu_ends_the_run_after_the_step_timeout_with_every_row(tmp_path):
    out = tmp_path / "hang.csv"
    result = subprocess.run([str(MASTER), "run", str(COUNTER), "--step", "1e-3", "--stop-time", "5", "--param",
                             "counter.hang_at=0.5", "--step-timeout", "0.5", "--output", str(out)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert "counter" in result.stderr and "t = 0.5 " in result.stderr and "--step-timeout" in result.stderr, result.stderr
    assert rows_of(out) == 501, "every completed step's row is written (t = 0 to 0.5)"


def run_counter(tmp_path, out, *args):
    return subprocess.run([str(MASTER), "run", str(COUNTER), "--step", "1e-3", "--stop-time", "20", "--output", str(out),
                           *map(str, args)], capture_output=True, text=True, timeout=120)


def test_isolate_keeps_every_completed_row_when_an_fmu_crashes_or_aborts(tmp_path):
    for n in [1, 100, 1000, 9000]:
        for parameter, words in [("crash_at", "Segmentation fault"), ("abort_at", "Aborted")]:
            out = tmp_path / f"{parameter}{n}.csv"
            result = run_counter(tmp_path, out, "--param", f"counter.{parameter}={n * 1e-3}", "--isolate")
            assert result.returncode == 1, result
            # The step from t = n ms is the one that dies: rows t = 0 .. n ms are complete.
            assert rows_of(out) == n + 1, (parameter, n, rows_of(out))
            assert f"counter: fmi2DoStep from t = {n * 1e-3:g}" in result.stderr and words in result.stderr, result.stderr


def test_isolate_ends_a_hanging_fmu_after_the_step_timeout_with_every_row(tmp_path):
    out = tmp_path / "hang.csv"
    result = run_counter(tmp_path, out, "--param", "counter.hang_at=0.5", "--step-timeout", "0.3", "--isolate")
    assert result.returncode == 1
    assert "counter: fmi2DoStep from t = 0.5 had not returned after" in result.stderr, result.stderr
    assert rows_of(out) == 501


def test_isolate_changes_no_result(tmp_path):
    for extension in ["csv", "mat"]:
        plain, isolated = tmp_path / f"plain.{extension}", tmp_path / f"isolated.{extension}"
        args = [ssp_path("rig"), "--stop-time", "0.5", "--record", "cylinder.*", "--output-interval", "1e-3"]
        master("run", *args, "--output", plain)
        master("run", *args, "--output", isolated, "--isolate", "--threads", "2")
        assert plain.read_bytes() == isolated.read_bytes(), extension


STUDY_OF_CRASHES = """system = "{counter}"
stop_time = 1.0
step = 1e-3
[[metric]]
name = "y_final"
kind = "final"
signal = "counter.y"
"""


def test_an_isolated_study_records_crashed_and_hung_cases_and_runs_the_rest(tmp_path):
    cases = [("crash_at", 0.3), ("abort_at", 0.2), ("hang_at", 0.4), ("fail_at", 0.4), ("stop_at", 0.5), ("stop_at", 2.0)]
    text = STUDY_OF_CRASHES.format(counter=COUNTER)
    for name, value in cases:
        text += "[[case]]\n" + "".join(f'"counter.{n}" = {value if n == name else 1e9}\n'
                                       for n in ["crash_at", "abort_at", "hang_at", "fail_at", "stop_at"])
    study = tmp_path / "crashes.toml"
    study.write_text(text)
    result = subprocess.run([str(MASTER), "study", str(study), "--out", str(tmp_path / "out"), "--jobs", "2", "--isolate",
                             "--step-timeout", "0.5"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 1, result
    with open(tmp_path / "out" / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["status"] for r in rows] == ["failed"] * 4 + ["ok"] * 2
    assert "counter: fmi2DoStep from t = 0.3 killed the isolated process (signal 11, Segmentation fault)" == rows[0]["error"]
    assert "signal 6, Aborted" in rows[1]["error"] and "t = 0.2" in rows[1]["error"]
    assert "had not returned after" in rows[2]["error"] and "--step-timeout 0.5" in rows[2]["error"]
    assert "told to fail" in rows[3]["error"]
    assert [float(r["y_final"]) for r in rows[4:]] == pytest.approx([0.5, 1.0], abs=1e-12)
    # No worker is left behind.
    assert subprocess.run(["pgrep", "-f", str(study)], capture_output=True).returncode == 1


def test_the_call_trace_of_an_isolated_run_is_whole_up_to_the_crash(tmp_path):
    log = tmp_path / "trace.log"
    result = run_counter(tmp_path, tmp_path / "x.csv", "--param", "counter.crash_at=0.05", "--isolate",
                         "--trace-fmi-calls", "--log-file", log)
    assert result.returncode == 1
    steps = [line for line in log.read_text().splitlines() if "fmi2DoStep(" in line]
    # The crashing call never returns, so its line is not written; every earlier one is.
    assert len(steps) == 50 and "currentCommunicationPoint = 0.049" in steps[-1], steps[-3:]


def test_the_unpack_cache_sees_a_rewritten_file_with_the_same_size_and_time(tmp_path):
    """A file seen before is not hashed again while its device, inode, size,
    mtime and ctime stay; rewriting it changes the ctime, so its new bytes are used."""
    def stored(text_change):
        path = tmp_path / f"stored-{len(list(tmp_path.iterdir()))}.fmu"
        with zipfile.ZipFile(fmu_path("valve")) as src, zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as dst:
            for info in src.infolist():
                data = src.read(info)
                if info.filename == "modelDescription.xml":
                    data = text_change(data)
                dst.writestr(info.filename, data)
        return path.read_bytes()
    before = stored(lambda d: d)
    after = stored(lambda d: d.replace(b'description="Spool position"', b'description="Spool Position"'))
    assert len(before) == len(after) and before != after
    fmu = tmp_path / "valve.fmu"
    fmu.write_bytes(before)
    old = os.stat(fmu).st_mtime - 3600
    os.utime(fmu, (old, old))
    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path / "cache"))
    inspect = lambda: subprocess.run([str(MASTER), "inspect", str(fmu)], capture_output=True, text=True, env=env).stdout
    assert "Spool position" in inspect() and "Spool position" in inspect(), "seen, then found by its stat"
    assert any((tmp_path / "cache" / "fmimaster" / "seen").iterdir())
    fmu.write_bytes(after)
    os.utime(fmu, (old, old))
    assert "Spool Position" in inspect(), "the rewrite changed the ctime: the new bytes are read"
