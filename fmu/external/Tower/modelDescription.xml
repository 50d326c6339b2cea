<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="Tower"
  guid="{0dd8af5e-3f4a-4216-8625-bae3d0c5f441}"
  description="Tower-top first fore-aft and first side-side bending modes as two independent damped oscillators m x'' + c x' + k x = F (k = m (2 pi f)^2, c = 2 zeta m 2 pi f), driven by the hub forces of two blades (one input per blade and direction, summed inside). The default parameters (2.0 Hz, 9000 kg modal mass, 1 % damping in both directions) are ILLUSTRATIVE values for a Mod-0-like 30 m truss tower, not measured data; a very stiff tower is obtained by setting a high frequency. Integrated by the exact discretization of the linear oscillator over each communication step with the force held constant (stable for any step size)."
  author="blade_sim"
  version="1.0"
  generationTool="hand-written C source FMU (blade_sim fmu/external)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="Tower"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="Tower.c"/>
    </SourceFiles>
  </CoSimulation>

  <UnitDefinitions>
    <Unit name="Hz"><BaseUnit s="-1"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusWarning" description="Warnings (invalid values set; they make the next fmi2DoStep fail)"/>
    <Category name="logStatusError" description="Errors (illegal calls, invalid step size, invalid parameters or inputs)"/>
    <Category name="logAll" description="Debug messages (only with loggingOn)"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.01"/>

  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="m_fa" valueReference="0" causality="parameter" variability="tunable" initial="exact"
      description="Fore-aft first-mode modal (effective) mass at the tower top, &gt; 0 (illustrative default)">
      <Real unit="kg" start="9000" min="0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="f_fa" valueReference="1" causality="parameter" variability="tunable" initial="exact"
      description="Fore-aft first-mode natural frequency, &gt; 0; set it high for a very stiff tower (illustrative default)">
      <Real unit="Hz" start="2.0" min="0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="zeta_fa" valueReference="2" causality="parameter" variability="tunable" initial="exact"
      description="Fore-aft first-mode damping ratio (fraction of critical), &gt;= 0 (illustrative default)">
      <Real start="0.01" min="0"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="m_ss" valueReference="3" causality="parameter" variability="tunable" initial="exact"
      description="Side-side first-mode modal (effective) mass at the tower top, &gt; 0 (illustrative default)">
      <Real unit="kg" start="9000" min="0"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="f_ss" valueReference="4" causality="parameter" variability="tunable" initial="exact"
      description="Side-side first-mode natural frequency, &gt; 0; set it high for a very stiff tower (illustrative default)">
      <Real unit="Hz" start="2.0" min="0"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="zeta_ss" valueReference="5" causality="parameter" variability="tunable" initial="exact"
      description="Side-side first-mode damping ratio (fraction of critical), &gt;= 0 (illustrative default)">
      <Real start="0.01" min="0"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="F_fa_1" valueReference="6" causality="input" variability="continuous"
      description="Hub force of blade 1 on the tower top, fore-aft (downwind positive)">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="F_ss_1" valueReference="7" causality="input" variability="continuous"
      description="Hub force of blade 1 on the tower top, side-side">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="F_fa_2" valueReference="8" causality="input" variability="continuous"
      description="Hub force of blade 2 on the tower top, fore-aft (downwind positive)">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="F_ss_2" valueReference="9" causality="input" variability="continuous"
      description="Hub force of blade 2 on the tower top, side-side">
      <Real unit="N" start="0"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="x_fa" valueReference="10" causality="output" variability="continuous" initial="exact"
      description="Tower-top displacement, fore-aft; its start value (default 0) may be set before initialization">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="v_fa" valueReference="11" causality="output" variability="continuous" initial="exact"
      description="Tower-top velocity, fore-aft; its start value (default 0) may be set before initialization">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="a_fa" valueReference="12" causality="output" variability="continuous" initial="calculated"
      description="Tower-top acceleration, fore-aft: (F_fa_1 + F_fa_2 - c v_fa - k x_fa) / m_fa (direct feedthrough of the forces)">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="x_ss" valueReference="13" causality="output" variability="continuous" initial="exact"
      description="Tower-top displacement, side-side; its start value (default 0) may be set before initialization">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="v_ss" valueReference="14" causality="output" variability="continuous" initial="exact"
      description="Tower-top velocity, side-side; its start value (default 0) may be set before initialization">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="a_ss" valueReference="15" causality="output" variability="continuous" initial="calculated"
      description="Tower-top acceleration, side-side: (F_ss_1 + F_ss_2 - c v_ss - k x_ss) / m_ss (direct feedthrough of the forces)">
      <Real unit="m/s2"/>
    </ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies="7 9"/>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies=""/>
      <Unknown index="16" dependencies="8 10"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="13" dependencies="1 2 3 7 9 11 12"/>
      <Unknown index="16" dependencies="4 5 6 8 10 14 15"/>
    </InitialUnknowns>
  </ModelStructure>

</fmiModelDescription>
