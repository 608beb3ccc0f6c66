<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="osc2_me" guid="{osc2-me-fmi2-0001}"
  description="hand-written FMI 2.0 twin of osc1_me: a damped oscillator with an input"
  generationTool="cosim tests (hand-written C)" variableNamingConvention="structured"
  numberOfEventIndicators="1">
  <ModelExchange modelIdentifier="osc2_me" canNotUseMemoryManagementFunctions="true"/>
  <DefaultExperiment startTime="0" stopTime="10" tolerance="1e-6"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="x" valueReference="0" causality="local" variability="continuous" initial="exact"><Real start="1"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="v" valueReference="1" causality="local" variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="der(x)" valueReference="2" causality="local" variability="continuous"><Real derivative="1"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="der(v)" valueReference="3" causality="local" variability="continuous"><Real derivative="2"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="k" valueReference="4" causality="parameter" variability="fixed"><Real start="4"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="d" valueReference="5" causality="parameter" variability="fixed"><Real start="0.4"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="g" valueReference="6" causality="parameter" variability="fixed"><Real start="2"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="u" valueReference="7" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="y" valueReference="8" causality="output" variability="continuous"><Real/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="yu" valueReference="9" causality="output" variability="continuous"><Real/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="crossings" valueReference="0" causality="output" variability="discrete"><Integer/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="positive" valueReference="0" causality="output" variability="discrete"><Boolean/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="9" dependencies="1"/>
      <Unknown index="10" dependencies="1 8"/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="3" dependencies="2"/>
      <Unknown index="4" dependencies="1 2 8"/>
    </Derivatives>
  </ModelStructure>
</fmiModelDescription>
