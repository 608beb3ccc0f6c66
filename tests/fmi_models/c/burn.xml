<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="burn" guid="{3b8f0d2e-burn-0001}"
  description="hand-written test FMU: x' = -a x + u, work Euler substeps per fmi2DoStep"
  generationTool="cosim tests (hand-written C)" variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="burn" canHandleVariableCommunicationStepSize="true"
    canNotUseMemoryManagementFunctions="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="y" valueReference="0" causality="output" variability="continuous" initial="calculated" description="x"><Real/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="u" valueReference="1" causality="input" variability="continuous" description="input"><Real start="0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="a" valueReference="2" causality="parameter" variability="tunable" description="rate"><Real start="1"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="x0" valueReference="3" causality="parameter" variability="fixed" description="initial x"><Real start="1"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="work" valueReference="4" causality="parameter" variability="fixed" description="Euler substeps per step"><Real start="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1" dependencies="4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
