within MaggiRobot;
model RobotFlange
  "Variant with a rotational flange on each wheel axle, to be driven by motors and gears"
  extends MaggiRobot.BaseClasses.PartialMaggiRobot;
  Modelica.Mechanics.Rotational.Interfaces.Flange_b flange1
    "axle of wheel 1 (right): flange1.phi = alpha1, flange1.tau = the paper's M1"
    annotation (Placement(transformation(extent={{30,-110},{50,-90}})));
  Modelica.Mechanics.Rotational.Interfaces.Flange_a flange2
    "axle of wheel 2 (left): flange2.phi = alpha2, flange2.tau = the paper's M2"
    annotation (Placement(transformation(extent={{-50,-110},{-30,-90}})));
equation
  flange1.phi = alpha1;
  flange2.phi = alpha2;
  tau1 = flange1.tau;
  tau2 = flange2.tau;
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
<p>The robot with a rotational flange on each wheel axle. The flange angle is the wheel's
rotation relative to the frame (alpha1, alpha2) and the flange torque is the driving torque
(the paper's M1, M2), so a motor whose housing is fixed to the frame can be connected through a
gear. The right wheel's flange (flange1, a Flange_b) is drawn under the right wheel, the left
wheel's (flange2, a Flange_a) under the left one.</p>
<p>There is no support connector: the motor housings are grounded to the frame, so the
reaction torque of each motor acts on the frame inside the model. A motor's stator and rotor
mass and their yaw inertia therefore belong in the frame's m4 and Iz4 (and its rotor spin
inertia, reflected through the gear, is added by connecting an Inertia to the flange, as
<a href=\"modelica://MaggiRobot.Examples.MotorGearDrive\">MotorGearDrive</a> does).
Limit: the flange is one-dimensional, so the gyroscopic coupling of a rotor spinning about the
axle with the frame's yaw is neglected (as the paper neglects it for the wheels' drives);
rotor inertia reflected through the gear adds to the wheel's spin inertia exactly.</p>
</html>"));
end RobotFlange;
