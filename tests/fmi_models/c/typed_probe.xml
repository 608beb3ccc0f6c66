<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="typed_probe" guid="{7e1c2b9a-typed-probe-0001}"
  description="hand-written test FMU: typed variables, discrete inputs, termination"
  generationTool="cosim tests (hand-written C)" variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="typed_probe" canNotUseMemoryManagementFunctions="true"/>
  <CoSimulation modelIdentifier="typed_probe" canHandleVariableCommunicationStepSize="true"
    canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="Mode">
      <Enumeration>
        <Item name="off" value="1"/>
        <Item name="slow" value="2"/>
        <Item name="fast" value="3"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="Level">
      <Enumeration>
        <Item name="low" value="1"/>
        <Item name="high" value="2"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="exact" description="state"><Real unit="m" start="0"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="der(x)" valueReference="1" causality="local" variability="continuous" initial="calculated"><Real unit="m/s" derivative="1"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="u" valueReference="2" causality="input" variability="continuous" description="continuous input"><Real unit="m/s" start="0"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="ud" valueReference="3" causality="input" variability="discrete" description="discrete Real input (no unit)"><Real start="0"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="t_end" valueReference="4" causality="parameter" variability="fixed" description="the model ends here"><Real unit="s" start="1e9" min="0"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="bias" valueReference="5" causality="parameter" variability="tunable"><Real unit="m/s" start="1"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="yf" valueReference="6" causality="output" variability="continuous" initial="calculated" description="3 u (no unit)"><Real/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="count" valueReference="0" causality="output" variability="discrete" initial="calculated" description="discrete updates (shares vr 0 with x)"><Integer/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="k_in" valueReference="1" causality="input" variability="discrete"><Integer start="0"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="k_out" valueReference="2" causality="output" variability="discrete" initial="calculated" description="2 k_in"><Integer/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="mode_in" valueReference="3" causality="input" variability="discrete"><Enumeration declaredType="Mode" start="1"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="mode_out" valueReference="4" causality="output" variability="discrete" initial="calculated"><Enumeration declaredType="Mode"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="b_in" valueReference="0" causality="input" variability="discrete"><Boolean start="false"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="b_out" valueReference="1" causality="output" variability="discrete" initial="calculated" description="not b_in"><Boolean/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="label_in" valueReference="0" causality="input" variability="discrete"><String start="a"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="label_out" valueReference="1" causality="output" variability="discrete" initial="calculated"><String/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="level_in" valueReference="5" causality="input" variability="discrete" description="unused (another enumeration)"><Enumeration declaredType="Level" start="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="7" dependencies="3"/>
      <Unknown index="8" dependencies=""/>
      <Unknown index="10" dependencies="9"/>
      <Unknown index="12" dependencies="11"/>
      <Unknown index="14" dependencies="13"/>
      <Unknown index="16" dependencies="15"/>
    </Outputs>
    <Derivatives>
      <Unknown index="2" dependencies="1 3 4 9 11 13"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="2"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="10"/>
      <Unknown index="12"/>
      <Unknown index="14"/>
      <Unknown index="16"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
