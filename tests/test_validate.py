"""`master validate` against fmpy.validation on the same FMUs: both pass
every FMU and system we build, and both find each planted break, which the
master names; a system's schema, parameter files and connections are
checked too, and every problem is listed."""

import subprocess
import zipfile

import pytest
from fmpy.validation import validate_fmu

from conftest import REPO, fmu_path, ssp_path

MASTER = REPO / "target" / "release" / "master"


def validate(path, *args):
    return subprocess.run([str(MASTER), "validate", str(path), *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("name", ["valve", "tube", "cylinder", "controller", "rig", "rig-long"])
def test_every_built_fmu_is_valid_for_both(name):
    path = fmu_path(name)
    assert validate_fmu(str(path)) == []
    done = validate(path)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"{path}: valid" in done.stdout


@pytest.mark.parametrize("name", ["rig", "rig-long"])
def test_the_rig_systems_are_valid(name):
    done = validate(ssp_path(name))
    assert done.returncode == 0, done.stdout + done.stderr
    for component in ["valve", "tube", "cylinder", "controller"]:
        assert f"resources/{component}.fmu: FMI 2.0 schema and rules" in done.stdout


def rewritten(tmp_path, change, name="broken.fmu", entry_name=None):
    """The valve FMU with its modelDescription changed by `change`."""
    out = tmp_path / name
    with zipfile.ZipFile(fmu_path("valve")) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info.filename)
            if info.filename == "modelDescription.xml":
                text = data.decode()
                changed = change(text)
                assert changed != text, "the change must apply"
                data = changed.encode()
            dst.writestr(entry_name(info.filename) if entry_name else info.filename, data)
    return out


VALVE_OUTPUT_P = '<ScalarVariable name="p" valueReference="4"'

BREAKS = {
    "misspelt causality": (
        lambda t: t.replace('name="p" valueReference="4" description="Pressure at port A" causality="output"',
                            'name="p" valueReference="4" description="Pressure at port A" causality="ouput"'),
        "'ouput' is not an element of the set",
    ),
    "a name declared twice": (lambda t: t.replace('name="mdot_exhaust"', 'name="mdot_supply"'), '"mdot_supply" is declared twice'),
    "an undefined unit": (lambda t: t.replace('<Real unit="kg/s"/>', '<Real unit="kg/h"/>', 1), '"kg/h" is not among the UnitDefinitions'),
    "an output missing from the structure": (
        lambda t: t.replace('      <Unknown index="9" dependencies=""/>\n', ""),
        "Outputs must list each output once",
    ),
    "an input without a start": (lambda t: t.replace('<Real unit="A" start="0.5"/>', '<Real unit="A"/>'), 'variable "i" needs a start value'),
    "a continuous parameter": (
        lambda t: t.replace('causality="input" variability="continuous">\n      <Real unit="A"',
                            'causality="parameter" variability="continuous">\n      <Real unit="A"'),
        "parameters are fixed or tunable",
    ),
    "a calculated output with a start": (lambda t: t.replace('<Real unit="m"/>', '<Real unit="m" start="0"/>', 1), "must not have a start value"),
    "a missing initial unknown": (
        lambda t: t[: t.index('      <Unknown index="22"')] + t[t.index('      <Unknown index="23"'):],
        "InitialUnknowns must list",
    ),
    "dependency kinds that do not match": (
        lambda t: t.replace('dependencies="14 15" dependenciesKind="dependent dependent"',
                            'dependencies="14 15" dependenciesKind="dependent"'),
        "2 dependencies but 1 dependenciesKind",
    ),
}


@pytest.mark.parametrize("what", list(BREAKS))
def test_each_break_is_found_by_both(tmp_path, what):
    change, words = BREAKS[what]
    broken = rewritten(tmp_path, change)
    assert validate_fmu(str(broken)) != [], f"fmpy finds no problem in {what}"
    done = validate(broken)
    assert done.returncode == 1, done.stdout + done.stderr
    assert words in done.stdout, done.stdout


def test_a_misspelt_causality_is_refused_by_run_too(tmp_path):
    change, _ = BREAKS["misspelt causality"]
    done = subprocess.run([str(MASTER), "run", str(rewritten(tmp_path, change)), "--stop-time", "0.01",
                           "--output", str(tmp_path / "r.csv")], capture_output=True, text=True, timeout=60)
    assert done.returncode == 1
    assert 'causality "ouput" is not one of' in done.stderr


def test_a_backslash_in_an_entry_is_found_by_both(tmp_path):
    broken = rewritten(tmp_path, lambda t: t.replace('version="0.1.0"', 'version="0.1.1"', 1),
                       entry_name=lambda n: n.replace("binaries/linux64/", "binaries\\linux64\\"))
    assert any("backslash" in p for p in validate_fmu(str(broken)))
    done = validate(broken)
    assert done.returncode == 1 and "has a backslash in its path" in done.stdout, done.stdout


def test_every_problem_is_listed_with_its_line(tmp_path):
    broken = rewritten(tmp_path, lambda t: t.replace('causality="output"', 'causality="ouput"'))
    done = validate(broken)
    lines = [line for line in done.stdout.splitlines() if "'ouput' is not an element" in line]
    assert len(lines) == 5, done.stdout
    assert all(", line " in line for line in lines)
    assert "5 problems" in done.stdout
    assert len(validate_fmu(str(broken))) == 5


SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0" name="pair">
  <ssd:System name="pair">
    <ssd:Elements>
      <ssd:Component name="a" source="valve.fmu">
        <ssd:ParameterBindings><ssd:ParameterBinding source="a.ssv"/></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="b" source="valve.fmu"/>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="p" endElement="b" endConnector="{end}"/>
    </ssd:Connections>
  </ssd:System>
</ssd:SystemStructureDescription>
"""

SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" {name}>
  <ssv:Parameters><ssv:Parameter name="A_max"><ssv:Real value="2e-6"/></ssv:Parameter></ssv:Parameters>
</ssv:ParameterSet>
"""


def system(tmp_path, end="c", ssd=SSD, ssv_name='name="a"'):
    (tmp_path / "valve.fmu").write_bytes(fmu_path("valve").read_bytes())
    (tmp_path / "a.ssv").write_text(SSV.format(name=ssv_name))
    path = tmp_path / "pair.ssd"
    path.write_text(ssd.replace("{end}", end))
    return path


def test_a_hand_written_system_is_valid_and_loads(tmp_path):
    done = validate(system(tmp_path))
    assert done.returncode == 0, done.stdout + done.stderr
    assert "valve.fmu: FMI 2.0 schema and rules" in done.stdout


def test_a_system_is_checked_against_the_schemas_and_by_loading_it(tmp_path):
    no_name = validate(system(tmp_path, ssd=SSD.replace(' name="b"', "")))
    assert no_name.returncode == 1
    assert "pair.ssd, line 9:" in no_name.stdout and "'name' is required" in no_name.stdout, no_name.stdout
    bad_ssv = validate(system(tmp_path, ssv_name=""))
    assert bad_ssv.returncode == 1
    assert "a.ssv, line 2:" in bad_ssv.stdout, bad_ssv.stdout
    wrong_end = validate(system(tmp_path, end="nothing"))
    assert wrong_end.returncode == 1
    assert 'valve.fmu) has no variable "nothing"' in wrong_end.stdout, wrong_end.stdout


def test_a_missing_file_and_a_wrong_variant_are_refused(tmp_path):
    missing = validate(tmp_path / "none.fmu")
    assert missing.returncode == 1 and "is not a file" in missing.stderr
    variant = validate(ssp_path("rig"), "--variant", "nope")
    assert variant.returncode == 1 and "has no nope.ssd" in variant.stderr
