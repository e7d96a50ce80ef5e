within;
model ConstantTorques
  "Test case (tests/test_modelica.py): MaggiRobot.Robot under constant torques from its initial state"
  parameter Real M1c(unit="N.m") = 0.3 "torque on wheel 1";
  parameter Real M2c(unit="N.m") = 0.2 "torque on wheel 2";
  MaggiRobot.Robot robot "the robot under test";
equation
  robot.M1 = M1c;
  robot.M2 = M2c;
  annotation (uses(Modelica(version="4.0.0"), MaggiRobot(version="0.1.0")));
end ConstantTorques;
