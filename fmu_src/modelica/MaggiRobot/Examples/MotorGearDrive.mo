within MaggiRobot.Examples;
model MotorGearDrive
  "The robot driven through gears by two DC motors with ramped armature voltages"
  extends Modelica.Icons.Example;
  import SI = Modelica.Units.SI;
  parameter Real ratio = 20 "gear ratio motor : wheel";
  parameter SI.MomentOfInertia J_rotor = 2e-5 "rotor inertia of each motor";
  MaggiRobot.RobotFlange robot(rolling_model=1) "the robot, smooth rolling resistance"
    annotation (Placement(transformation(extent={{-10,-10},{10,10}})));
  Modelica.Mechanics.Rotational.Components.IdealGear gear1(ratio=ratio) "gear of wheel 1"
    annotation (Placement(transformation(extent={{40,-10},{20,10}})));
  Modelica.Mechanics.Rotational.Components.IdealGear gear2(ratio=ratio) "gear of wheel 2"
    annotation (Placement(transformation(extent={{-40,-10},{-20,10}})));
  Modelica.Mechanics.Rotational.Components.Inertia rotor1(J=J_rotor) "rotor of motor 1"
    annotation (Placement(transformation(extent={{70,-10},{50,10}})));
  Modelica.Mechanics.Rotational.Components.Inertia rotor2(J=J_rotor) "rotor of motor 2"
    annotation (Placement(transformation(extent={{-70,-10},{-50,10}})));
  MaggiRobot.Examples.Utilities.DCMotor motor1 "motor of wheel 1"
    annotation (Placement(transformation(extent={{100,-10},{80,10}})));
  MaggiRobot.Examples.Utilities.DCMotor motor2 "motor of wheel 2"
    annotation (Placement(transformation(extent={{-100,-10},{-80,10}})));
  Modelica.Blocks.Sources.Ramp voltage1(height=3.4, duration=1, offset=0, startTime=0.5)
    "armature voltage of motor 1 (right): a little more, so the robot turns left"
    annotation (Placement(transformation(extent={{100,30},{80,50}})));
  Modelica.Blocks.Sources.Ramp voltage2(height=3.0, duration=1, offset=0, startTime=0.5)
    "armature voltage of motor 2 (left)"
    annotation (Placement(transformation(extent={{-100,30},{-80,50}})));
equation
  connect(voltage1.y, motor1.v);
  connect(voltage2.y, motor2.v);
  connect(motor1.flange, rotor1.flange_a);
  connect(rotor1.flange_b, gear1.flange_a);
  connect(gear1.flange_b, robot.flange1);
  connect(motor2.flange, rotor2.flange_a);
  connect(rotor2.flange_b, gear2.flange_a);
  connect(gear2.flange_b, robot.flange2);
  annotation (
    experiment(StopTime=10, Interval=0.01, Tolerance=1e-10),
    Documentation(info="<html>
<p>Each wheel is driven by a permanent-magnet DC motor (armature resistance and inductance,
torque constant) whose rotor inertia acts through an ideal gear on the wheel axle of
<a href=\"modelica://MaggiRobot.RobotFlange\">RobotFlange</a>. The right motor gets a slightly
higher voltage, so the robot accelerates to about 0.3 m/s on a left-hand circle. The motor
housings are grounded to the robot's frame (RobotFlange has no support connector): their mass
and yaw inertia belong in the robot's m4 and Iz4.</p>
</html>"));
end MotorGearDrive;
