"""SSP 1.0 transformations in the bundled master, on hand-written SSDs:
Boolean and Integer mappings and unit conversion on connections (of a
third-party-style C FMU, tests/c/switch_fmu.c), parameter mappings (.ssm)
and parameter values in other units, and the refusals for what does not fit."""

import csv
import json
import shutil
import subprocess
import zipfile

import numpy as np

from conftest import REPO, fmu_path
from test_master import SSD_HEAD, master, read_csv

SWITCH_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="switch" guid="{switch}">
  <CoSimulation modelIdentifier="switch" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="bar"><BaseUnit kg="1" m="-1" s="-2" factor="100000"/></Unit>
    <Unit name="Pa"><BaseUnit kg="1" m="-1" s="-2"/></Unit>
    <Unit name="degC"><BaseUnit K="1" offset="273.15"/></Unit>
    <Unit name="K"><BaseUnit K="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="count" valueReference="1" causality="output" variability="discrete"><Integer/></ScalarVariable>
    <ScalarVariable name="odd" valueReference="2" causality="output" variability="discrete"><Boolean/></ScalarVariable>
    <ScalarVariable name="k" valueReference="3" causality="input" variability="discrete"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="flag" valueReference="4" causality="input" variability="discrete"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="echo" valueReference="5" causality="output" variability="continuous"><Real/></ScalarVariable>
    <ScalarVariable name="x" valueReference="6" causality="output" variability="continuous"><Real unit="{x_unit}"/></ScalarVariable>
    <ScalarVariable name="p" valueReference="7" causality="input" variability="continuous"><Real unit="{p_unit}" start="0"/></ScalarVariable>
    <ScalarVariable name="p_seen" valueReference="8" causality="output" variability="continuous"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/><Unknown index="2"/><Unknown index="5"/><Unknown index="6"/><Unknown index="8"/></Outputs></ModelStructure>
</fmiModelDescription>
"""


def refused(result, words):
    """The run failed (exit 1) and said `words`."""
    assert result.returncode == 1 and words in result.stderr, (words, result.stderr)


ENUMERATIONS = """  <TypeDefinitions>
    <SimpleType name="Phase"><Enumeration><Item name="idle" value="0"/><Item name="run" value="1"/><Item name="stop" value="2"/></Enumeration></SimpleType>
    <SimpleType name="Mode"><Enumeration><Item name="off" value="10"/><Item name="run" value="20"/><Item name="stop" value="30"/><Item name="idle" value="40"/></Enumeration></SimpleType>
  </TypeDefinitions>
"""


def with_enumerations(md):
    """count as a Phase, k as a Mode, and a Mode parameter (vr 9, which the C code ignores)."""
    md = md.replace("  <DefaultExperiment", ENUMERATIONS + "  <DefaultExperiment")
    md = md.replace('causality="output" variability="discrete"><Integer/>',
                    'causality="output" variability="discrete"><Enumeration declaredType="Phase"/>')
    md = md.replace('causality="input" variability="discrete"><Integer start="0"/>',
                    'causality="input" variability="discrete"><Enumeration declaredType="Mode" start="10"/>')
    return md.replace("  </ModelVariables>", '    <ScalarVariable name="mode" valueReference="9" causality="parameter" '
                      'variability="fixed"><Enumeration declaredType="Mode" start="10"/></ScalarVariable>\n  </ModelVariables>')


def switch_fmu(tmp_path, x_unit="bar", p_unit="Pa", enumerations=False):
    so = tmp_path / "switch.so"
    if not so.exists():
        subprocess.run(["cc", "-shared", "-fPIC", "-O1", "-o", str(so), str(REPO / "tests" / "c" / "switch_fmu.c")],
                       check=True)
    path = tmp_path / "switch.fmu"
    md = SWITCH_MD.replace("{x_unit}", x_unit).replace("{p_unit}", p_unit)
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", with_enumerations(md) if enumerations else md)
        z.writestr("binaries/linux64/switch.so", so.read_bytes())
    return path


def system(tmp_path, connections, **units):
    switch_fmu(tmp_path, **units)
    head = SSD_HEAD.replace("counter.fmu", "switch.fmu").replace(
        '<ssd:ParameterBindings><ssd:ParameterBinding source="first.ssv"/></ssd:ParameterBindings>', "")
    path = tmp_path / "switches.ssd"
    path.write_text(head + "    <ssd:Connections>\n" + connections + "\n    </ssd:Connections>\n  </ssd:System>\n"
                    "</ssd:SystemStructureDescription>\n")
    return path


def connection(start, end, inner="", extra=""):
    return (f'<ssd:Connection startElement="first" startConnector="{start}" endElement="second" '
            f'endConnector="{end}"{extra}>{inner}</ssd:Connection>')


MAPPED = (connection("count", "k", '<ssc:IntegerMappingTransformation><ssc:MapEntry source="0" target="5"/>'
                                   '<ssc:MapEntry source="1" target="7"/></ssc:IntegerMappingTransformation>')
          + connection("odd", "flag", '<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/>'
                                      '<ssc:MapEntry source="false" target="true"/></ssc:BooleanMappingTransformation>')
          + connection("x", "p"))


def test_integer_and_boolean_mappings_and_unit_conversion_reach_the_inputs(tmp_path):
    ssd = system(tmp_path, MAPPED)
    out = tmp_path / "mapped.csv"
    master("run", ssd, "--step", 0.1, "--stop-time", 1, "--gauss-seidel", "--output", out)
    r = read_csv(out)
    steps = np.round(r["time"] / 0.1).astype(int)
    # Gauss-Seidel: second reads first's outputs of the same point.
    count, odd = steps % 3, steps % 2
    k = np.where(count == 0, 5, np.where(count == 1, 7, count))          # 2 is not mapped: it passes
    flag = 1 - odd                                                       # true <-> false
    np.testing.assert_array_equal(r["second.echo"][1:], (k + 10 * flag)[1:])
    np.testing.assert_allclose(r["second.p_seen"][1:], 1e5 * steps[1:], rtol=1e-15)  # bar -> Pa
    shown = master("inspect", ssd).stdout
    assert "first.count -> second.k (mapped: 0 to 5, 1 to 7; others pass)" in shown, shown
    assert "first.x -> second.p (times 100000, plus 0)" in shown, shown


def test_an_offset_unit_converts_and_suppress_passes_the_value_as_it_is(tmp_path):
    ssd = system(tmp_path, connection("x", "p"), x_unit="degC", p_unit="K")
    out = tmp_path / "t.csv"
    master("run", ssd, "--step", 0.1, "--stop-time", 0.5, "--gauss-seidel", "--output", out)
    r = read_csv(out)
    np.testing.assert_allclose(r["second.p_seen"][1:], np.round(r["time"][1:] / 0.1) + 273.15, rtol=1e-15)
    ssd = system(tmp_path, connection("x", "p", extra=' suppressUnitConversion="true"'), x_unit="degC", p_unit="K")
    master("run", ssd, "--step", 0.1, "--stop-time", 0.5, "--gauss-seidel", "--output", out)
    np.testing.assert_allclose(read_csv(out)["second.p_seen"][1:], np.round(read_csv(out)["time"][1:] / 0.1))


def test_connections_that_do_not_fit_are_refused_with_the_reason(tmp_path):
    cases = [
        (connection("x", "p"), {"x_unit": "bar", "p_unit": "K"}, "the units bar and K measure different quantities"),
        (connection("x", "p"), {"x_unit": "psi", "p_unit": "Pa"}, "give no BaseUnit"),
        (connection("count", "k", '<ssc:BooleanMappingTransformation/>'), {},
         "a BooleanMappingTransformation maps Boolean values, but the output is Integer and the input Integer"),
        (connection("count", "k", '<ssc:IntegerMappingTransformation><ssc:MapEntry source="1" target="2"/>'
                                  '<ssc:MapEntry source="1" target="3"/></ssc:IntegerMappingTransformation>'), {},
         "the source 1 is mapped twice"),
        (connection("count", "k", '<ssc:IntegerMappingTransformation><ssc:MapEntry source="1.5" target="2"/>'
                                  '</ssc:IntegerMappingTransformation>'), {}, 'MapEntry source "1.5" is not an Integer'),
        (connection("odd", "flag", '<ssc:BooleanMappingTransformation><ssc:MapEntry source="yes" target="true"/>'
                                   '</ssc:BooleanMappingTransformation>'), {}, 'MapEntry source "yes" is not true or false'),
        (connection("x", "p", extra=' suppressUnitConversion="maybe"'), {}, 'suppressUnitConversion "maybe"'),
    ]
    for text, units, words in cases:
        ssd = system(tmp_path, text, **units)
        result = master("run", ssd, "--step", 0.1, "--output", tmp_path / "x.csv", check=False)
        refused(result, words)


ENUMERATION_MAPPED = connection("count", "k", '<ssc:EnumerationMappingTransformation>'
                                '<ssc:MapEntry source="idle" target="off"/></ssc:EnumerationMappingTransformation>')


def test_an_enumeration_mapping_maps_items_by_name(tmp_path):
    ssd = system(tmp_path, ENUMERATION_MAPPED, enumerations=True)
    out = tmp_path / "e.csv"
    master("run", ssd, "--step", 0.1, "--stop-time", 1, "--gauss-seidel", "--output", out)
    r = read_csv(out)
    count = np.round(r["time"] / 0.1).astype(int) % 3
    # idle (0) -> off (10) by its entry; run (1) and stop (2) by name -> 20 and 30; echo = k, flag false.
    np.testing.assert_array_equal(r["second.echo"][1:], np.array([10, 20, 30])[count][1:])
    for inner, words in [
        ('<ssc:MapEntry source="walk" target="off"/>', 'the output\'s enumeration has no item "walk"; its items are idle, run, stop'),
        ('<ssc:MapEntry source="idle" target="sleep"/>', 'the input\'s enumeration has no item "sleep"'),
    ]:
        text = connection("count", "k", f"<ssc:EnumerationMappingTransformation>{inner}</ssc:EnumerationMappingTransformation>")
        refused(master("run", system(tmp_path, text, enumerations=True), "--step", 0.1, "--output", tmp_path / "x.csv",
                       check=False), words)
    # Without enumeration types the mapping has nothing to map by.
    refused(master("run", system(tmp_path, ENUMERATION_MAPPED), "--step", 0.1, "--output", tmp_path / "x.csv", check=False),
            "needs Enumeration variables with a declared type")


def test_an_enumeration_parameter_takes_an_item_name_or_value(tmp_path):
    ssd = system(tmp_path, connection("x", "p"), enumerations=True)
    bound = lambda *args: [v["bound"] for v in json.loads(master("inspect", ssd, "--json", *args).stdout)["components"][1]
                           ["variables"] if v["name"] == "mode"]
    assert bound() == [None]
    for text in ["run", "20"]:
        done = master("run", ssd, "--step", 0.1, "--stop-time", 0.2, "--param", f"second.mode={text}",
                      "--output", tmp_path / "x.csv", check=False)
        assert done.returncode == 0, done.stderr
    refused(master("run", ssd, "--step", 0.1, "--param", "second.mode=walk", "--output", tmp_path / "x.csv", check=False),
            "the valid values are off (10), run (20), stop (30), idle (40)")
    ssv = tmp_path / "first.ssv"
    with_binding = ssd.read_text().replace('<ssd:Component name="second" source="switch.fmu"/>',
                                           '<ssd:Component name="second" source="switch.fmu"><ssd:ParameterBindings>'
                                           '<ssd:ParameterBinding source="first.ssv"/></ssd:ParameterBindings></ssd:Component>')
    ssd.write_text(with_binding)
    for value, words in [("stop", None), ("walk", "no item of the enumeration")]:
        ssv.write_text('<?xml version="1.0" encoding="UTF-8"?>\n<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/'
                       'SystemStructureParameterValues" version="1.0" name="p"><ssv:Parameters><ssv:Parameter name="mode">'
                       f'<ssv:Enumeration value="{value}"/></ssv:Parameter></ssv:Parameters></ssv:ParameterSet>')
        if words is None:
            assert bound() == ["30"]
        else:
            refused(master("inspect", ssd, check=False), words)


GAIN_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping" version="1.0" name="mapped">
  <ssd:System name="mapped">
    <ssd:Elements>
      <ssd:Component name="amp" source="gain.fmu">
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="values.ssv">
            {mapping}
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>
  </ssd:System>
</ssd:SystemStructureDescription>
"""

VALUES = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="v">
  <ssv:Parameters>
    <ssv:Parameter name="amplification"><ssv:Real value="1.5"/></ssv:Parameter>
    <ssv:Parameter name="k"><ssv:Real value="100"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""

ENTRIES = """<ssm:MappingEntry source="amplification" target="k">
  <ssc:LinearTransformation factor="2" offset="0.25"/>
</ssm:MappingEntry>"""


def gain_system(tmp_path, mapping):
    shutil.copy(REPO / "target" / "test-fmus" / "gain.fmu", tmp_path / "gain.fmu")
    (tmp_path / "values.ssv").write_text(VALUES)
    path = tmp_path / "mapped.ssd"
    path.write_text(GAIN_SSD.replace("{mapping}", mapping))
    return path


def test_a_parameter_mapping_renames_and_transforms_and_drops_what_it_does_not_map(tmp_path):
    inline = f"<ssd:ParameterMapping><ssm:ParameterMapping version=\"1.0\">{ENTRIES}</ssm:ParameterMapping></ssd:ParameterMapping>"
    (tmp_path / "m.ssm").write_text('<?xml version="1.0" encoding="UTF-8"?>\n<ssm:ParameterMapping '
                                    'xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping" '
                                    'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0">'
                                    f"{ENTRIES}</ssm:ParameterMapping>\n")
    for mapping in [inline, '<ssd:ParameterMapping source="m.ssm"/>']:
        ssd = gain_system(tmp_path, mapping)
        out = tmp_path / "g.csv"
        master("run", ssd, "--stop-time", 0.05, "--output", out)
        # k = 2 * 1.5 + 0.25 from "amplification"; the .ssv's own k = 100 is not mapped, so not applied.
        np.testing.assert_allclose(read_csv(out)["amp.y"], 3.25 * 1.0)
        assert "amp" in master("inspect", ssd).stdout
    for entries, words in [
        ('<ssm:MappingEntry source="gain" target="k"/>', 'no parameter "gain"; it has amplification, k'),
        ('<ssm:MappingEntry source="amplification" target="k"/><ssm:MappingEntry source="k" target="k"/>',
         "another entry already maps to k"),
        ('<ssm:MappingEntry source="amplification" target="k"><ssc:IntegerMappingTransformation/></ssm:MappingEntry>',
         "one transformation that fits a Real parameter"),
    ]:
        ssd = gain_system(tmp_path, inline.replace(ENTRIES, entries))
        result = master("run", ssd, "--stop-time", 0.05, "--output", tmp_path / "x.csv", check=False)
        refused(result, words)


def test_a_parameter_value_in_another_unit_is_converted_or_refused(tmp_path):
    shutil.copy(fmu_path("valve"), tmp_path / "valve.fmu")
    ssd = tmp_path / "v.ssd"
    ssd.write_text(GAIN_SSD.replace('name="amp" source="gain.fmu"', 'name="v" source="valve.fmu"').replace("{mapping}", ""))

    def bound(value, unit, units):
        (tmp_path / "values.ssv").write_text(f"""<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0" name="v">
  <ssv:Parameters><ssv:Parameter name="p_supply"><ssv:Real value="{value}" unit="{unit}"/></ssv:Parameter></ssv:Parameters>
  <ssc:Units>{units}</ssc:Units>
</ssv:ParameterSet>
""")
        return master("inspect", ssd, "--json", check=False)

    bar = '<ssc:Unit name="bar"><ssc:BaseUnit kg="1" m="-1" s="-2" factor="100000"/></ssc:Unit>'
    result = bound(6.5, "bar", bar)
    assert result.returncode == 0, result.stderr
    (valve,) = json.loads(result.stdout)["components"]
    assert [v["bound"] for v in valve["variables"] if v["name"] == "p_supply"] == ["650000"]
    for unit, units, words in [("bar", "", "no BaseUnit defines both units"),
                               ("m", '<ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>', "m and Pa measure different quantities")]:
        result = bound(6.5, unit, units)
        refused(result, words)


CONNECTED_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="outer">
  <ssd:System name="outer">
    <ssd:Connectors>
      <ssd:Connector name="reference" kind="input"><ssc:Real/></ssd:Connector>
      <ssd:Connector name="gain" kind="parameter"><ssc:Real/></ssd:Connector>
      <ssd:Connector name="result" kind="output"><ssc:Real/></ssd:Connector>
    </ssd:Connectors>
    <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
      <ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
        <ssv:Parameter name="gain"><ssv:Real value="4"/></ssv:Parameter>
      </ssv:Parameters></ssv:ParameterSet>
    </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="a" source="gain.fmu"/>
      <ssd:Component name="b" source="gain.fmu"/>
    </ssd:Elements>
    <ssd:Connections>
      {connections}
    </ssd:Connections>
  </ssd:System>
</ssd:SystemStructureDescription>
"""

SYSTEM_CONNECTIONS = """<ssd:Connection startConnector="reference" endElement="a" endConnector="r"/>
      <ssd:Connection startConnector="reference" endElement="b" endConnector="r"/>
      <ssd:Connection startConnector="gain" endElement="a" endConnector="k"/>
      <ssd:Connection startElement="b" startConnector="y" endConnector="result"/>"""


def connected_system(tmp_path, connections=SYSTEM_CONNECTIONS):
    shutil.copy(REPO / "target" / "test-fmus" / "gain.fmu", tmp_path / "gain.fmu")
    path = tmp_path / "outer.ssd"
    path.write_text(CONNECTED_SSD.replace("{connections}", connections))
    return path


def test_system_connectors_feed_inputs_bind_parameters_and_give_outputs(tmp_path):
    ssd = connected_system(tmp_path)
    inputs = tmp_path / "in.csv"
    inputs.write_text("time,reference\n0,2.5\n1,2.5\n")
    out = tmp_path / "o.csv"
    master("run", ssd, "--input", inputs, "--stop-time", 0.05, "--step", 0.01, "--output", out)
    r = read_csv(out)
    np.testing.assert_allclose(r["a.y"], 4 * 2.5)        # the system's gain reached a.k
    np.testing.assert_allclose(r["b.y"], 2 * 2.5)        # b keeps its own k = 2
    np.testing.assert_array_equal(r["result"], r["b.y"])
    shown = master("inspect", ssd).stdout
    assert "reference -> a.r" in shown and "b.y -> result" in shown and "a.k" in shown, shown
    assert "unconnected inputs: reference, a.u, b.u" in shown, shown
    # Packed as one FMU, the system's connectors are its inputs and outputs.
    master("pack", ssd, "--out", tmp_path / "p.fmu")
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(tmp_path / "p.fmu")) == []
    signal = np.array([(0.0, 2.5), (1.0, 2.5)], dtype=[("time", "f8"), ("reference", "f8")])
    packed = simulate_fmu(str(tmp_path / "p.fmu"), stop_time=0.05, output_interval=0.01, input=signal,
                          output=["result", "a.y"])
    np.testing.assert_allclose(packed["result"], r["result"])
    np.testing.assert_allclose(packed["a.y"], r["a.y"])
    for connections, words in [
        ('<ssd:Connection startConnector="nothing" endElement="a" endConnector="r"/>', "the system has no connector nothing"),
        ('<ssd:Connection startConnector="result" endElement="a" endConnector="r"/>', "starts at the system's output result"),
        ('<ssd:Connection startConnector="gain" endElement="a" endConnector="r"/>', "cannot feed a.r (causality input)"),
        ('<ssd:Connection startConnector="reference" endConnector="result"/>', "joins two system connectors"),
        ('<ssd:Connection startConnector="reference" endElement="a" endConnector="r"/>', "the system's parameter gain is connected to nothing"),
    ]:
        result = master("run", connected_system(tmp_path, connections), check=False)
        refused(result, words)


NESTED_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="top">
  <ssd:System name="top">
    <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
      <ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
        <ssv:Parameter name="inner.amp.k"><ssv:Real value="3"/></ssv:Parameter>
        <ssv:Parameter name="inner.gain"><ssv:Real value="5"/></ssv:Parameter>
      </ssv:Parameters></ssv:ParameterSet>
    </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="source" source="gain.fmu"/>
      <ssd:System name="inner">
        <ssd:Connectors>
          <ssd:Connector name="in" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="out" kind="output"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="gain" kind="parameter"><ssc:Real/></ssd:Connector>
        </ssd:Connectors>
        <ssd:Elements>
          <ssd:Component name="amp" source="gain.fmu"/>
          <ssd:Component name="second" source="gain.fmu"/>
        </ssd:Elements>
        <ssd:Connections>
          <ssd:Connection startConnector="in" endElement="amp" endConnector="r"/>
          <ssd:Connection startElement="amp" startConnector="y" endElement="second" endConnector="r"/>
          <ssd:Connection startConnector="gain" endElement="second" endConnector="k"/>
          <ssd:Connection startElement="second" startConnector="y" endConnector="out"/>
        </ssd:Connections>
      </ssd:System>
      <ssd:Component name="sink" source="gain.fmu"/>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="source" startConnector="y" endElement="inner" endConnector="in">
        <ssc:LinearTransformation factor="0.5"/>
      </ssd:Connection>
      <ssd:Connection startElement="inner" startConnector="out" endElement="sink" endConnector="r"/>
    </ssd:Connections>
  </ssd:System>
</ssd:SystemStructureDescription>
"""


def test_a_nested_system_is_flattened_with_its_connectors_bindings_and_transformations(tmp_path):
    shutil.copy(REPO / "target" / "test-fmus" / "gain.fmu", tmp_path / "gain.fmu")
    ssd = tmp_path / "nested.ssd"
    ssd.write_text(NESTED_SSD)
    shown = master("inspect", ssd).stdout
    for line in ["source.y -> inner.amp.r (times 0.5, plus 0)", "inner.amp.y -> inner.second.r",
                 "inner.second.y -> sink.r"]:
        assert line in shown, shown
    out = tmp_path / "n.csv"
    master("run", ssd, "--stop-time", 0.05, "--step", 0.01, "--gauss-seidel", "--output", out)
    r = read_csv(out)
    # source: 2*(r = 1) = 2; inner.amp: k = 3 from the top's binding, r = 0.5*2 = 1, y = 3;
    # inner.second: k = 5 through the inner system's parameter connector, y = 15; sink: 2*15 = 30.
    np.testing.assert_allclose(r["source.y"][1:], 2)
    np.testing.assert_allclose(r["inner.amp.y"][1:], 3)
    np.testing.assert_allclose(r["inner.second.y"][1:], 15)
    np.testing.assert_allclose(r["sink.y"][1:], 30)
    broken = NESTED_SSD.replace('endElement="inner" endConnector="in"', 'endElement="inner" endConnector="missing"')
    ssd.write_text(broken)
    refused(master("run", ssd, check=False), "nested system inner's input missing feeds nothing inside")


DICTIONARY_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssb="http://ssp-standard.org/SSP1/SystemStructureSignalDictionary" version="1.0" name="bus">
  <ssd:System name="bus">
    <ssd:Elements>
      <ssd:Component name="source" source="gain.fmu"/>
      <ssd:SignalDictionaryReference name="out" dictionary="signals">
        <ssd:Connectors><ssd:Connector name="level" kind="inout"><ssc:Real/></ssd:Connector></ssd:Connectors>
      </ssd:SignalDictionaryReference>
      <ssd:SignalDictionaryReference name="in" dictionary="signals"/>
      <ssd:Component name="near" source="gain.fmu"/>
      <ssd:System name="inner">
        <ssd:Elements>
          <ssd:SignalDictionaryReference name="tap" dictionary="signals"/>
          <ssd:Component name="far" source="gain.fmu"/>
        </ssd:Elements>
        <ssd:Connections>
          <ssd:Connection startElement="tap" startConnector="level" endElement="far" endConnector="r">
            <ssc:LinearTransformation factor="10"/>
          </ssd:Connection>
        </ssd:Connections>
      </ssd:System>
    </ssd:Elements>
    <ssd:Connections>
      {connections}
    </ssd:Connections>
    <ssd:SignalDictionaries>
      {dictionary}
    </ssd:SignalDictionaries>
  </ssd:System>
</ssd:SystemStructureDescription>
"""

BUS = """<ssd:Connection startElement="source" startConnector="y" endElement="out" endConnector="level"/>
      <ssd:Connection startElement="in" startConnector="level" endElement="near" endConnector="r"/>"""

ENTRIES_SSB = '<ssb:DictionaryEntry name="level"><ssc:Real/></ssb:DictionaryEntry><ssb:DictionaryEntry name="spare"><ssc:Real/></ssb:DictionaryEntry>'


def dictionary_system(tmp_path, connections=BUS, dictionary=None):
    shutil.copy(REPO / "target" / "test-fmus" / "gain.fmu", tmp_path / "gain.fmu")
    if dictionary is None:
        dictionary = f'<ssd:SignalDictionary name="signals"><ssb:SignalDictionary version="1.0">{ENTRIES_SSB}</ssb:SignalDictionary></ssd:SignalDictionary>'
    path = tmp_path / "bus.ssd"
    path.write_text(DICTIONARY_SSD.replace("{connections}", connections).replace("{dictionary}", dictionary))
    return path


def test_a_signal_dictionary_carries_each_entry_from_its_writer_to_every_reader(tmp_path):
    (tmp_path / "signals.ssb").write_text('<?xml version="1.0" encoding="UTF-8"?>\n<ssb:SignalDictionary '
                                          'xmlns:ssb="http://ssp-standard.org/SSP1/SystemStructureSignalDictionary" '
                                          'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0">'
                                          f'{ENTRIES_SSB}</ssb:SignalDictionary>\n')
    for dictionary in [None, '<ssd:SignalDictionary name="signals" source="signals.ssb"/>']:
        ssd = dictionary_system(tmp_path, dictionary=dictionary)
        shown = master("inspect", ssd).stdout
        # The nested system's reference finds the outer dictionary; its transformation stays.
        assert "source.y -> near.r" in shown and "source.y -> inner.far.r (times 10, plus 0)" in shown, shown
        out = tmp_path / "bus.csv"
        master("run", ssd, "--stop-time", 0.03, "--step", 0.01, "--gauss-seidel", "--output", out)
        r = read_csv(out)
        np.testing.assert_allclose(r["source.y"][1:], 2)       # 2*(1 - 0)
        np.testing.assert_allclose(r["near.y"][1:], 4)         # 2*2
        np.testing.assert_allclose(r["inner.far.y"][1:], 40)   # 2*(10*2)
        done = subprocess.run([str(REPO / "target" / "release" / "master"), "validate", str(ssd)], capture_output=True, text=True)
        assert done.returncode == 0, done.stdout + done.stderr
    for connections, dictionary, words in [
        (BUS.replace('endConnector="level"', 'endConnector="height"', 1), None,
         "reference out has no entry height; its dictionary's entries are level, spare"),
        (BUS + '\n<ssd:Connection startElement="near" startConnector="y" endElement="in" endConnector="level"/>', None,
         "signal dictionary entry level has more than one writer"),
        (BUS.split("\n")[1], None, "signal dictionary entry level is read but nothing writes it"),
        (BUS, '<ssd:SignalDictionary name="other"/>', 'names the dictionary "signals", which neither its system nor any enclosing one defines'),
        (BUS.replace('<ssd:Connection startElement="source" startConnector="y" endElement="out"',
                     '<ssd:Connection startElement="in" startConnector="spare" endElement="out"'), None,
         "joins two signal dictionary connectors"),
    ]:
        refused(master("run", dictionary_system(tmp_path, connections, dictionary), check=False), words)


def once_per_process_gain(path):
    """The gain FMU, declaring canBeInstantiatedOnlyOncePerProcess."""
    with zipfile.ZipFile(REPO / "target" / "test-fmus" / "gain.fmu") as src, zipfile.ZipFile(path, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                assert 'canBeInstantiatedOnlyOncePerProcess="false"' in text
                data = text.replace('canBeInstantiatedOnlyOncePerProcess="false"',
                                    'canBeInstantiatedOnlyOncePerProcess="true"').encode()
            dst.writestr(item, data)


def test_an_fmu_that_allows_one_instance_per_process_gets_one(tmp_path):
    ssd = connected_system(tmp_path)
    master("pack", ssd, "--out", tmp_path / "two.fmu")
    from fmpy import read_model_description
    assert not read_model_description(str(tmp_path / "two.fmu")).coSimulation.canBeInstantiatedOnlyOncePerProcess
    once_per_process_gain(tmp_path / "gain.fmu")
    refused(master("run", ssd, "--stop-time", 0.05, "--step", 0.01, check=False),
            'gain.fmu declares canBeInstantiatedOnlyOncePerProcess="true", and its instance "a" is alive')
    # One instance runs; packed, the system declares the same of itself.
    single = tmp_path / "single.ssd"
    single.write_text(CONNECTED_SSD.replace('      <ssd:Component name="b" source="gain.fmu"/>\n', "").replace(
        "{connections}", '<ssd:Connection startConnector="gain" endElement="a" endConnector="k"/>'
                         '<ssd:Connection startElement="a" startConnector="y" endConnector="result"/>'))
    master("run", single, "--stop-time", 0.05, "--step", 0.01, "--output", tmp_path / "o.csv")
    np.testing.assert_allclose(read_csv(tmp_path / "o.csv")["result"][1:], 4 * 1.0)
    master("pack", single, "--out", tmp_path / "one.fmu")
    assert read_model_description(str(tmp_path / "one.fmu")).coSimulation.canBeInstantiatedOnlyOncePerProcess
    # A study's threads share the process: refused; one job runs every case.
    study = tmp_path / "study.toml"
    study.write_text(f'system = "{single}"\nstop_time = 0.05\nstep = 0.01\n[[grid]]\nvariable = "a.k"\nvalues = [1.0, 3.0]\n'
                     '[[metric]]\nname = "y"\nkind = "final"\nsignal = "a.y"\n')
    refused(master("study", study, "--out", tmp_path / "threads", "--jobs", 2, check=False),
            "cannot run on threads of one process")
    master("study", study, "--out", tmp_path / "serial", "--jobs", 1)
    with open(tmp_path / "serial" / "results.csv") as f:
        finals = [float(row["y"]) for row in csv.DictReader(f)]
    assert finals == [1.0, 3.0], finals
