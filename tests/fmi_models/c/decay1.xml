<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="1.0" modelName="decay1" modelIdentifier="decay1"
  guid="{3b8f0d2e-decay-1001}"
  description="hand-written trivial FMI 1.0 test FMU: x' = -a x + u, one Euler step per fmiDoStep"
  generationTool="cosim tests (hand-written C)" variableNamingConvention="structured"
  numberOfContinuousStates="0" numberOfEventIndicators="0">
  <DefaultExperiment startTime="0" stopTime="1"/>
  <ModelVariables>
    <ScalarVariable name="y" valueReference="0" description="x" causality="output"><Real/><DirectDependency/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" description="input" causality="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="a" valueReference="2" description="rate" variability="parameter"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="x0" valueReference="3" description="initial x" variability="parameter"><Real start="1"/></ScalarVariable>
  </ModelVariables>
  <Implementation>
    <CoSimulation_StandAlone>
      <Capabilities canHandleVariableCommunicationStepSize="true"
        canNotUseMemoryManagementFunctions="true"/>
    </CoSimulation_StandAlone>
  </Implementation>
</fmiModelDescription>
