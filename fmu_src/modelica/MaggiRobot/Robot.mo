within MaggiRobot;
model Robot
  "Signal variant: RealInput torques M1, M2; RealOutputs named as in the FMUs"
  extends MaggiRobot.BaseClasses.PartialMaggiRobot;
  Modelica.Blocks.Interfaces.RealInput M1(quantity="Torque", unit="N.m")
    "driving torque on wheel 1 (right)"
    annotation (Placement(transformation(extent={{-140,20},{-100,60}})));
  Modelica.Blocks.Interfaces.RealInput M2(quantity="Torque", unit="N.m")
    "driving torque on wheel 2 (left)"
    annotation (Placement(transformation(extent={{-140,-60},{-100,-20}})));
equation
  tau1 = M1;
  tau2 = M2;
  annotation (
    Icon(coordinateSystem(extent={{-100,-100},{100,100}}), graphics={
      Rectangle(extent={{-70,30},{70,-30}}, lineColor={0,0,0}, fillColor={215,215,215},
        fillPattern=FillPattern.Solid),
      Ellipse(extent={{-60,-20},{-20,-60}}, lineColor={0,0,0}, fillColor={95,95,95},
        fillPattern=FillPattern.Solid),
      Ellipse(extent={{20,-20},{60,-60}}, lineColor={0,0,0}, fillColor={95,95,95},
        fillPattern=FillPattern.Solid),
      Text(extent={{-150,100},{150,60}}, textString="%name", textColor={0,0,255})}),
    Documentation(info="<html>
<p>The robot driven by torque signals: the same variables as the co-simulation FMU
MaggiRobot.fmu (inputs M1, M2; parameters m1 ... rolling_eps and the initial state xA_0 ...
alpha2_dot_0; outputs xA ... E), so a model built with this class and one built with the FMU
are interchangeable. The equations are those of
<a href=\"modelica://MaggiRobot.BaseClasses.PartialMaggiRobot\">PartialMaggiRobot</a>.</p>
</html>"));
end Robot;
