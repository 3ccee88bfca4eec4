<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="tube" guid="{a5806b63-1d3c-5bf9-adbc-10e971302ed1}" description="Pneumatic tube as a transmission line (TLM ports at both ends), with lag compensation for Jacobi masters" version="0.1.0" generationTool="fmi2-export 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="tube" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="K">
      <BaseUnit K="1"/>
    </Unit>
    <Unit name="Pa">
      <BaseUnit kg="1" m="-1" s="-2"/>
    </Unit>
    <Unit name="Pa.s">
      <BaseUnit kg="1" m="-1" s="-1"/>
    </Unit>
    <Unit name="Pa.s/kg">
      <BaseUnit m="-1" s="-1"/>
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
    <ScalarVariable name="p_a" valueReference="1" description="Pressure reported at end a (valve side); &lt;= 0: unconnected, a closed end" causality="input" variability="continuous">
      <Real unit="Pa" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mdot_a" valueReference="2" description="Mass flow into the tube at end a" causality="input" variability="continuous">
      <Real unit="kg/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="p_b" valueReference="3" description="Pressure reported at end b (cylinder side); &lt;= 0: unconnected, a closed end" causality="input" variability="continuous">
      <Real unit="Pa" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mdot_b" valueReference="4" description="Mass flow into the tube at end b" causality="input" variability="continuous">
      <Real unit="kg/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="c_a" valueReference="5" description="Wave arriving at end a" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa"/>
    </ScalarVariable>
    <ScalarVariable name="c_b" valueReference="6" description="Wave arriving at end b" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa"/>
    </ScalarVariable>
    <ScalarVariable name="Zc" valueReference="7" description="Characteristic impedance c/A for mass flow" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa.s/kg"/>
    </ScalarVariable>
    <ScalarVariable name="m_air" valueReference="8" description="Absolute air mass in the tube, including what is in transit in the coupling" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg"/>
    </ScalarVariable>
    <ScalarVariable name="length" valueReference="9" description="Tube length" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.55"/>
    </ScalarVariable>
    <ScalarVariable name="diameter" valueReference="10" description="Inner diameter" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.004"/>
    </ScalarVariable>
    <ScalarVariable name="T" valueReference="11" description="Air temperature" causality="parameter" variability="fixed" initial="exact">
      <Real unit="K" start="293.15"/>
    </ScalarVariable>
    <ScalarVariable name="mu" valueReference="12" description="Dynamic viscosity" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Pa.s" start="1.81e-5"/>
    </ScalarVariable>
    <ScalarVariable name="model" valueReference="13" description="0: distributed TLM segments with laminar resistance; 1: delay with attenuation (Richer &amp; Hurmuzlu); 2: lumped second-order network" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="2" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="friction" valueReference="14" description="Wall friction of model 0: 0 steady laminar, 1 laminar with its frequency dependence (Womersley)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="1" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="heat_transfer" valueReference="15" description="Heat transfer to the wall in model 0 (isothermal at DC, isentropic at high frequency); off: isentropic" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="n_segments" valueReference="16" description="Number of segments of model 0; 0: automatic, segments of at most a quarter wavelength at 1 kHz (2 to 20)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="1000" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="p_init" valueReference="17" description="Initial uniform pressure; &lt;= 0 adopts the first valid end pressure (p_b before p_a)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Pa" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="lag_compensation" valueReference="18" description="Take the Jacobi master&apos;s one-step lag off the tube&apos;s delay; off for a Gauss-Seidel master" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="9" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="6" dependencies="2 4 18" dependenciesKind="dependent dependent dependent"/>
      <Unknown index="7" dependencies="2 4 18" dependenciesKind="dependent dependent dependent"/>
      <Unknown index="8" dependencies="11 12" dependenciesKind="dependent dependent"/>
      <Unknown index="9" dependencies="2 4 10 11 12 18" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
