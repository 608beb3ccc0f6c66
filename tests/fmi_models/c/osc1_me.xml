<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="1.0" modelName="osc1_me" modelIdentifier="osc1_me"
  guid="{osc1-me-fmi1-0001}" description="hand-written FMI 1.0 model exchange test FMU: a damped oscillator with an input"
  generationTool="cosim tests (hand-written C)" variableNamingConvention="structured"
  numberOfContinuousStates="2" numberOfEventIndicators="1">
  <DefaultExperiment startTime="0" stopTime="10" tolerance="1e-6"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" description="position" causality="internal"><Real start="1" fixed="true"/></ScalarVariable>
    <ScalarVariable name="v" valueReference="1" description="velocity" causality="internal"><Real start="0" fixed="true"/></ScalarVariable>
    <ScalarVariable name="der(x)" valueReference="2" causality="internal"><Real/></ScalarVariable>
    <ScalarVariable name="der(v)" valueReference="3" causality="internal"><Real/></ScalarVariable>
    <ScalarVariable name="k" valueReference="4" description="stiffness" variability="parameter"><Real start="4"/></ScalarVariable>
    <ScalarVariable name="d" valueReference="5" description="damping" variability="parameter"><Real start="0.4"/></ScalarVariable>
    <ScalarVariable name="g" valueReference="6" description="feedthrough gain" variability="parameter"><Real start="2"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="7" description="force" causality="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="8" description="x" causality="output"><Real/><DirectDependency/></ScalarVariable>
    <ScalarVariable name="yu" valueReference="9" description="x + g u" causality="output"><Real/><DirectDependency><Name>u</Name></DirectDependency></ScalarVariable>
    <ScalarVariable name="crossings" valueReference="0" description="sign changes of x" variability="discrete" causality="output"><Integer start="0"/><DirectDependency/></ScalarVariable>
    <ScalarVariable name="positive" valueReference="0" description="x &gt; 0" variability="discrete" causality="output"><Boolean start="true"/><DirectDependency/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>
