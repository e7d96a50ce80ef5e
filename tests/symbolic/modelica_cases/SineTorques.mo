within;
model SineTorques
  "Test case (tests/test_modelica.py): MaggiRobot.Robot under smooth sinusoidal torques"
  parameter Real a1(unit="N.m") = 0.4 "mean torque on wheel 1";
  parameter Real b1(unit="N.m") = 0.3 "torque amplitude on wheel 1";
  parameter Real a2(unit="N.m") = 0.1 "mean torque on wheel 2";
  parameter Real b2(unit="N.m") = 0.5 "torque amplitude on wheel 2";
  MaggiRobot.Robot robot "the robot under test";
equation
  robot.M1 = a1 + b1*sin(2*time);
  robot.M2 = a2 + b2*cos(time);
  annotation (uses(Modelica(version="4.0.0"), MaggiRobot(version="0.1.0")));
end SineTorques;
