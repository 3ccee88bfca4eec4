"""The bundled master (target/release/master) against fmpy, and on broken
archives, broken FMUs and bad arguments."""

import csv
import math
import shutil
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.ssp.simulation import simulate_ssp

from conftest import REPO, fmu_path, ssp_path

MASTER = REPO / "target" / "release" / "master"
COUNTER = REPO / "target" / "test-fmus" / "counter.fmu"


def master(*args, check=True):
    out = subprocess.run([str(MASTER), *map(str, args)], capture_output=True, text=True, timeout=300)
    if check:
        assert out.returncode == 0, out.stdout + out.stderr
    return out


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    header, data = rows[0], np.array([[float(x) for x in r] for r in rows[1:]])
    return {name: data[:, k] for k, name in enumerate(header)}


# Time-varying inputs for each FMU run alone.
INPUTS = {
    "valve": {"i": lambda t: 0.5 + 0.45 * np.sin(7 * t), "c": lambda t: 2e5 + 3e5 * t, "Zc": lambda t: 1e6 + 0 * t},
    "tube": {"p_a": lambda t: 4e5 + 2e4 * np.sin(60 * t), "mdot_a": lambda t: 1e-4 * np.cos(40 * t),
             "p_b": lambda t: 4e5 + 0 * t, "mdot_b": lambda t: -5e-5 + 0 * t},
    "cylinder": {"c_a": lambda t: 3.6e5 + 5e4 * t, "Zc_a": lambda t: 2.7e7 + 0 * t, "c_b": lambda t: 4e5 - 2e4 * t,
                 "Zc_b": lambda t: 2.7e7 + 0 * t, "F_load": lambda t: 20 * np.sin(5 * t)},
    "controller": {"x": lambda t: 0.05 + 0.01 * np.sin(9 * t), "v": lambda t: 0.09 * np.cos(9 * t),
                   "x_ref_in": lambda t: 0.05 + 0 * t},
}


@pytest.mark.parametrize("name", list(INPUTS))
def test_master_agrees_with_fmpy_on_each_fmu_alone(name, tmp_path):
    # Binary-exact step and breakpoints: fmpy accumulates time += h, the
    # master computes start + k·h, and with these both give the same times,
    # so the comparison sees the coupling, not rounding of time (which the
    # cylinder's steep Coulomb friction would amplify).
    h, stop = 2.0 ** -10, 0.5
    times = np.arange(0.0, stop + 1e-12, 2.0 ** -6)
    signals = INPUTS[name]
    rows = np.zeros(len(times), dtype=[("time", float)] + [(k, float) for k in signals])
    rows["time"] = times
    input_csv = tmp_path / "inputs.csv"
    with open(input_csv, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time"] + [f"{name}.{k}" for k in signals])
        for k, t in enumerate(times):
            values = [float(signals[s](t)) for s in signals]
            for s, v in zip(signals, values):
                rows[s][k] = v
            w.writerow([repr(float(t))] + [repr(v) for v in values])
    out = tmp_path / "master.csv"
    master("run", fmu_path(name), "--stop-time", stop, "--step", h, "--input", input_csv, "--output", out)
    ours = read_csv(out)
    theirs = simulate_fmu(str(fmu_path(name)), stop_time=stop, step_size=h, output_interval=h, input=rows)
    assert len(ours["time"]) == len(theirs)
    np.testing.assert_allclose(ours["time"], theirs["time"], rtol=0, atol=1e-12)
    compared = 0
    for column in theirs.dtype.names[1:]:
        key = f"{name}.{column}"
        if key in ours:
            a, b = ours[key], theirs[column]
            scale = np.maximum(np.abs(b), 1e-300)
            assert np.max(np.abs(a - b) / np.where(np.abs(b) > 1e-12, scale, 1.0)) < 1e-9, column
            compared += 1
    assert compared >= 4


def test_master_agrees_with_fmpy_ssp_on_the_rig(tmp_path):
    h, stop = 2e-4, 2.0
    out = tmp_path / "rig.csv"
    master("run", ssp_path("rig"), "--stop-time", stop, "--step", h, "--output", out)
    ours = read_csv(out)
    theirs = simulate_ssp(str(ssp_path("rig")), stop_time=stop, step_size=h)
    # fmpy stamps a row with the time before its step; fmpy also feeds 0.0 to
    # every input in its first step, so compare after the first 0.5 s.
    t_fmpy = theirs["time"] + h
    x_ours = np.interp(t_fmpy, ours["time"], ours["cylinder.x"])
    keep = t_fmpy > 0.5
    rms = np.sqrt(np.mean((x_ours[keep] - theirs["cylinder.x"][keep]) ** 2))
    print(f"piston position, master vs fmpy.ssp: {rms * 1e3:.4f} mm RMS")
    assert rms < 0.5e-3


def test_the_rig_tracks_the_default_sine_in_the_master(tmp_path):
    out, plot = tmp_path / "rig.csv", tmp_path / "rig.png"
    result = master("run", ssp_path("rig"), "--output", out, "--plot", plot)
    assert "real-time factor" in result.stderr
    r = read_csv(out)
    t, x, ref = r["time"], r["cylinder.x"], r["controller.x_ref"]
    assert abs(t[-1] - 3.0) < 1e-9 and abs(t[1] - 2e-4) < 1e-12, "default stop time and step from the SSD"
    settled = t > 1.0
    rms = np.sqrt(np.mean((ref[settled] - x[settled]) ** 2))
    assert rms < 0.25 * 0.02 and np.ptp(x[settled]) > 0.6 * 0.04
    assert plot.stat().st_size > 10_000 and plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_every_output_is_in_the_csv_and_params_reach_undeclared_parameters(tmp_path):
    out = tmp_path / "rig.csv"
    master("run", ssp_path("rig"), "--stop-time", 0.01, "--param", "cylinder.mass=0.7", "--param", "valve_ext.Cd=0.9",
           "--output", out)
    header = open(out).readline().strip().split(",")
    for column in ["cylinder.F_pneumatic", "valve_ext.mdot_supply", "tube_a.m_air", "controller.e"]:
        assert column in header


def test_a_model_that_ends_the_simulation_stops_normally(tmp_path):
    out = tmp_path / "c.csv"
    result = master("run", COUNTER, "--param", "counter.stop_at=0.3", "--output", out)
    assert "ended the simulation at t = 0.3" in result.stderr
    r = read_csv(out)
    assert abs(r["time"][-1] - 0.3) < 1e-9 and abs(r["counter.y"][-1] - 0.3) < 1e-9


def test_an_error_part_way_stops_with_a_message_and_keeps_the_results(tmp_path):
    out = tmp_path / "c.csv"
    result = master("run", COUNTER, "--param", "counter.fail_at=0.5", "--output", out, check=False)
    assert result.returncode != 0
    assert "counter" in result.stderr and "t = 0.5" in result.stderr and "fmi2Error" in result.stderr
    r = read_csv(out)
    assert abs(r["time"][-1] - 0.5) < 1e-9, "the rows up to the failure are written"


@pytest.mark.parametrize("param,words", [
    ("nothing.x=1", "the components are"),
    ("cylinder.nope=1", "its parameters are"),
    ("cylinder.x=1", "not a parameter"),
    ("cylinder.mass=heavy", "not a valid"),
    ("cylinder.mass", "component.variable=value"),
])
def test_bad_params_fail_before_the_run_and_list_what_is_valid(param, words, tmp_path):
    out = tmp_path / "never.csv"
    result = master("run", ssp_path("rig"), "--param", param, "--output", out, check=False)
    assert result.returncode != 0 and words in result.stderr, result.stderr
    assert not out.exists()


def rebuilt(tmp_path, name, change):
    """A copy of fmu/valve.fmu with its entries passed through `change`."""
    target = tmp_path / name
    with zipfile.ZipFile(fmu_path("valve")) as src, zipfile.ZipFile(target, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            for new_info, new_data in change(info, data):
                dst.writestr(new_info, new_data)
    return target


def test_unsafe_archives_are_refused(tmp_path):
    slip = rebuilt(tmp_path, "slip.fmu", lambda i, d: [(i, d)] + ([("../../evil.txt", b"x")] if i.filename == "modelDescription.xml" else []))
    result = master("run", slip, check=False)
    assert result.returncode != 0 and "escapes the archive" in result.stderr

    def absolute(info, data):
        evil = zipfile.ZipInfo("tmp/evil.txt")
        evil.filename = "/tmp/evil.txt"  # ZipInfo() itself would strip the slash
        return [(info, data)] + ([(evil, b"x")] if info.filename == "modelDescription.xml" else [])
    result = master("run", rebuilt(tmp_path, "absolute.fmu", absolute), check=False)
    assert result.returncode != 0 and "escapes the archive" in result.stderr

    def symlink(info, data):
        link = zipfile.ZipInfo("documentation/link")
        link.external_attr = (0o120777 << 16)
        return [(info, data)] + ([(link, b"/etc/passwd")] if info.filename == "modelDescription.xml" else [])
    result = master("run", rebuilt(tmp_path, "link.fmu", symlink), check=False)
    assert result.returncode != 0 and "symbolic link" in result.stderr


def test_a_corrupt_or_missing_model_description_is_named(tmp_path):
    corrupt = rebuilt(tmp_path, "corrupt.fmu", lambda i, d: [(i, b"<fmiModelDescription fmiVersion=" if i.filename == "modelDescription.xml" else d)])
    result = master("run", corrupt, check=False)
    assert result.returncode != 0 and "invalid modelDescription.xml" in result.stderr
    missing = rebuilt(tmp_path, "missing.fmu", lambda i, d: [] if i.filename == "modelDescription.xml" else [(i, d)])
    assert "has no modelDescription.xml" in master("run", missing, check=False).stderr
    nobinary = rebuilt(tmp_path, "nobinary.fmu", lambda i, d: [] if i.filename.endswith(".so") else [(i, d)])
    assert "no binary for linux64" in master("run", nobinary, check=False).stderr


def test_a_guid_mismatch_is_reported_with_the_fmus_own_message(tmp_path):
    def change(info, data):
        if info.filename == "modelDescription.xml":
            text = data.decode()
            start = text.index('guid="') + 6
            data = (text[:start] + "{00000000-0000-0000-0000-00000000beef}" + text[text.index('"', start):]).encode()
        return [(info, data)]
    result = master("run", rebuilt(tmp_path, "guid.fmu", change), check=False)
    assert result.returncode != 0
    assert "fmi2Instantiate" in result.stderr and "does not match" in result.stderr


def test_a_binary_missing_a_function_is_named(tmp_path):
    source = tmp_path / "partial.c"
    source.write_text("void *fmi2Instantiate(void) { return 0; }\nint fmi2DoStep(void) { return 0; }\n")
    library = tmp_path / "valve.so"
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(library), str(source)], check=True)
    partial = rebuilt(tmp_path, "partial.fmu", lambda i, d: [(i, library.read_bytes() if i.filename.endswith(".so") else d)])
    result = master("run", partial, check=False)
    assert result.returncode != 0
    assert "does not export" in result.stderr and "fmi2GetReal" in result.stderr and "fmi2DoStep," not in result.stderr


def test_archives_over_the_size_limit_are_refused():
    import os
    env = dict(os.environ, MASTER_UNPACKED_LIMIT="100000")
    out = subprocess.run([str(MASTER), "run", str(fmu_path("valve"))], capture_output=True, text=True, env=env)
    assert out.returncode != 0 and "more than the limit of 100000 bytes" in out.stderr


SSD_HEAD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="chain">
  <ssd:System name="chain">
    <ssd:Elements>
      <ssd:Component name="first" source="counter.fmu">
        <ssd:ParameterBindings><ssd:ParameterBinding source="first.ssv"/></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="second" source="counter.fmu"/>
    </ssd:Elements>
"""


def write_chain(tmp_path):
    shutil.copy(COUNTER, tmp_path / "counter.fmu")
    (tmp_path / "first.ssv").write_text("""<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="p">
  <ssv:Parameters><ssv:Parameter name="stop_at"><ssv:Real value="0.8"/></ssv:Parameter></ssv:Parameters>
</ssv:ParameterSet>""")
    # first.y feeds second.u: second integrates first's ramp.
    (tmp_path / "chain.ssd").write_text(SSD_HEAD + """    <ssd:Connections>
      <ssd:Connection startElement="first" startConnector="y" endElement="second" endConnector="u"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="1"/>
</ssd:SystemStructureDescription>""")
    return tmp_path / "chain.ssd"


def test_a_bare_ssd_with_an_ssv_file_and_both_schemes(tmp_path):
    write_chain(tmp_path)
    results = {}
    for scheme in ["jacobi", "gauss-seidel"]:
        out = tmp_path / f"{scheme}.csv"
        args = ["run", tmp_path / "chain.ssd", "--step", 0.01, "--output-interval", 0.1, "--output", out]
        result = master(*args, *(["--gauss-seidel"] if scheme == "gauss-seidel" else []))
        assert "first ended the simulation at t = 0.8" in result.stderr, result.stderr
        results[scheme] = read_csv(out)
    jacobi, gs = results["jacobi"], results["gauss-seidel"]
    # Rows at 0, 0.1, ..., 0.8 (the .ssv's stop_at), every tenth step.
    np.testing.assert_allclose(jacobi["time"], np.arange(0, 0.81, 0.1), atol=1e-12)
    # ∫ t dt = t²/2; Jacobi sees first.y one step late, Gauss-Seidel at once.
    t = jacobi["time"]
    np.testing.assert_allclose(gs["second.y"], t * (t + 0.01) / 2, atol=1e-12)
    np.testing.assert_allclose(jacobi["second.y"], t * (t - 0.01) / 2 + 0.0 * t, atol=1e-12)


def test_broken_system_files_say_what_is_wrong(tmp_path):
    shutil.copy(COUNTER, tmp_path / "counter.fmu")
    (tmp_path / "first.ssv").write_text("<not-closed")
    cases = {
        "unknown.ssd": (SSD_HEAD.replace('source="first.ssv"', 'source="missing.ssv"') + "</ssd:System></ssd:SystemStructureDescription>", "missing.ssv"),
        "unclosed.ssd": (SSD_HEAD + "</ssd:Elements></ssd:System></ssd:SystemStructureDescription>", "invalid XML at line 11"),
        "bad_connection.ssd": (SSD_HEAD.replace('<ssd:ParameterBinding source="first.ssv"/>', '') + """    <ssd:Connections>
      <ssd:Connection startElement="first" startConnector="y" endElement="third" endConnector="u"/>
    </ssd:Connections></ssd:System></ssd:SystemStructureDescription>""", 'unknown component "third"'),
        "wrong_direction.ssd": (SSD_HEAD.replace('<ssd:ParameterBinding source="first.ssv"/>', '') + """    <ssd:Connections>
      <ssd:Connection startElement="first" startConnector="u" endElement="second" endConnector="u"/>
    </ssd:Connections></ssd:System></ssd:SystemStructureDescription>""", "first.u is not an output"),
        "truncated.ssd": ("<ssd:SystemStructureDescription><ssd:System>", "ends before its elements are closed"),
        "not_ssd.ssd": ("<html></html>", "not an SSP system structure description"),
    }
    for name, (text, words) in cases.items():
        (tmp_path / name).write_text(text)
        result = master("run", tmp_path / name, check=False)
        assert result.returncode != 0 and words in result.stderr, (name, result.stderr)


def test_the_long_rig_applies_its_bindings(tmp_path):
    out = tmp_path / "long.csv"
    master("run", ssp_path("rig-long"), "--stop-time", 0.01, "--output", out)
    r = read_csv(out)
    # 3.0 m of 4 mm tube at about 3.5 bar holds far more air than 0.55 m.
    volume = np.pi * 0.002 ** 2 * 3.0
    assert r["tube_a.m_air"][0] > 0.8 * 3.5e5 * volume / (287.058 * 293.15)


RIG = REPO / "target" / "release" / "rig"


def rig(*args):
    out = subprocess.run([str(RIG), *map(str, args)], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return out


def test_the_thesis_study_writes_its_report(tmp_path):
    out = tmp_path / "thesis"
    result = rig("study", "thesis", "--out", out, "--systems", REPO / "fmu", "--jobs", 2)
    # The scan picks the controller FMU's default Kp as the equal gain.
    kp = [v.start for v in read_model_description(str(fmu_path("controller"))).modelVariables if v.name == "Kp"][0]
    assert f"18 cases at the equal gain {float(kp):g} A/m" in result.stdout, result.stdout
    # Runs in parallel give what one at a time gives.
    serial = tmp_path / "serial"
    rig("study", "thesis", "--out", serial, "--systems", REPO / "fmu", "--jobs", 1)
    for name in ["summary.csv", "summary.md"]:
        assert (out / name).read_text() == (serial / name).read_text(), name
    for name in ["summary.csv", "summary.md", "tracking.png", "errors.png", "efficiency.png"]:
        assert (out / name).stat().st_size > 500, name
    with open(out / "summary.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 18
    for r in rows:
        assert float(r["air_kg"]) > 0 and float(r["exergy_j"]) > 0 and 0 < float(r["eta_cylinder"]) < 1
        # The energy equation conserves the chambers' mass: what the port
        # flows brought in is what they hold, up to the rectangle rule.
        assert abs(float(r["chamber_mass_residual_kg"]) / float(r["air_kg"])) < 0.02
    pz = {float(r["frequency_hz"]): float(r["e_rms_m"]) for r in rows if r["controller"] == "PZ" and r["tube_m"] == "0.55"}
    assert pz[0.5] < pz[1.0] < pz[2.5], "faster commands are harder to track"
    text = (out / "summary.md").read_text()
    assert "Against the thesis's claims" in text and "best stable gain" in text


def test_parallel_stepping_writes_the_serial_results_and_stops_the_same(tmp_path):
    chain = write_chain(tmp_path)
    # 0.8 s of 0.01 s steps: the parallel phase starts after 50 timed steps.
    texts = {}
    for threads in [1, 2]:
        out = tmp_path / f"t{threads}.csv"
        result = master("run", chain, "--step", 0.01, "--threads", threads, "--output", out)
        assert "first ended the simulation at t = 0.8" in result.stderr, result.stderr
        texts[threads] = out.read_text()
    assert texts[1] == texts[2] and texts[1].count("\n") == 82
    out = tmp_path / "fail.csv"
    result = master("run", chain, "--step", 0.01, "--threads", 2, "--param", "second.fail_at=0.7", "--output", out,
                    check=False)
    assert result.returncode != 0
    assert "second" in result.stderr and "t = 0.7" in result.stderr and "fmi2Error" in result.stderr, result.stderr
    assert abs(read_csv(out)["time"][-1] - 0.7) < 1e-9, "the rows up to the failure are written"
    refused = master("run", chain, "--threads", 2, "--gauss-seidel", check=False)
    assert refused.returncode != 0 and "--threads needs the Jacobi scheme" in refused.stderr


def test_the_tube_length_study_shows_pz_holding_on_long_tubes(tmp_path):
    rig("study", "tubes", "--out", tmp_path, "--systems", REPO / "fmu", "--jobs", 2)
    with open(tmp_path / "tubes.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 18 and (tmp_path / "tubes.png").stat().st_size > 10_000
    best = {(float(r["tube_m"]), r["controller"]): r["best_e_rms_m"] for r in rows}
    # PZ at its best stable gain stays within 2.5x of its short-tube error on 5 m tubes; P does not hold there at all.
    assert float(best[(5.0, "PZ")]) < 2.5 * float(best[(0.5, "PZ")])
    assert best[(5.0, "P")] == "" or float(best[(5.0, "P")]) > 2 * float(best[(0.5, "P")])
    assert all(float(best[(length, "PZ")]) < float(best[(length, "P")] or "inf") for length in [0.5, 1.0, 2.0, 3.0, 4.0, 5.0])


def test_a_mat_file_holds_the_same_rows_as_the_csv(tmp_path):
    from scipy.io import loadmat

    csv_out, mat_out = tmp_path / "r.csv", tmp_path / "r.mat"
    for out in [csv_out, mat_out]:
        master("run", ssp_path("rig"), "--stop-time", 0.05, "--output", out)
    table = read_csv(csv_out)
    mat = loadmat(mat_out)
    names = [str(n).rstrip() for n in mat["names"]]
    assert names == list(table), "one name per column, in the CSV's order"
    assert mat["data"].shape == (len(table["time"]), len(names))
    for k, name in enumerate(names):
        # The CSV prints 17 significant digits: both are the same doubles.
        assert np.array_equal(mat["data"][:, k], table[name]), name


def test_record_and_output_interval_choose_the_columns_and_rows(tmp_path):
    out = tmp_path / "r.csv"
    master("run", ssp_path("rig"), "--stop-time", 0.1, "--record", "cylinder.*", "--record", "controller.e",
           "--output-interval", 0.01, "--output", out)
    table = read_csv(out)
    columns = set(table) - {"time"}
    assert "controller.e" in columns and "cylinder.x" in columns and "cylinder.p_a" in columns
    assert all(c.startswith("cylinder.") or c == "controller.e" for c in columns), columns
    assert np.allclose(table["time"], np.arange(11) * 0.01, atol=1e-12)
    # The same run recorded every step agrees at the recorded times.
    full = tmp_path / "full.csv"
    master("run", ssp_path("rig"), "--stop-time", 0.1, "--output", full)
    every = read_csv(full)
    pick = [int(round(t / 2e-4)) for t in table["time"]]
    assert np.array_equal(every["cylinder.x"][pick], table["cylinder.x"])


@pytest.mark.parametrize("args, words", [
    (["--output-interval", "0.00033"], "whole multiple"),
    (["--record", "nothing.*"], "matches no output"),
    (["--output", "r.txt"], "give a .csv or a .mat file"),
    (["--log-level", "loud"], "possible values"),
    (["--step", "-1"], "--step -1: expected a finite positive number"),
])
def test_bad_run_arguments_are_usage_errors(tmp_path, args, words):
    result = master("run", ssp_path("rig"), "--stop-time", 0.01, *args, check=False)
    assert result.returncode == 2 and words in result.stderr, (args, result.stderr)


def test_inspect_json_lists_components_variables_and_connections():
    import json

    report = json.loads(master("inspect", ssp_path("rig"), "--json").stdout)
    names = {c["name"] for c in report["components"]}
    assert {"controller", "valve_ext", "tube_a", "cylinder"} <= names
    cylinder = next(c for c in report["components"] if c["name"] == "cylinder")
    assert cylinder["guid"].startswith("{") and cylinder["version"]
    assert report["unconnected_inputs"] == ["controller.x_ref_in", "cylinder.F_load"]
    x = next(v for v in cylinder["variables"] if v["name"] == "x")
    assert x["causality"] == "output" and x["unit"] == "m"
    assert any(c["from"] == "cylinder.x" and c["to"] == "controller.x" for c in report["connections"]), report["connections"]


def test_the_controller_warns_when_an_internal_reference_leaves_x_ref_in_unused(tmp_path):
    feed = tmp_path / "ref.csv"
    feed.write_text("time,controller.x_ref_in\n0,0.05\n0.1,0.08\n")
    ignored = master("run", ssp_path("rig"), "--stop-time", 0.05, "--input", feed, "--output", tmp_path / "a.csv")
    assert "x_ref_in changed" in ignored.stderr and "ref_type = 1" in ignored.stderr, ignored.stderr
    assert ignored.stderr.count("x_ref_in changed") == 1, "once, not every step"
    out = tmp_path / "b.csv"
    used = master("run", ssp_path("rig"), "--stop-time", 0.05, "--input", feed, "--param", "controller.ref_type=0",
                  "--output", out)
    assert "x_ref_in changed" not in used.stderr
    r = read_csv(out)
    assert abs(r["controller.x_ref"][-1] - (0.05 + 0.03 * r["time"][-1] / 0.1)) < 1e-3


def test_a_linear_transformation_scales_and_offsets_a_connection(tmp_path):
    chain = write_chain(tmp_path)
    text = chain.read_text()
    plain = '<ssd:Connection startElement="first" startConnector="y" endElement="second" endConnector="u"/>'
    scaled = ('<ssd:Connection startElement="first" startConnector="y" endElement="second" endConnector="u">'
              '<ssc:LinearTransformation factor="2" offset="0.5"/></ssd:Connection>')
    assert plain in text
    chain.write_text(text.replace(plain, scaled))
    out = tmp_path / "scaled.csv"
    master("run", chain, "--step", 0.01, "--output-interval", 0.1, "--gauss-seidel", "--output", out)
    r = read_csv(out)
    t = r["time"]
    # second.u = 2·first.y + 0.5, integrated with Gauss-Seidel: t(t + h) + 0.5 t.
    np.testing.assert_allclose(r["second.y"], t * (t + 0.01) + 0.5 * t, atol=1e-12)
    shown = master("inspect", chain).stdout
    assert "first.y -> second.u (times 2, plus 0.5)" in shown, shown
    for bad, words in [('factor="nan"', "must be finite"), ('factor="two"', '"two" is not a number')]:
        chain.write_text(text.replace(plain, scaled.replace('factor="2"', bad)))
        result = master("run", chain, check=False)
        assert result.returncode == 1 and words in result.stderr, result.stderr
    chain.write_text(text.replace(plain, scaled.replace("LinearTransformation", "IntegerMappingTransformation")))
    result = master("run", chain, check=False)
    assert result.returncode == 1 and "IntegerMappingTransformation maps Integer values, but the output is Real" \
        in result.stderr, result.stderr
    chain.write_text(text.replace(plain, scaled.replace("LinearTransformation", "EnumerationMappingTransformation")))
    result = master("run", chain, check=False)
    assert result.returncode == 1 and "an EnumerationMappingTransformation maps Enumeration values, but the output is Real" \
        in result.stderr, result.stderr


def test_the_fmi_call_trace_and_the_log_file(tmp_path):
    log = tmp_path / "run.log"
    result = master("run", COUNTER, "--stop-time", 0.05, "--step", 0.01, "--trace-fmi-calls", "--log-file", log,
                    "--output", tmp_path / "c.csv")
    assert "fmi2" not in result.stderr, "the trace goes into the log file"
    lines = log.read_text().splitlines()
    calls = [line.split("(")[0].split("] ")[1] for line in lines]
    assert calls[:4] == ["fmi2Instantiate", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
                         "fmi2ExitInitializationMode"], calls
    assert calls.count("fmi2DoStep") == 5 and calls[-2:] == ["fmi2Terminate", "fmi2FreeInstance"]
    assert "[counter] fmi2DoStep(currentCommunicationPoint = 0.04, communicationStepSize = 0.01" in log.read_text()
    # Echoed FMU messages go to the file too, at the level asked for.
    feed = tmp_path / "ref.csv"
    feed.write_text("time,controller.x_ref_in\n0,0.05\n0.1,0.08\n")
    result = master("run", ssp_path("rig"), "--stop-time", 0.01, "--input", feed, "--log-file", log,
                    "--output", tmp_path / "r.csv")
    assert "x_ref_in changed" not in result.stderr and "[controller] Warning" in log.read_text()
    quiet = master("run", ssp_path("rig"), "--stop-time", 0.01, "--input", feed, "--log-level", "error",
                   "--output", tmp_path / "r.csv")
    assert "x_ref_in changed" not in quiet.stderr


def test_a_model_description_that_breaks_fmi_rules_is_refused_with_every_problem(tmp_path):
    def spoil(info, data):
        if info.filename == "modelDescription.xml":
            text = data.decode()
            text = text.replace('causality="output"', 'causality="ouput"', 1)
            text = text.replace('name="Cd"', 'name="T"', 1)
            text = text.replace('<Real unit="A" start="0.5"/>', '<Real unit="A"/>', 1)
            data = text.encode()
        return [(info, data)]

    bad = rebuilt(tmp_path, "bad.fmu", spoil)
    text = zipfile.ZipFile(bad).read("modelDescription.xml").decode()
    assert 'causality="ouput"' in text
    result = master("run", bad, "--stop-time", 0.01, check=False)
    assert result.returncode == 1, result.stderr
    assert "breaks FMI 2.0's rules" in result.stderr
    assert 'causality "ouput" is not one of' in result.stderr
    assert 'variable "T" is declared twice' in result.stderr
    assert 'variable "i" needs a start value (input' in result.stderr
    assert "(3 problems)" in result.stderr, result.stderr


def test_an_ssp_with_two_system_structures_runs_either_with_variant(tmp_path):
    both = tmp_path / "both.ssp"
    with zipfile.ZipFile(ssp_path("rig")) as short, zipfile.ZipFile(ssp_path("rig-long")) as long, \
            zipfile.ZipFile(both, "w") as out:
        for info in short.infolist():
            out.writestr(info, short.read(info))
        out.writestr("long.ssd", long.read("SystemStructure.ssd"))
    runs = {}
    for label, args in [("default", []), ("long", ["--variant", "long"]), ("reference", None)]:
        out = tmp_path / f"{label}.csv"
        system = ssp_path("rig-long") if args is None else both
        master("run", system, *(args or []), "--stop-time", 0.1, "--output", out)
        runs[label] = out.read_text()
    assert runs["long"] == runs["reference"] and runs["default"] != runs["long"]
    shown = master("inspect", both).stdout
    assert "variants (--variant): SystemStructure, long" in shown, shown
    missing = master("run", both, "--variant", "longer", check=False)
    assert missing.returncode == 1 and "no longer.ssd; its system structures are SystemStructure, long" in missing.stderr
    refused = master("run", COUNTER, "--variant", "long", check=False)
    assert refused.returncode == 1 and "not one" in refused.stderr


def test_system_level_parameter_bindings_reach_components_and_override_theirs(tmp_path):
    chain = write_chain(tmp_path)
    text = chain.read_text()
    binding = """    <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
      <ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="s">
        <ssv:Parameters><ssv:Parameter name="{name}"><ssv:Real value="0.5"/></ssv:Parameter></ssv:Parameters>
      </ssv:ParameterSet>
    </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
  </ssd:System>"""
    assert text.count("  </ssd:System>") == 1
    chain.write_text(text.replace("  </ssd:System>", binding.format(name="first.stop_at")))
    # first.ssv binds stop_at = 0.8 to the component; the system's 0.5 wins.
    result = master("run", chain, "--step", 0.01, "--output", tmp_path / "c.csv")
    assert "first ended the simulation at t = 0.5" in result.stderr, result.stderr
    chain.write_text(text.replace("  </ssd:System>", binding.format(name="stop_at")))
    refused = master("run", chain, check=False)
    assert refused.returncode == 1 and 'system parameter "stop_at" names no component' in refused.stderr, refused.stderr


THESIS_METRIC_STUDY = """system = "{system}"
stop_time = 30.0
[[case]]
"controller.mode" = 2
"controller.ref_frequency" = 2.5
[[metric]]
name = "thesis"
kind = "thesis"
[[metric]]
name = "x_max"
kind = "maxabs"
signal = "cylinder.x"
"""


def test_a_study_file_can_use_the_rigs_thesis_metric_but_master_knows_no_rig(tmp_path):
    study = tmp_path / "pz.toml"
    study.write_text(THESIS_METRIC_STUDY.format(system=ssp_path("rig")))
    refused = master("study", study, "--out", tmp_path / "m", check=False)
    assert refused.returncode == 1 and 'unknown kind "thesis"; the kinds are rms, maxabs, mean, final, integral' in refused.stderr
    rig("study", study, "--out", tmp_path / "r")
    with open(tmp_path / "r" / "results.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert row["status"] == "ok" and float(row["thesis.settled_at"]) >= 3.0 and row["thesis.unsettled"] == "0"
    assert 0 < float(row["thesis.eta_cylinder"]) < 1 and 0 < float(row["thesis.e_rms"]) < float(row["thesis.e_max"])
    assert float(row["x_max"]) > 0.05, "the engine's metrics run beside the rig's"


def test_the_thesis_results_tables_hold_the_summarys_numbers(tmp_path):
    out = tmp_path / "thesis"
    rig("study", "thesis", "--out", out, "--systems", REPO / "fmu", "--jobs", 2)
    with open(out / "summary.csv") as f:
        summary = list(csv.DictReader(f))
    with open(out / "results.csv") as f:
        results = list(csv.DictReader(f))
    with open(out / "scan-results.csv") as f:
        scan = list(csv.DictReader(f))
    assert len(results) == 18 and len(scan) == 60 and all(r["status"] == "ok" for r in results + scan)
    for s, r in zip(summary, results):
        assert float(s["e_rms_m"]) == float(r["thesis.e_rms"]) and float(s["frequency_hz"]) == float(r["controller.ref_frequency"])
        assert float(s["eta_cylinder"]) == round(float(r["thesis.eta_cylinder"]), 5)


def test_a_parameter_out_of_range_is_reported_once_naming_the_setter():
    result = master("run", ssp_path("rig"), "--param", "tube_a.length=-1", "--stop-time", 0.01, check=False)
    assert result.returncode == 1
    assert result.stderr.count("must be > 0") == 1, result.stderr
    assert 'tube_a.length = -1: tube_a: fmi2SetReal returned fmi2Error' in result.stderr, result.stderr
    # Asked for, errors are echoed as they are logged, and the report still follows.
    loud = master("run", ssp_path("rig"), "--param", "tube_a.length=-1", "--stop-time", 0.01, "--log-level", "error",
                  check=False)
    assert loud.stderr.count("must be > 0") == 2 and "[tube_a] Error" in loud.stderr, loud.stderr
