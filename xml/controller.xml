<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="controller" guid="{7f1e8c74-c9fb-56ac-9616-cfc7c8ed24f9}" description="Sampled position controller of the pneumatic rig: P, PD or pole/zero cancellation, with valve dead-band compensation" version="0.1.0" generationTool="fmi2-export 0.1.0" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="controller" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="A">
      <BaseUnit A="1"/>
    </Unit>
    <Unit name="A.s/m">
      <BaseUnit m="-1" s="1" A="1"/>
    </Unit>
    <Unit name="A/m">
      <BaseUnit m="-1" A="1"/>
    </Unit>
    <Unit name="Hz">
      <BaseUnit s="-1"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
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
    <ScalarVariable name="x" valueReference="1" description="Measured piston position" causality="input" variability="continuous">
      <Real unit="m" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="v" valueReference="2" description="Measured piston velocity" causality="input" variability="continuous">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="x_ref_in" valueReference="3" description="External reference, used with ref_type = 0" causality="input" variability="continuous">
      <Real unit="m" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="i_ext" valueReference="4" description="Current of the extension valve" causality="output" variability="discrete" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="i_ret" valueReference="5" description="Current of the retraction valve" causality="output" variability="discrete" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="x_ref" valueReference="6" description="Reference at the last sample" causality="output" variability="discrete" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="e" valueReference="7" description="Tracking error x_ref - x at the last sample" causality="output" variability="discrete" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="mode" valueReference="8" description="0: P, 1: PD, 2: pole/zero cancellation" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="2" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="Kp" valueReference="9" description="Proportional gain; also PZ&apos;s DC gain" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A/m" min="0" start="6"/>
    </ScalarVariable>
    <ScalarVariable name="Kd" valueReference="10" description="Derivative gain of PD, on (dr/dt - v)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A.s/m" min="0" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="omega_p" valueReference="11" description="Plant pole frequency PZ cancels (fitted, 0.55 m tubes)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" start="135.7"/>
    </ScalarVariable>
    <ScalarVariable name="zeta_p" valueReference="12" description="Plant pole damping PZ cancels" causality="parameter" variability="fixed" initial="exact">
      <Real min="0" start="0.1472"/>
    </ScalarVariable>
    <ScalarVariable name="omega_d" valueReference="13" description="PZ&apos;s new pole frequency; &lt;= 0 means 3*omega_p" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="zeta_d" valueReference="14" description="PZ&apos;s new pole damping" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.7"/>
    </ScalarVariable>
    <ScalarVariable name="i_center" valueReference="15" description="Current that closes the valves" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="i_max" valueReference="16" description="Largest current" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="i_deadband" valueReference="17" description="Dead-band compensation added in the direction of u; 0 turns it off" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A" min="0" start="0.024335"/>
    </ScalarVariable>
    <ScalarVariable name="sample_time" valueReference="18" description="Sampling period; samples at k*sample_time" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" start="2e-4"/>
    </ScalarVariable>
    <ScalarVariable name="ref_type" valueReference="19" description="0: external x_ref_in, 1: sine, 2: step" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="2" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="ref_offset" valueReference="20" description="Reference offset" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="ref_amplitude" valueReference="21" description="Sine amplitude, or the step&apos;s height" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="0.02"/>
    </ScalarVariable>
    <ScalarVariable name="ref_frequency" valueReference="22" description="Sine frequency" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Hz" min="0" start="1"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="5" dependencies="2 3 4 9 10 11 12 13 14 15 16 17 18 20 21 22 23" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="6" dependencies="2 3 4 9 10 11 12 13 14 15 16 17 18 20 21 22 23" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="7" dependencies="4 20 21 22 23" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="8" dependencies="2 4 20 21 22 23" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
