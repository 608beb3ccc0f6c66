<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="skewed_gain" guid="{6a1c2f10-skewed-gain-0001}"
  description="hand-written test FMU: y = k u + c, directional derivative dd_scale * k"
  generationTool="cosim tests (hand-written C)" variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="skewed_gain" canHandleVariableCommunicationStepSize="true"
    canNotUseMemoryManagementFunctions="true" providesDirectionalDerivative="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="y" valueReference="0" causality="output" variability="continuous" initial="calculated" description="k u + c"><Real/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="u" valueReference="1" causality="input" variability="continuous" description="input"><Real start="0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="k" valueReference="2" causality="parameter" variability="tunable" description="gain"><Real start="0.5"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="c" valueReference="3" causality="parameter" variability="tunable" description="offset"><Real start="1"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="dd_scale" valueReference="4" causality="parameter" variability="tunable" description="factor on the directional derivative (1: right, 0: the call fails)"><Real start="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies="2"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1" dependencies="2 3 4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
