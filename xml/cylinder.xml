<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="cylinder" guid="{754a5cc3-d192-5c8d-938c-77f49b1718fb}" description="Double-acting pneumatic cylinder: chambers with an energy equation (or polytropic) on transmission-line ports, viscous and Coulomb friction, end stops" version="0.1.0" generationTool="fmi2-export 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="cylinder" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="K">
      <BaseUnit K="1"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N.s/m">
      <BaseUnit kg="1" s="-1"/>
    </Unit>
    <Unit name="N/m">
      <BaseUnit kg="1" s="-2"/>
    </Unit>
    <Unit name="Pa">
      <BaseUnit kg="1" m="-1" s="-2"/>
    </Unit>
    <Unit name="Pa.s/kg">
      <BaseUnit m="-1" s="-1"/>
    </Unit>
    <Unit name="W/(m2.K)">
      <BaseUnit kg="1" s="-3" K="-1"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="kg/s">
      <BaseUnit kg="1" s="-1"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="m3">
      <BaseUnit m="3"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Initialization, parameter adoption and other model events (debug)"/>
    <Category name="logCalls" description="Every fmi2 function call (debug)"/>
    <Category name="logStatusWarning" description="Messages with status fmi2Warning"/>
    <Category name="logStatusDiscard" description="Messages with status fmi2Discard"/>
    <Category name="logStatusError" description="Messages with status fmi2Error"/>
    <Category name="logStatusFatal" description="Messages with status fmi2Fatal"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="2e-4"/>
  <ModelVariables>
    <ScalarVariable name="time" valueReference="0" description="Simulation time" causality="independent" variability="continuous">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="c_a" valueReference="1" description="Wave arriving at port A" causality="input" variability="continuous">
      <Real unit="Pa" start="101325"/>
    </ScalarVariable>
    <ScalarVariable name="Zc_a" valueReference="2" description="Line impedance at port A; &lt;= 0 closes the port" causality="input" variability="continuous">
      <Real unit="Pa.s/kg" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="c_b" valueReference="3" description="Wave arriving at port B" causality="input" variability="continuous">
      <Real unit="Pa" start="101325"/>
    </ScalarVariable>
    <ScalarVariable name="Zc_b" valueReference="4" description="Line impedance at port B; &lt;= 0 closes the port" causality="input" variability="continuous">
      <Real unit="Pa.s/kg" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="F_load" valueReference="5" description="External load; positive opposes extension" causality="input" variability="continuous">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="p_a" valueReference="6" description="Pressure in chamber A" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa"/>
    </ScalarVariable>
    <ScalarVariable name="mdot_a" valueReference="7" description="Mass flow out of chamber A into its tube" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <ScalarVariable name="p_b" valueReference="8" description="Pressure in chamber B" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa"/>
    </ScalarVariable>
    <ScalarVariable name="mdot_b" valueReference="9" description="Mass flow out of chamber B into its tube" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <ScalarVariable name="x" valueReference="10" description="Piston position, 0 = retracted" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="v" valueReference="11" description="Piston velocity" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="F_pneumatic" valueReference="12" description="p_a*A_A - p_b*A_B - p_atm*A_rod" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="T_a" valueReference="13" description="Air temperature in chamber A" causality="output" variability="continuous" initial="calculated">
      <Real unit="K"/>
    </ScalarVariable>
    <ScalarVariable name="T_b" valueReference="14" description="Air temperature in chamber B" causality="output" variability="continuous" initial="calculated">
      <Real unit="K"/>
    </ScalarVariable>
    <ScalarVariable name="m_a" valueReference="15" description="Air mass in chamber A" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg"/>
    </ScalarVariable>
    <ScalarVariable name="m_b" valueReference="16" description="Air mass in chamber B" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg"/>
    </ScalarVariable>
    <ScalarVariable name="bore" valueReference="17" description="Bore" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.025"/>
    </ScalarVariable>
    <ScalarVariable name="rod" valueReference="18" description="Rod diameter, less than the bore" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0" start="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="stroke" valueReference="19" description="Stroke" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="V_dead_a" valueReference="20" description="Dead volume of chamber A" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m3" start="5e-6"/>
    </ScalarVariable>
    <ScalarVariable name="V_dead_b" valueReference="21" description="Dead volume of chamber B" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m3" start="5e-6"/>
    </ScalarVariable>
    <ScalarVariable name="mass" valueReference="22" description="Moving mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="b_viscous" valueReference="23" description="Viscous friction" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s/m" min="0" start="20"/>
    </ScalarVariable>
    <ScalarVariable name="F_coulomb" valueReference="24" description="Coulomb friction" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N" min="0" start="5"/>
    </ScalarVariable>
    <ScalarVariable name="v_stribeck" valueReference="25" description="Velocity scale of the tanh regularized Coulomb friction" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="k_stop" valueReference="26" description="End-stop stiffness" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N/m" start="1000000"/>
    </ScalarVariable>
    <ScalarVariable name="b_stop" valueReference="27" description="End-stop damping" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s/m" min="0" start="500"/>
    </ScalarVariable>
    <ScalarVariable name="alpha" valueReference="28" description="Polytropic exponent of compression" causality="parameter" variability="fixed" initial="exact">
      <Real min="1" max="1.67" start="1.2"/>
    </ScalarVariable>
    <ScalarVariable name="alpha_in" valueReference="29" description="Polytropic exponent of charging" causality="parameter" variability="fixed" initial="exact">
      <Real min="1" max="1.67" start="1.4"/>
    </ScalarVariable>
    <ScalarVariable name="alpha_out" valueReference="30" description="Polytropic exponent of discharging" causality="parameter" variability="fixed" initial="exact">
      <Real min="1" max="1.67" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="T" valueReference="31" description="Air temperature" causality="parameter" variability="fixed" initial="exact">
      <Real unit="K" start="293.15"/>
    </ScalarVariable>
    <ScalarVariable name="p_atm" valueReference="32" description="Ambient pressure on the rod" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Pa" start="101325"/>
    </ScalarVariable>
    <ScalarVariable name="x0" valueReference="33" description="Initial position, within the stroke" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="p_a0" valueReference="34" description="Initial pressure in A; &lt;= 0 balances p_b0 and the start F_load" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Pa" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="thermal_model" valueReference="35" description="0: polytropic at constant temperature (Richer &amp; Hurmuzlu), 1: energy equation with wall heat" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="1" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="h_wall" valueReference="36" description="Wall heat-transfer coefficient of the energy equation; 0 is adiabatic" causality="parameter" variability="fixed" initial="exact">
      <Real unit="W/(m2.K)" min="0" start="30"/>
    </ScalarVariable>
    <ScalarVariable name="T_wall" valueReference="37" description="Wall temperature of the energy equation" causality="parameter" variability="fixed" initial="exact">
      <Real unit="K" start="293.15"/>
    </ScalarVariable>
    <ScalarVariable name="p_b0" valueReference="38" description="Initial pressure in B" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Pa" start="401325"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies=""/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="7" dependencies="6 18 19 20 33 34 35 39" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="8" dependencies="2 3 4 5 6 18 19 20 33 34 35 39" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="9" dependencies="6 18 19 20 33 34 35 39" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="10" dependencies="2 3 4 5 6 18 19 20 33 34 35 39" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="11" dependencies="34" dependenciesKind="dependent"/>
      <Unknown index="12" dependencies="" dependenciesKind=""/>
      <Unknown index="13" dependencies="6 18 19 20 33 34 35 39" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="14" dependencies="32" dependenciesKind="dependent"/>
      <Unknown index="15" dependencies="32" dependenciesKind="dependent"/>
      <Unknown index="16" dependencies="6 18 19 20 33 34 35 39" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="17" dependencies="6 18 19 20 33 34 35 39" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
