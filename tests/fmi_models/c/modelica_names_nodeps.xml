<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="modelica_names" guid="{7b2d3e21-modelica-names-0001}"
  description="modelica_names without declared dependencies (every output may depend on every input)"
  generationTool="cosim tests (hand-written C)" variableNamingConvention="structured"
  numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="modelica_names" canHandleVariableCommunicationStepSize="true"
    canNotUseMemoryManagementFunctions="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="p_Crane.e[1]" valueReference="0" causality="output" variability="continuous" initial="calculated" description="effort 1 (CraneController's name)"><Real/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="p_Crane.e[2]" valueReference="1" causality="output" variability="continuous" initial="calculated" description="effort 2"><Real/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="p_Crane.e[3]" valueReference="2" causality="output" variability="continuous" initial="calculated" description="effort 3"><Real/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="p_Crane.f[1]" valueReference="3" causality="input" variability="continuous" description="flow 1"><Real start="0"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="p_Crane.f[2]" valueReference="4" causality="input" variability="continuous" description="flow 2"><Real start="0"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="p_Crane.f[3]" valueReference="5" causality="input" variability="continuous" description="flow 3"><Real start="0"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="Spring_Joint.k" valueReference="6" causality="parameter" variability="tunable" description="gain (KnuckleBoomCrane's name)"><Real start="2"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="'my input'" valueReference="7" causality="input" variability="continuous" description="a quoted name with a space"><Real start="0" unit="m/s"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="body.frame_a.r_0[1]" valueReference="8" causality="output" variability="continuous" initial="exact" description="integral of 'my input' (MultiBody's name)"><Real start="0" unit="m"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="der(body.frame_a.r_0[1])" valueReference="9" causality="output" variability="continuous" initial="calculated" description="its derivative"><Real unit="m/s"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="HydraulicCylinder1.AChamber.p.e" valueReference="10" causality="output" variability="continuous" initial="calculated" description="equals Spring_Joint.k"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1"/>
      <Unknown index="2"/>
      <Unknown index="3"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1"/>
      <Unknown index="2"/>
      <Unknown index="3"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
