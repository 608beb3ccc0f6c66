<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="typed_probe3"
    instantiationToken="{5f0c3a1e-typed-probe3-0001}" generationTool="hand-written test FMU"
    variableNamingConvention="structured">
  <ModelExchange modelIdentifier="typed_probe3"/>
  <CoSimulation modelIdentifier="typed_probe3" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
  </UnitDefinitions>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float32 name="f32_in" valueReference="1" causality="input" start="0"/>
    <Float32 name="f32_out" valueReference="2" causality="output"/>
    <Int8 name="i8_in" valueReference="3" causality="input" variability="discrete" start="0"/>
    <Int8 name="i8_out" valueReference="4" causality="output" variability="discrete"/>
    <UInt16 name="u16_in" valueReference="5" causality="input" variability="discrete" start="0"/>
    <UInt16 name="u16_out" valueReference="6" causality="output" variability="discrete"/>
    <Int64 name="i64_in" valueReference="7" causality="input" variability="discrete" start="0"/>
    <Int64 name="i64_out" valueReference="8" causality="output" variability="discrete"/>
    <UInt64 name="u64_in" valueReference="9" causality="input" variability="discrete" start="0"/>
    <UInt64 name="u64_out" valueReference="10" causality="output" variability="discrete"/>
    <Boolean name="b_in" valueReference="11" causality="input" variability="discrete" start="false"/>
    <Boolean name="b_out" valueReference="12" causality="output" variability="discrete"/>
    <String name="s_in" valueReference="13" causality="input" variability="discrete">
      <Start value=""/>
    </String>
    <String name="s_out" valueReference="14" causality="output" variability="discrete"/>
    <Binary name="blob" valueReference="15" causality="output" variability="discrete"/>
    <Float64 name="A" valueReference="16" causality="parameter" variability="tunable" start="1 2 3 4">
      <Dimension start="2"/>
      <Dimension start="2"/>
    </Float64>
    <Float64 name="v" valueReference="17" causality="input" unit="V" start="0 0">
      <Dimension start="2"/>
    </Float64>
    <Float64 name="w" valueReference="18" causality="output" unit="V">
      <Dimension start="2"/>
    </Float64>
    <Float64 name="x" valueReference="19" causality="output" initial="calculated"/>
    <Float64 name="der(x)" valueReference="20" causality="local" derivative="19"/>
    <Float64 name="x_start" valueReference="21" causality="parameter" variability="fixed" start="1"/>
    <Float64 name="t_end" valueReference="22" causality="parameter" variability="fixed" start="1e300"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2" dependencies="1"/>
    <Output valueReference="4" dependencies="3"/>
    <Output valueReference="6" dependencies="5"/>
    <Output valueReference="8" dependencies="7"/>
    <Output valueReference="10" dependencies="9"/>
    <Output valueReference="12" dependencies="11"/>
    <Output valueReference="14" dependencies="13"/>
    <Output valueReference="15" dependencies="13"/>
    <Output valueReference="18" dependencies="17"/>
    <Output valueReference="19" dependencies=""/>
    <ContinuousStateDerivative valueReference="20"/>
    <InitialUnknown valueReference="2"/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="6"/>
    <InitialUnknown valueReference="8"/>
    <InitialUnknown valueReference="10"/>
    <InitialUnknown valueReference="12"/>
    <InitialUnknown valueReference="14"/>
    <InitialUnknown valueReference="15"/>
    <InitialUnknown valueReference="18"/>
    <InitialUnknown valueReference="19"/>
    <InitialUnknown valueReference="20"/>
  </ModelStructure>
</fmiModelDescription>
